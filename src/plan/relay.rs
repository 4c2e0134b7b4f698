//! Communication relays (paper Section 4.3, Table 6): the fewest relay airframes (FY-2) that
//! keep every reconnaissance UAV within relay range while it works, then the least relay flight
//! time.
//!
//! Readings taken:
//! - A reconnaissance sortie *works* while it is inside any radar's detection radius
//!   (`relay_coverage = "in-radar"`, the default) or, with `"always"`, while it is in the air.
//!   It needs a relay within `relay_range` at every instant of its work, from the first instant
//!   to the last (between two radar crossings the relay keeps it company: cheaper than leaving).
//! - Relays fly at most at their cruise speed (the paper wrongly uses the FY-1's 200 km/h for
//!   them). While they shadow a slower reconnaissance UAV they advance at its pace; an airframe
//!   does that by orbiting as it goes, which the straight legs of `path_km` do not draw.
//! - Every relay sortie takes off from and lands at the same base, owned airframes only, no
//!   more in the air at once than the base owns, a turnaround on the ground between sorties, and
//!   flight time within what the pre-takeoff check allows: endurance × (1 − reserve_fraction)
//!   less the climb and descent and the allowance for turns, as for reconnaissance sorties.
//! - One relay may serve several reconnaissance UAVs at once (it flies where all of them are in
//!   range) and hand over from one to the next; a relay whose endurance runs out is relieved by
//!   a fresh one at the point where it leaves.
//!
//! Method. Time is sampled every `step_h` (10 s). Each reconnaissance sortie's work window is a
//! *job*. Jobs are grouped greedily, in order of start, into *duties*: a duty is a set of jobs
//! one relay position can serve, and its track is built sample by sample — the relay heads for
//! the centroid of the UAVs it serves (and, ramping in over `lookahead_h`, of the ones about to
//! start), projected onto the intersection of their range discs (Dykstra's alternating
//! projections), at no more than its speed; a job joins the first duty whose track stays
//! feasible. Each duty is then cut into relay sorties by endurance, each sortie flown by a free
//! airframe of the base that lets it serve longest, reusing airframes that have already flown
//! before taking fresh ones. Ranges are planned `margin_km` short of the real range, which keeps
//! the coverage true between samples (in 10 s the two aircraft move under 1.4 km together).
//!
//! The lower bound: at any instant, working UAVs pairwise more than twice the relay range apart
//! need distinct relays; the largest such set over all samples bounds the number of relays in
//! the air at once, and so the airframes.

use super::model::{Cover, Sortie};
use super::timeline::{Disc, Timeline};
use crate::scenario::{AirframeType, RelayCoverage, Role, Scenario};
use crate::units::{Hours, Km, Point2};
use thiserror::Error;

#[derive(Clone, Debug)]
pub struct RelayOptions {
    pub step_h: f64,
    pub margin_km: f64,
    pub lookahead_h: f64,
}

impl Default for RelayOptions {
    fn default() -> Self {
        RelayOptions {
            step_h: 10.0 / 3600.0,
            margin_km: 0.5,
            lookahead_h: 1.0,
        }
    }
}

#[derive(Debug, Error, PartialEq)]
pub enum RelayError {
    #[error("{0} reconnaissance sorties need a relay, but no airframe type has role = \"relay\"")]
    NoRelayType(usize),
    #[error("no base owns a {0} airframe")]
    NoRelayAirframes(String),
    #[error("reconnaissance sortie {sortie} cannot be kept in relay range from {at_h:.2} h: {why}")]
    Uncoverable {
        sortie: String,
        at_h: f64,
        why: String,
    },
}

/// The relays planned for a set of reconnaissance sorties.
#[derive(Clone, Debug, PartialEq)]
pub struct RelayPlan {
    /// Relay sorties (role relay), with `times_h` and `covers`.
    pub sorties: Vec<Sortie>,
    /// Distinct relay airframes flown.
    pub airframes: u32,
    /// No plan can fly fewer relays at once than this.
    pub lower_bound: u32,
    pub bound_reason: String,
    pub notes: Vec<String>,
}

