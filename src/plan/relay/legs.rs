//! Relay sorties from duties: where each duty is cut into legs (by endurance, and at gaps
//! longer than the flights home and back out), and which airframe flies each leg.
//!
//! A duty longer than one relay's endurance needs a relief, and around the cut two airframes
//! are up for it: the relief flying out and the relieved one flying home and turning round.
//! Serving every leg as long as it can puts all of a wave's cuts at the same hour (the UAVs
//! take off together), so no relieved airframe is back in time to relieve another, and every
//! relief is a fresh airframe. [`spread_legs`] places each two-leg cut, within the span both
//! legs can fly, where the airframes already booked are fewest, then gives the legs in order
//! of take-off to an airframe that has flown already whenever one is free: an airframe landing
//! early flies a later relief. [`greedy_legs`] serves every leg as long as it can; the plan
//! keeps whichever needs fewer airframes.

use super::track::Problem;
use super::{Airframe, Duty, RelayError, spans_of};
use crate::plan::model::Sortie;
use crate::scenario::{AirframeType, Scenario};
use crate::units::Point2;

/// One relay sortie: the airframe, its times, and the duty's samples `k0..=k1` it serves.
pub(super) struct Leg {
    pub(super) airframe: usize,
    pub(super) duty: usize,
    pub(super) takeoff: f64,
    pub(super) landing: f64,
    pub(super) k0: usize,
    pub(super) k1: usize,
}

/// What both ways of cutting legs read.
pub(super) struct LegCtx<'a> {
    pub(super) scenario: &'a Scenario,
    pub(super) problem: &'a Problem<'a>,
    pub(super) duties: &'a [Duty],
    pub(super) recon: &'a [Sortie],
    pub(super) ty: &'a AirframeType,
    /// Flight time a relay sortie may take, hours.
    pub(super) budget: f64,
    pub(super) turnaround: f64,
    /// Relay cruise speed, km/h.
    pub(super) speed: f64,
}

/// Cells of the booking profile, hours.
const CELL_H: f64 = 1.0 / 60.0;

/// Candidate cuts are this many samples apart (a minute at the default 10 s step).
const CUT_STRIDE: usize = 6;

impl LegCtx<'_> {
    fn position(&self, duty: usize, k: usize) -> Point2 {
        let d = &self.duties[duty];
        d.track[k - d.k0]
    }

    /// (take-off, landing) of serving `duty`'s samples `a..=b` from `home`.
    fn times(&self, home: Point2, duty: usize, a: usize, b: usize) -> (f64, f64) {
        let p = self.problem;
        (
            p.time(a) - home.distance(self.position(duty, a)).0 / self.speed,
            p.time(b) + home.distance(self.position(duty, b)).0 / self.speed,
        )
    }

    /// The samples after `a` where the duty's next leg must end: at the end of the duty, or
    /// before a gap in it longer than the flights home and back out (idling would keep the relay
    /// up and its airframe from its next sortie, while the gap's far side is met by whichever
    /// airframe is free). Returns (`a` moved to the next job's start, the limit).
    fn stretch(
        &self,
        di: usize,
        spans: &[(usize, usize)],
        a: usize,
        homes: &[Point2],
    ) -> (usize, usize) {
        let p = self.problem;
        let Duty { jobs, k0, track } = &self.duties[di];
        let kend = k0 + track.len() - 1;
        let home_h = |q: Point2| {
            homes
                .iter()
                .map(|h| h.distance(q).0 / self.speed)
                .fold(f64::INFINITY, f64::min)
        };
        let mut a = a;
        // A relay taking over between two jobs of the duty meets the track where the next job
        // starts rather than flying the gap.
        if let Some(next) = jobs
            .iter()
            .map(|&j| &p.jobs[j])
            .filter(|j| j.end >= a)
            .map(|j| j.start.max(a))
            .min()
        {
            a = next;
        }
        let mut i = spans.partition_point(|&(_, e)| e < a);
        while i + 1 < spans.len() {
            let (end, next) = (spans[i].1, spans[i + 1].0);
            let gap_h = p.time(next) - p.time(end);
            if gap_h > home_h(track[end - k0]) + home_h(track[next - k0]) {
                break;
            }
            i += 1;
        }
        (a, spans.get(i).map_or(kend, |s| s.1).max(a + 1).min(kend))
    }

    /// The error when nothing can fly `duty` from sample `a`.
    fn uncoverable(&self, duty: &[usize], a: usize, owned: usize) -> RelayError {
        let p = self.problem;
        let active = duty
            .iter()
            .find(|&&j| p.jobs[j].start <= a && a <= p.jobs[j].end)
            .unwrap_or(&duty[0]);
        RelayError::Uncoverable {
            sortie: self.recon[p.jobs[*active].recon].id.clone(),
            at_h: p.time(a),
            why: format!(
                "no {} is free at a base it can fly from and back to within {:.2} h ({owned} owned in all)",
                self.ty.name, self.budget
            ),
        }
    }
}