/// What the flown relay mission adds to the timetable: a shadowing track turns often (every
/// few kilometres), so its Dubins turns add more than a reconnaissance route's
/// [`super::FLOWN_ALLOWANCE`]; 1 % was measured short by 0.02 % on a 1 000-target scenario.
const RELAY_FLOWN_ALLOWANCE: f64 = 0.03;

struct Job {
    recon: usize,
    start: usize,
    end: usize,
}

struct Problem<'a> {
    opts: &'a RelayOptions,
    t0: f64,
    /// Position of each reconnaissance sortie at every sample.
    pos: Vec<Vec<Point2>>,
    jobs: Vec<Job>,
    range: f64,
    step_km: f64,
}

impl Problem<'_> {
    fn time(&self, k: usize) -> f64 {
        self.t0 + k as f64 * self.opts.step_h
    }

    /// A quick necessary condition for one relay to serve `job` with `duty`: wherever their
    /// windows overlap, the UAVs are within twice the range of each other (checked each
    /// minute), so that the full track is only built for plausible pairs.
    fn may_share(&self, duty: &[usize], job: usize) -> bool {
        let b = &self.jobs[job];
        let reach = 2.0 * (self.range - self.opts.margin_km);
        let stride = ((1.0 / 60.0) / self.opts.step_h).max(1.0) as usize;
        duty.iter().all(|&i| {
            let a = &self.jobs[i];
            let (s, e) = (a.start.max(b.start), a.end.min(b.end));
            s > e
                || (s..=e)
                    .step_by(stride)
                    .all(|k| self.pos[a.recon][k].distance(self.pos[b.recon][k]).0 <= reach)
        })
    }

    /// The relay's track serving `jobs` (indices into `self.jobs`), from the first job's start to
    /// the last job's end, or None when one relay cannot serve them all.
    fn track(&self, jobs: &[usize]) -> Option<(usize, Vec<Point2>)> {
        let k0 = jobs.iter().map(|&j| self.jobs[j].start).min()?;
        let k1 = jobs.iter().map(|&j| self.jobs[j].end).max()?;
        let r = self.range - self.opts.margin_km;
        let look = (self.opts.lookahead_h / self.opts.step_h).max(1.0);
        let mut out = Vec::with_capacity(k1 - k0 + 1);
        let mut cur: Option<Point2> = None;
        let mut discs = Vec::new();
        for k in k0..=k1 {
            discs.clear();
            let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
            let mut next_start: Option<(usize, Point2)> = None;
            for &j in jobs {
                let job = &self.jobs[j];
                let p = &self.pos[job.recon];
                if job.start <= k && k <= job.end {
                    discs.push(p[k]);
                    (sx, sy, sw) = (sx + p[k].x, sy + p[k].y, sw + 1.0);
                } else if job.start > k {
                    let ahead = (job.start - k) as f64;
                    if ahead <= look {
                        let w = 1.0 - ahead / look;
                        let q = p[job.start];
                        (sx, sy, sw) = (sx + w * q.x, sy + w * q.y, sw + w);
                    }
                    if next_start.is_none_or(|(s, _)| job.start < s) {
                        next_start = Some((job.start, p[job.start]));
                    }
                }
            }
            // Serving someone: the centroid (with the ones about to start ramping in). Serving
            // no one: head for the next start at the pace that arrives just in time, so the
            // relay never waits on a spot.
            let preferred = if !discs.is_empty() && sw > 0.0 {
                Point2::new(sx / sw, sy / sw)
            } else if let Some((s, q)) = next_start {
                // Between jobs: head for the next one, arriving just in time.
                // Reaching `q` at sample `s` itself (not one before) keeps the relay moving.
                let c = cur.unwrap_or(q);
                let left = (s - k) as f64 + 1.0;
                c.lerp(q, 1.0 / left)
            } else {
                cur.unwrap_or_default()
            };
            let target = project(preferred, &discs, r)?;
            let next = match cur {
                None => target,
                Some(c) => {
                    let d = c.distance(target).0;
                    if d <= self.step_km {
                        target
                    } else {
                        let moved = c.lerp(target, self.step_km / d);
                        if discs.iter().any(|q| q.distance(moved).0 > r + 1e-9) {
                            return None;
                        }
                        moved
                    }
                }
            };
            out.push(next);
            cur = Some(next);
        }
        Some((k0, out))
    }
}

/// The point of the intersection of discs (centres, common radius) nearest to `p`.
fn project(p: Point2, centres: &[Point2], r: f64) -> Option<Point2> {
    let inside = |x: Point2| centres.iter().all(|c| c.distance(x).0 <= r + 1e-9);
    if inside(p) {
        return Some(p);
    }
    let onto = |x: Point2, c: Point2| {
        let d = c.distance(x).0;
        if d <= r { x } else { c.lerp(x, r / d) }
    };
    if centres.len() == 1 {
        return Some(onto(p, centres[0]));
    }
    // Dykstra's algorithm: alternating projections with corrections converge to the projection
    // onto the intersection of convex sets.
    let mut x = p;
    let mut corr = vec![(0.0, 0.0); centres.len()];
    for _ in 0..500 {
        let before = x;
        for (i, c) in centres.iter().enumerate() {
            let y = Point2::new(x.x + corr[i].0, x.y + corr[i].1);
            let z = onto(y, *c);
            corr[i] = (y.x - z.x, y.y - z.y);
            x = z;
        }
        if before.distance(x).0 < 1e-9 {
            break;
        }
    }
    centres
        .iter()
        .all(|c| c.distance(x).0 <= r + 1e-6)
        .then_some(x)
}

/// A way to fly the next part of a duty: which airframe, when, until which sample. `key` orders
/// them: reuse an airframe that has flown before, serve longest, transit least.
struct Candidate {
    key: (bool, std::cmp::Reverse<usize>, u64),
    airframe: usize,
    takeoff: f64,
    landing: f64,
    end: usize,
}

struct Airframe {
    id: String,
    base: usize,
    busy: Vec<(f64, f64)>,
}

fn relay_type(scenario: &Scenario) -> Option<&AirframeType> {
    // With several relay types, the one most airframes are of.
    scenario
        .airframes
        .iter()
        .filter(|a| a.role == Role::Relay)
        .max_by_key(|a| scenario.fleet_size(&a.name))
}