/// The distinct bases of `fleet`'s airframes, and where they are.
fn bases_of(lc: &LegCtx, fleet: &[Airframe]) -> Vec<Point2> {
    let mut b: Vec<usize> = fleet.iter().map(|a| a.base).collect();
    b.sort_unstable();
    b.dedup();
    b.iter().map(|&b| lc.scenario.bases[b].position).collect()
}

/// A way to fly a greedy leg: (reused before, serves to, transit in µh) to order them, the
/// airframe, take-off, landing, last sample served.
type Candidate = (
    (bool, std::cmp::Reverse<usize>, u64),
    usize,
    f64,
    f64,
    usize,
);

/// Every leg as long as the airframe flying it can serve, duty by duty; each leg's airframe the
/// one that has flown already, serves longest and transits least.
pub(super) fn greedy_legs(
    lc: &LegCtx,
    mut fleet: Vec<Airframe>,
) -> Result<(Vec<Leg>, Vec<Airframe>), RelayError> {
    let p = lc.problem;
    let homes = bases_of(lc, &fleet);
    let mut legs: Vec<Leg> = Vec::new();
    for (di, duty) in lc.duties.iter().enumerate() {
        let kend = duty.k0 + duty.track.len() - 1;
        let spans = spans_of(&duty.jobs, &p.jobs);
        let mut a = duty.k0;
        loop {
            let (from, limit) = lc.stretch(di, &spans, a, &homes);
            a = from;
            let mut best: Option<Candidate> = None;
            for (fi, af) in fleet.iter().enumerate() {
                let home = lc.scenario.bases[af.base].position;
                let takeoff = lc.times(home, di, a, a).0;
                let mut end = None;
                for b in a + 1..=limit {
                    let landing = lc.times(home, di, b, b).1;
                    if landing - takeoff <= lc.budget {
                        end = Some((b, landing));
                    }
                }
                let Some((b, landing)) = end else { continue };
                if !free(af, takeoff, landing, lc.turnaround) {
                    continue;
                }
                let transit = ((p.time(a) - takeoff) * 1e6) as u64;
                let key = (af.busy.is_empty(), std::cmp::Reverse(b), transit);
                if best.as_ref().is_none_or(|c| key < c.0) {
                    best = Some((key, fi, takeoff, landing, b));
                }
            }
            let Some((_, fi, takeoff, landing, b)) = best else {
                return Err(lc.uncoverable(&duty.jobs, a, fleet.len()));
            };
            fleet[fi].busy.push((takeoff, landing + lc.turnaround));
            legs.push(Leg {
                airframe: fi,
                duty: di,
                takeoff,
                landing,
                k0: a,
                k1: b,
            });
            if b >= kend {
                break;
            }
            // Cut at a gap: the next leg starts with the next job; cut by endurance: the relief
            // takes over at the same sample.
            a = if b == limit { b + 1 } else { b };
        }
    }
    Ok((legs, fleet))
}

fn free(af: &Airframe, takeoff: f64, landing: f64, turnaround: f64) -> bool {
    af.busy
        .iter()
        .all(|&(s, e)| landing + turnaround <= s || e <= takeoff)
}

/// Airframes booked (in the air or turning round), per [`CELL_H`] from `origin`.
struct Bookings {
    origin: f64,
    load: Vec<u32>,
}

impl Bookings {
    fn cells(&self, from: f64, to: f64) -> std::ops::Range<usize> {
        let at = |t: f64| (((t - self.origin) / CELL_H).max(0.0) as usize).min(self.load.len());
        at(from)..at(to).max(at(from))
    }

    fn most(&self, from: f64, to: f64) -> u32 {
        self.load[self.cells(from, to)]
            .iter()
            .copied()
            .max()
            .unwrap_or(0)
    }

    fn book(&mut self, from: f64, to: f64) {
        for c in self.cells(from, to) {
            self.load[c] += 1;
        }
    }
}