/// Plan relays for `recon` (reconnaissance sorties with their timing). Pure.
pub fn plan_relays(
    scenario: &Scenario,
    recon: &[Sortie],
    opts: &RelayOptions,
) -> Result<RelayPlan, RelayError> {
    let timelines: Vec<Timeline> = recon
        .iter()
        .map(|s| {
            let speed = scenario
                .airframe(&s.airframe_type)
                .map(|a| a.speed)
                .unwrap_or_default();
            Timeline::of(s, speed)
        })
        .collect();
    let empty = RelayPlan {
        sorties: vec![],
        airframes: 0,
        lower_bound: 0,
        bound_reason: "no reconnaissance sortie works inside radar range".into(),
        notes: vec![],
    };
    if timelines.is_empty() {
        return Ok(empty);
    }
    let t0 = timelines
        .iter()
        .map(Timeline::start)
        .fold(f64::INFINITY, f64::min);
    let t1 = timelines
        .iter()
        .map(Timeline::end)
        .fold(f64::NEG_INFINITY, f64::max);
    let samples = ((t1 - t0) / opts.step_h).ceil() as usize + 1;
    let radars: Vec<Disc> = scenario
        .groups
        .iter()
        .map(|g| Disc {
            centre: g.radar.position,
            radius: g.radar.radius.0,
        })
        .collect();
    let mut pos = Vec::with_capacity(recon.len());
    let mut jobs = Vec::new();
    for (i, tl) in timelines.iter().enumerate() {
        let mut p = Vec::with_capacity(samples);
        let (mut first, mut last) = (None, None);
        for k in 0..samples {
            let t = t0 + k as f64 * opts.step_h;
            let here = tl.position(t);
            p.push(here);
            let works = tl.flying(t)
                && match scenario.options.relay_coverage {
                    RelayCoverage::Always => true,
                    RelayCoverage::InRadar => {
                        radars.iter().any(|d| d.centre.distance(here).0 <= d.radius)
                    }
                };
            if works {
                first.get_or_insert(k);
                last = Some(k);
            }
        }
        pos.push(p);
        if let (Some(a), Some(b)) = (first, last) {
            // One sample of slack each side: the need begins up to a sample before it is seen.
            let fly0 = ((tl.start() - t0) / opts.step_h).ceil() as usize;
            let fly1 = (((tl.end() - t0) / opts.step_h).floor() as usize).min(samples - 1);
            jobs.push(Job {
                recon: i,
                start: a.saturating_sub(1).max(fly0),
                end: (b + 1).min(fly1),
            });
        }
    }
    if jobs.is_empty() {
        return Ok(empty);
    }
    let ty = relay_type(scenario).ok_or(RelayError::NoRelayType(jobs.len()))?;
    let range = ty.relay_range.map(|r| r.0).unwrap_or(0.0);
    let problem = Problem {
        opts,
        t0,
        pos,
        jobs,
        range,
        step_km: ty.speed.0 * opts.step_h,
    };

    // Duties: jobs that one relay can serve together, in order of start.
    let mut order: Vec<usize> = (0..problem.jobs.len()).collect();
    order.sort_by_key(|&j| (problem.jobs[j].start, j));
    let mut duties: Vec<Vec<usize>> = Vec::new();
    for j in order {
        let joined = duties.iter_mut().find(|d| {
            if !problem.may_share(d, j) {
                return false;
            }
            let mut with = d.to_vec();
            with.push(j);
            problem.track(&with).is_some()
        });
        match joined {
            Some(d) => d.push(j),
            None => {
                if problem.track(&[j]).is_none() {
                    return Err(RelayError::Uncoverable {
                        sortie: recon[problem.jobs[j].recon].id.clone(),
                        at_h: problem.time(problem.jobs[j].start),
                        why: "a relay cannot keep up with it".into(),
                    });
                }
                duties.push(vec![j]);
            }
        }
    }

    // Airframes of the relay type, by base.
    let mut fleet: Vec<Airframe> = Vec::new();
    for (b, base) in scenario.bases.iter().enumerate() {
        for n in 1..=base.owns(&ty.name) {
            fleet.push(Airframe {
                id: format!("{}-{}-{n}", base.name, ty.name),
                base: b,
                busy: vec![],
            });
        }
    }
    if fleet.is_empty() {
        return Err(RelayError::NoRelayAirframes(ty.name.clone()));
    }
    // The timetable may use what the pre-takeoff check leaves: endurance less the reserve, less
    // the climb and descent, less the allowance for turns and WGS84 legs (as for reconnaissance).
    let climb_h =
        2.0 * ty.altitude.to_km().0 / super::CLIMB_ANGLE_DEG.to_radians().sin() / ty.speed.0;
    let budget = (ty.endurance.0 * (1.0 - scenario.options.reserve_fraction) - climb_h)
        / (1.0 + RELAY_FLOWN_ALLOWANCE);
    let turnaround = scenario.options.turnaround.0;
    let speed = ty.speed.0;
    let (lower_bound, bound_reason) = {
        let (n, why) = lower_bound(&problem, recon);
        let homes: Vec<Point2> = fleet
            .iter()
            .map(|a| scenario.bases[a.base].position)
            .collect();
        match endurance_bound(&problem, recon, &homes, speed, budget) {
            Some(why_relief) if n < 2 => (2, why_relief),
            _ => (n, why),
        }
    };

    struct Leg {
        airframe: usize,
        duty: usize,
        takeoff: f64,
        landing: f64,
        k0: usize,
        k1: usize,
    }
    let mut legs: Vec<Leg> = Vec::new();
    let mut tracks = Vec::new();
    for (di, duty) in duties.iter().enumerate() {
        let (k0, track) = problem
            .track(duty)
            .expect("duty tracks were checked when built");
        let kend = k0 + track.len() - 1;
        let mut a = k0;
        loop {
            // A relay taking over between two jobs of the duty meets the track where the next
            // job starts rather than flying the gap.
            if let Some(next) = duty
                .iter()
                .map(|&j| &problem.jobs[j])
                .filter(|j| j.end >= a)
                .map(|j| j.start.max(a))
                .min()
            {
                a = next;
            }
            let ta = problem.time(a);
            let mut best: Option<Candidate> = None;
            for (fi, af) in fleet.iter().enumerate() {
                let home = scenario.bases[af.base].position;
                let takeoff = ta - home.distance(track[a - k0]).0 / speed;
                let mut end = None;
                for b in a + 1..=kend {
                    let landing = problem.time(b) + home.distance(track[b - k0]).0 / speed;
                    if landing - takeoff <= budget {
                        end = Some((b, landing));
                    }
                }
                let Some((b, landing)) = end else { continue };
                let free = af
                    .busy
                    .iter()
                    .all(|&(s, e)| landing + turnaround <= s || e <= takeoff);
                if !free {
                    continue;
                }
                let transit = ((ta - takeoff) * 1e6) as u64;
                let key = (af.busy.is_empty(), std::cmp::Reverse(b), transit);
                if best.as_ref().is_none_or(|c| key < c.key) {
                    best = Some(Candidate {
                        key,
                        airframe: fi,
                        takeoff,
                        landing,
                        end: b,
                    });
                }
            }
            let Some(Candidate {
                airframe: fi,
                takeoff,
                landing,
                end: b,
                ..
            }) = best
            else {
                let active = duty
                    .iter()
                    .find(|&&j| problem.jobs[j].start <= a && a <= problem.jobs[j].end)
                    .unwrap_or(&duty[0]);
                return Err(RelayError::Uncoverable {
                    sortie: recon[problem.jobs[*active].recon].id.clone(),
                    at_h: ta,
                    why: format!(
                        "no {} is free at a base it can fly from and back to within {:.2} h ({} owned in all)",
                        ty.name,
                        budget,
                        fleet.len()
                    ),
                });
            };
            fleet[fi].busy.push((takeoff, landing + turnaround));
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
            a = b;
        }
        tracks.push((k0, track));
    }

    // Sorties, numbered per airframe in time order.
    legs.sort_by(|x, y| x.takeoff.total_cmp(&y.takeoff));
    let frame = scenario.frame();
    let mut flown = vec![0u32; fleet.len()];
    let mut sorties = Vec::new();
    for leg in &legs {
        let af = &fleet[leg.airframe];
        flown[leg.airframe] += 1;
        let base = &scenario.bases[af.base];
        let (k0, track) = &tracks[leg.duty];
        let mut path = vec![base.position];
        let mut times = vec![Hours(leg.takeoff)];
        let served: Vec<(f64, Point2)> = (leg.k0..=leg.k1)
            .map(|k| (problem.time(k), track[k - k0]))
            .collect();
        for (t, p) in simplify(&served, 0.02) {
            path.push(p);
            times.push(Hours(t));
        }
        path.push(base.position);
        times.push(Hours(leg.landing));
        let tl = Timeline {
            points: path.clone(),
            times: times.iter().map(|t| t.0).collect(),
        };
        let length: f64 = path.windows(2).map(|w| w[0].distance(w[1]).0).sum();
        let covers = duties[leg.duty]
            .iter()
            .filter_map(|&j| {
                let job = &problem.jobs[j];
                let (s, e) = (job.start.max(leg.k0), job.end.min(leg.k1));
                (s < e).then(|| Cover {
                    sortie: recon[job.recon].id.clone(),
                    from_h: Hours(problem.time(s)),
                    to_h: Hours(problem.time(e)),
                })
            })
            .collect();
        sorties.push(Sortie {
            id: format!("{}-R{}", af.id, flown[leg.airframe]),
            airframe_type: ty.name.clone(),
            airframe_id: af.id.clone(),
            base: base.name.clone(),
            role: Role::Relay,
            sensor: None,
            takeoff_h: Hours(leg.takeoff),
            landing_h: Hours(leg.landing),
            path_latlon: path.iter().map(|p| frame.to_latlon(*p)).collect(),
            path_km: path,
            times_h: Some(times),
            observations: vec![],
            length_km: Km(length),
            time_h: Hours(leg.landing - leg.takeoff),
            exposure_h: Hours(tl.time_inside(&radars)),
            covers,
        });
    }
    let airframes = flown.iter().filter(|&&n| n > 0).count() as u32;
    let mut notes = vec![format!(
        "{} relay sortie(s) by {airframes} {} airframe(s) serve {} duty/duties; lower bound {lower_bound}: {bound_reason}",
        sorties.len(),
        ty.name,
        duties.len()
    )];
    if airframes > lower_bound {
        notes.push(format!(
            "{} airframes against a bound of {lower_bound}: the bound counts relays needed at one instant; reliefs when endurance runs out, transits from the bases and turnaround add airframes",
            airframes
        ));
    }
    Ok(RelayPlan {
        sorties,
        airframes,
        lower_bound,
        bound_reason,
        notes,
    })
}

/// Drop samples that lie, in space and time, within `tol_km` of the straight motion between
/// the samples kept either side (Douglas–Peucker on the timed track).
fn simplify(track: &[(f64, Point2)], tol_km: f64) -> Vec<(f64, Point2)> {
    if track.len() <= 2 {
        return track.to_vec();
    }
    let mut keep = vec![false; track.len()];
    keep[0] = true;
    keep[track.len() - 1] = true;
    let mut stack = vec![(0, track.len() - 1)];
    while let Some((i, j)) = stack.pop() {
        let (ti, pi) = track[i];
        let (tj, pj) = track[j];
        let mut worst = (0.0, 0);
        for (k, &(tk, pk)) in track.iter().enumerate().take(j).skip(i + 1) {
            let f = if tj > ti { (tk - ti) / (tj - ti) } else { 0.0 };
            let d = pi.lerp(pj, f).distance(pk).0;
            if d > worst.0 {
                worst = (d, k);
            }
        }
        if worst.0 > tol_km {
            keep[worst.1] = true;
            stack.push((i, worst.1));
            stack.push((worst.1, j));
        }
    }
    track
        .iter()
        .zip(keep)
        .filter(|(_, k)| *k)
        .map(|(s, _)| *s)
        .collect()
}

/// The largest set of UAVs working at one instant pairwise more than 2 × range apart.
fn lower_bound(p: &Problem<'_>, recon: &[Sortie]) -> (u32, String) {
    let mut best: (usize, usize, Vec<usize>) = (0, 0, vec![]);
    let samples = p.pos.first().map_or(0, Vec::len);
    for k in 0..samples {
        let working: Vec<usize> = p
            .jobs
            .iter()
            .filter(|j| j.start <= k && k <= j.end)
            .map(|j| j.recon)
            .collect();
        if working.len() <= best.0 {
            continue;
        }
        let far = |a: usize, b: usize| p.pos[a][k].distance(p.pos[b][k]).0 > 2.0 * p.range;
        let clique = largest_far_set(&working, &far);
        if clique.len() > best.0 {
            best = (clique.len(), k, clique);
        }
    }
    let (n, k, set) = best;
    let ids: Vec<&str> = set.iter().map(|&i| recon[i].id.as_str()).collect();
    let reason = match n {
        0 => "no reconnaissance sortie needs a relay".to_owned(),
        1 => format!("{} works at {:.2} h and needs a relay", ids[0], p.time(k)),
        _ => format!(
            "at {:.2} h, {} work pairwise more than {:.0} km (twice the relay range) apart, so each needs its own relay",
            p.time(k),
            ids.join(", "),
            2.0 * p.range
        ),
    };
    (n as u32, reason)
}