/// Legs with relief cuts spread across the hours both legs can fly (see the module doc), or
/// None when the fleet cannot fly them so (then [`greedy_legs`] decides, and refuses if needs
/// be).
pub(super) fn spread_legs(
    lc: &LegCtx,
    mut fleet: Vec<Airframe>,
) -> Option<(Vec<Leg>, Vec<Airframe>)> {
    let p = lc.problem;
    let homes = bases_of(lc, &fleet);
    let last = lc
        .duties
        .iter()
        .map(|d| d.k0 + d.track.len())
        .max()
        .unwrap_or(0);
    let origin = p.time(0) - lc.budget - 1.0;
    let horizon = p.time(last) + lc.budget + lc.turnaround + 1.0;
    // Per base: airframes are reused only where they are.
    let cells = ((horizon - origin) / CELL_H).ceil() as usize + 1;
    let mut booked: Vec<Bookings> = homes
        .iter()
        .map(|_| Bookings {
            origin,
            load: vec![0; cells],
        })
        .collect();
    // The quickest way to serve a..=b: (take-off, landing, base) from the base that makes it
    // shortest.
    let best = |di: usize, a: usize, b: usize| {
        homes
            .iter()
            .enumerate()
            .map(|(h, &home)| {
                let (t, l) = lc.times(home, di, a, b);
                (t, l, h)
            })
            .min_by(|x, y| (x.1 - x.0).total_cmp(&(y.1 - y.0)))
            .unwrap_or((f64::INFINITY, f64::NEG_INFINITY, 0))
    };
    let fits = |(t, l, _): (f64, f64, usize)| l - t <= lc.budget;
    let turn = lc.turnaround;
    // (duty, k0, k1) of every leg.
    let mut stretches: Vec<(usize, usize, usize)> = Vec::new();
    for (di, duty) in lc.duties.iter().enumerate() {
        let kend = duty.k0 + duty.track.len() - 1;
        let spans = spans_of(&duty.jobs, &p.jobs);
        let mut a = duty.k0;
        loop {
            let (from, limit) = lc.stretch(di, &spans, a, &homes);
            a = from;
            let b_max = (a + 1..=limit).rev().find(|&b| fits(best(di, a, b)))?;
            let b = if b_max == limit {
                limit
            } else {
                // Two legs suffice when the rest fits one: cut where fewest are booked around
                // the handover (the relief flying out, the relieved flying home and turning),
                // the latest such cut of equals.
                let b_lo = (a + 1..=b_max).find(|&b| fits(best(di, b, limit)));
                match b_lo {
                    None => b_max,
                    Some(lo) => {
                        let mut cands: Vec<usize> =
                            (lo..=b_max).rev().step_by(CUT_STRIDE).collect();
                        cands.push(lo);
                        let mut choice = (u32::MAX, b_max);
                        for b in cands {
                            let (relief, _, h) = best(di, b, limit);
                            let (_, home, g) = best(di, a, b);
                            // A cell's margin either side: a booking that ends in the cell
                            // the relief takes off in is not free for it.
                            let (from, to) = (relief - CELL_H, home + turn + CELL_H);
                            let load = booked[h].most(from, to).max(booked[g].most(from, to));
                            if load < choice.0 {
                                choice = (load, b);
                            }
                        }
                        choice.1
                    }
                }
            };
            let (t, l, h) = best(di, a, b);
            booked[h].book(t, l + turn);
            stretches.push((di, a, b));
            if b >= kend {
                break;
            }
            a = if b == limit { b + 1 } else { b };
        }
    }
    // Airframes in order of take-off: one that has flown already whenever one is free.
    let mut order: Vec<(f64, usize)> = stretches
        .iter()
        .enumerate()
        .map(|(i, &(di, a, b))| (best(di, a, b).0, i))
        .collect();
    order.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let mut legs = Vec::with_capacity(stretches.len());
    for (_, i) in order {
        let (di, a, b) = stretches[i];
        let mut pick: Option<((bool, u64), usize, f64, f64)> = None;
        for (fi, af) in fleet.iter().enumerate() {
            let (takeoff, landing) = lc.times(lc.scenario.bases[af.base].position, di, a, b);
            if landing - takeoff > lc.budget || !free(af, takeoff, landing, turn) {
                continue;
            }
            let key = (af.busy.is_empty(), ((landing - takeoff) * 1e6) as u64);
            if pick.as_ref().is_none_or(|c| key < c.0) {
                pick = Some((key, fi, takeoff, landing));
            }
        }
        let (_, fi, takeoff, landing) = pick?;
        fleet[fi].busy.push((takeoff, landing + turn));
        legs.push(Leg {
            airframe: fi,
            duty: di,
            takeoff,
            landing,
            k0: a,
            k1: b,
        });
    }
    Some((legs, fleet))
}

/// Distinct airframes the legs fly.
pub(super) fn airframes(legs: &[Leg]) -> usize {
    let mut a: Vec<usize> = legs.iter().map(|l| l.airframe).collect();
    a.sort_unstable();
    a.dedup();
    a.len()
}