/// A work window no single relay can cover from take-off to landing needs a relief, and the
/// relief must be airborne while the first relay still serves: two airframes at least, whatever
/// the schedule.
fn endurance_bound(
    p: &Problem<'_>,
    recon: &[Sortie],
    homes: &[Point2],
    speed: f64,
    budget: f64,
) -> Option<String> {
    p.jobs.iter().find_map(|job| {
        let track = &p.pos[job.recon];
        let (a, b) = (track[job.start], track[job.end]);
        let work = p.time(job.end) - p.time(job.start);
        let transit = homes
            .iter()
            .map(|h| (h.distance(a).0 + h.distance(b).0) / speed)
            .fold(f64::INFINITY, f64::min);
        (work + transit > budget).then(|| {
            format!(
                "{} needs a relay for {work:.2} h, and the nearest base adds {transit:.2} h of transit: more than the {budget:.2} h one relay may fly, so a second must take over while the first is still up",
                recon[job.recon].id
            )
        })
    })
}

/// Exact for up to 16 candidates, greedy beyond (still a valid bound: any such set is one).
fn largest_far_set(items: &[usize], far: &dyn Fn(usize, usize) -> bool) -> Vec<usize> {
    if items.len() <= 16 {
        let n = items.len();
        let mut best = 0u32;
        for mask in 1u32..(1 << n) {
            if mask.count_ones() <= best.count_ones() {
                continue;
            }
            let members: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
            if members
                .iter()
                .enumerate()
                .all(|(x, &a)| members[x + 1..].iter().all(|&b| far(items[a], items[b])))
            {
                best = mask;
            }
        }
        (0..n)
            .filter(|i| best & (1 << i) != 0)
            .map(|i| items[i])
            .collect()
    } else {
        let mut set: Vec<usize> = Vec::new();
        for &a in items {
            if set.iter().all(|&b| far(a, b)) {
                set.push(a);
            }
        }
        set
    }
}

/// When a reconnaissance sortie first and last needs a relay, sampled every `step_h`.
fn work_window(scenario: &Scenario, sortie: &Sortie, step_h: f64) -> Option<(f64, f64)> {
    let speed = scenario.airframe(&sortie.airframe_type)?.speed;
    let tl = Timeline::of(sortie, speed);
    let mut window: Option<(f64, f64)> = None;
    let mut t = tl.start();
    while t <= tl.end() {
        let p = tl.position(t);
        let works = match scenario.options.relay_coverage {
            RelayCoverage::Always => true,
            RelayCoverage::InRadar => scenario
                .groups
                .iter()
                .any(|g| g.radar.position.distance(p).0 <= g.radar.radius.0),
        };
        if works {
            window = Some((window.map_or(t, |w| w.0), t));
        }
        t += step_h;
    }
    window
}

fn delayed(s: &Sortie, by: f64) -> Sortie {
    let mut s = s.clone();
    s.takeoff_h = Hours(s.takeoff_h.0 + by);
    s.landing_h = Hours(s.landing_h.0 + by);
    if let Some(times) = &mut s.times_h {
        for t in times {
            t.0 += by;
        }
    }
    s
}

/// Whether every airframe's sorties keep apart by the turnaround.
fn airframes_keep_turnaround(scenario: &Scenario, sorties: &[Sortie]) -> bool {
    let gap = scenario.options.turnaround.0;
    sorties.iter().enumerate().all(|(i, a)| {
        sorties[i + 1..]
            .iter()
            .filter(|b| b.airframe_id == a.airframe_id)
            .all(|b| {
                a.landing_h.0 + gap <= b.takeoff_h.0 + 1e-9
                    || b.landing_h.0 + gap <= a.takeoff_h.0 + 1e-9
            })
    })
}

/// Relays for `recon`, delaying reconnaissance take-offs (by at most `max_delay_h` each) where
/// that lets fewer relay airframes serve — only then: a delay costs the makespan. Returns the
/// plan and the delays applied (sortie id, hours); `recon` is updated in place. The search is
/// greedy: one sortie at a time, the smallest of the candidate delays (lining its work up after
/// another's, or on a half-hour grid) that gives the fewest airframes; it only runs for up to
/// `MAX_SHIFTED` sorties, as each candidate is a full relay plan.
pub fn plan_relays_shifting(
    scenario: &Scenario,
    recon: &mut Vec<Sortie>,
    opts: &RelayOptions,
    max_delay_h: f64,
) -> Result<(RelayPlan, Vec<(String, f64)>), RelayError> {
    const MAX_SHIFTED: usize = 12;
    let mut best = plan_relays(scenario, recon, opts);
    let mut delays: Vec<(String, f64)> = Vec::new();
    if recon.len() > MAX_SHIFTED || max_delay_h <= 0.0 {
        return best.map(|p| (p, delays));
    }
    for _pass in 0..3 {
        let mut improved = false;
        let windows: Vec<Option<(f64, f64)>> = recon
            .iter()
            .map(|s| work_window(scenario, s, opts.step_h))
            .collect();
        for i in 0..recon.len() {
            let Some((start_i, _)) = windows[i] else {
                continue;
            };
            let mut candidates: Vec<f64> = windows
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .filter_map(|(_, w)| w.map(|(_, end_j)| end_j - start_i + opts.step_h))
                .collect();
            candidates.extend((1..=(2.0 * max_delay_h) as usize).map(|k| k as f64 * 0.5));
            // The smallest delay that gives the fewest airframes for this sortie, if fewer than now.
            let mut pick: Option<(f64, Vec<Sortie>, RelayPlan)> = None;
            for delay in candidates {
                if delay <= 0.0 || delay > max_delay_h {
                    continue;
                }
                let mut trial = recon.clone();
                trial[i] = delayed(&recon[i], delay);
                if !airframes_keep_turnaround(scenario, &trial) {
                    continue;
                }
                let Ok(plan) = plan_relays(scenario, &trial, opts) else {
                    continue;
                };
                let fewer = match &best {
                    Ok(b) => plan.airframes < b.airframes,
                    Err(_) => true,
                };
                let smaller = pick
                    .as_ref()
                    .is_none_or(|(d, _, p)| (plan.airframes, delay) < (p.airframes, *d));
                if fewer && smaller {
                    pick = Some((delay, trial, plan));
                }
            }
            if let Some((delay, trial, plan)) = pick {
                *recon = trial;
                delays.push((recon[i].id.clone(), delay));
                best = Ok(plan);
                improved = true;
            }
        }
        if !improved {
            break;
        }
    }
    let mut total: Vec<(String, f64)> = Vec::new();
    for (id, d) in delays {
        match total.iter_mut().find(|(t, _)| *t == id) {
            Some(entry) => entry.1 += d,
            None => total.push((id, d)),
        }
    }
    best.map(|mut p| {
        for (id, d) in &total {
            p.notes.push(format!(
                "{id} takes off {d:.2} h later than planned so that fewer relays serve"
            ));
        }
        (p, total)
    })
}
