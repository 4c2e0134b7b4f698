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
//! Method. Time is sampled every `step_h` (10 s). Each reconnaissance sortie's work window is
//! cut into *jobs* of `piece_h` (1 h) that share their boundary samples. Jobs are grouped
//! greedily, in order of start, into *duties*: a duty is a set of jobs one relay position can
//! serve, and its track is built sample by sample — the relay heads for the centroid of the UAVs
//! it serves (and, ramping in over `lookahead_h`, of the ones about to start), projected onto
//! the intersection of their range discs (Dykstra's alternating projections), at no more than
//! its speed; a job joins the duty of the same UAV's previous job if that track stays feasible,
//! else the first duty whose track does, so a UAV whose companions fly off is handed to a relay
//! nearer it. Each duty is then cut into relay sorties by endurance and at gaps longer than the
//! flights home and back out (idling would keep the relay up and its airframe from its next
//! sortie), each sortie flown by a free airframe of the base that lets it serve longest, reusing
//! airframes that have already flown before taking fresh ones. Ranges are planned `margin_km` (1.5 km) short of the real range,
//! which keeps the coverage true between samples (in 10 s the two aircraft move under 1.4 km
//! together, and the distance between two straight motions is largest at their ends) and after
//! the track is simplified to within `simplify_km` (1 km).
//!
//! The lower bound: at any instant, working UAVs pairwise more than twice the relay range apart
//! need distinct relays; the largest such set over all samples bounds the number of relays in
//! the air at once, and so the airframes.

mod bound;
mod legs;
mod shift;
mod track;

pub use shift::{plan_relays_shifting, plan_relays_shifting_until};

use super::model::{Cover, Sortie};
use super::timeline::Timeline;
use crate::scenario::{AirframeType, Radar, RelayCoverage, Role, Scenario};
use crate::units::{Hours, Km, Point2};
use bound::{endurance_bound, lower_bound};
use legs::{LegCtx, greedy_legs, spread_legs};
use thiserror::Error;
use track::{Job, Problem, simplify};

#[derive(Clone, Debug)]
pub struct RelayOptions {
    /// Sampling step of the planning.
    pub step_h: f64,
    /// Relay range is planned this much short of the real one; it must exceed `simplify_km`
    /// plus what two aircraft can drift apart between samples.
    pub margin_km: f64,
    /// How far ahead a relay starts heading for a UAV about to need it.
    pub lookahead_h: f64,
    /// The sampled track is simplified to within this distance (in space and time), so that
    /// relay missions carry a few hundred items rather than one per sample.
    pub simplify_km: f64,
    /// Work windows are cut into pieces this long, each grouped on its own: a UAV whose
    /// companions fly off elsewhere is handed to a relay nearer it rather than holding its
    /// first relay's whole duty apart from every other.
    pub piece_h: f64,
}

impl Default for RelayOptions {
    fn default() -> Self {
        RelayOptions {
            step_h: 10.0 / 3600.0,
            margin_km: 1.5,
            lookahead_h: 1.0,
            simplify_km: 1.0,
            piece_h: 1.0,
        }
    }
}

#[derive(Debug, Error, PartialEq)]
pub enum RelayError {
    #[error("{0} reconnaissance sorties need a relay, but no airframe type has role = \"relay\"")]
    NoRelayType(usize),
    #[error(
        "the time limit ran out while relays were planned ({0}); no relay plan, so no plan: allow more time, or plan with --no-relays"
    )]
    TimeLimit(String),
    #[error("no base owns a {0} airframe")]
    NoRelayAirframes(String),
    #[error("reconnaissance sortie {sortie} cannot be kept in relay range from {at_h:.2} h: {why}")]
    Uncoverable {
        sortie: String,
        at_h: f64,
        why: String,
    },
    #[error(
        "{refused} with take-offs delayed by at most {allowed_h:.2} h; delays of up to {delay_h:.2} h give a relay plan ({}): allow them with --relay-delay-max {delay_h:.2}",
        .delays.iter().map(|(s, d)| format!("{s} {d:.2} h later")).collect::<Vec<_>>().join(", ")
    )]
    NeedsDelay {
        refused: Box<RelayError>,
        allowed_h: f64,
        /// The smallest largest delay found that works.
        delay_h: f64,
        /// The delays that plan applies: (sortie, hours).
        delays: Vec<(String, f64)>,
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
/// [`super::FLOWN_ALLOWANCE`]; 1 % was measured short by 0.02 % on a 1 000-target scenario, and
/// 3 % short by 0.24 % on the paper scenario flown with 3 km turns.
const RELAY_FLOWN_ALLOWANCE: f64 = 0.04;

#[derive(Clone)]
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
    plan_relays_until(scenario, recon, opts, &|| false)
}

/// [`plan_relays`], giving up with [`RelayError::TimeLimit`] once `stop` returns true: a relay
/// plan is whole or none.
pub fn plan_relays_until(
    scenario: &Scenario,
    recon: &[Sortie],
    opts: &RelayOptions,
    stop: &dyn Fn() -> bool,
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
    let radars: Vec<Radar> = scenario.groups.iter().map(|g| g.radar.clone()).collect();
    let (t0, pos, jobs) = sample(scenario, &timelines, &radars, opts);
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

    let fleet = fleet_of(scenario, ty);
    if fleet.is_empty() {
        return Err(RelayError::NoRelayAirframes(ty.name.clone()));
    }
    // The timetable may use what the pre-takeoff check leaves: endurance less the reserve, less
    // the climb and descent, less the allowance for turns and WGS84 legs (as for reconnaissance).
    let climb_h =
        2.0 * ty.altitude.to_km().0 / super::CLIMB_ANGLE_DEG.to_radians().sin() / ty.speed.0;
    // Far from the origin the plane's shrink comes on top (see `super::flown_allowance`).
    let allowance = RELAY_FLOWN_ALLOWANCE + super::flown_allowance(super::reach_km(scenario))
        - super::FLOWN_ALLOWANCE;
    let budget =
        (ty.endurance.0 * (1.0 - scenario.options.reserve_fraction) - climb_h) / (1.0 + allowance);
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

    // The bounds look at whole work windows; the grouping at pieces of them.
    let mut problem = problem;
    problem.jobs = pieces(&problem.jobs, opts);
    let duties = duties(&problem, recon, stop)?;

    let lc = LegCtx {
        scenario,
        problem: &problem,
        duties: &duties,
        recon,
        ty,
        budget,
        turnaround,
        speed,
    };
    // Relief cuts spread so that airframes landing early fly again, or every leg as long as it
    // can serve: whichever flies fewer airframes (the spread one of equals).
    let spread = spread_legs(&lc, fleet.clone());
    let (mut legs, fleet) = match (spread, greedy_legs(&lc, fleet)) {
        (Some(s), Ok(g)) if legs::airframes(&g.0) < legs::airframes(&s.0) => g,
        (Some(s), _) => s,
        (None, g) => g?,
    };
    // Sorties, numbered per airframe in time order.
    legs.sort_by(|x, y| x.takeoff.total_cmp(&y.takeoff));
    let frame = scenario.frame();
    let mut flown = vec![0u32; fleet.len()];
    let mut sorties = Vec::new();
    for leg in &legs {
        let af = &fleet[leg.airframe];
        flown[leg.airframe] += 1;
        let base = &scenario.bases[af.base];
        let Duty { jobs, k0, track } = &duties[leg.duty];
        let mut path = vec![base.position];
        let mut times = vec![Hours(leg.takeoff)];
        let served: Vec<(f64, Point2)> = (leg.k0..=leg.k1)
            .map(|k| (problem.time(k), track[k - *k0]))
            .collect();
        for (t, p) in simplify(&served, opts.simplify_km) {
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
        let covers = jobs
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
        let covers = merge_covers(covers);
        sorties.push(Sortie {
            id: crate::scenario::ids::relay(&af.id, flown[leg.airframe]),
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
            flown: None,
        });
    }
    let airframes = flown.iter().filter(|&&n| n > 0).count() as u32;
    let mut notes = vec![format!(
        "{} by {airframes} {} {} serve {}; lower bound {lower_bound}: {bound_reason}",
        crate::words::of(sorties.len(), "relay sortie"),
        ty.name,
        if airframes == 1 {
            "airframe"
        } else {
            "airframes"
        },
        crate::words::count(duties.len() as u64, "duty", "duties")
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

/// Every reconnaissance sortie's position at every sample, and its work window (a job) when it
/// has one: (time of sample 0, positions, jobs).
fn sample(
    scenario: &Scenario,
    timelines: &[Timeline],
    radars: &[Radar],
    opts: &RelayOptions,
) -> (f64, Vec<Vec<Point2>>, Vec<Job>) {
    let t0 = timelines
        .iter()
        .map(Timeline::start)
        .fold(f64::INFINITY, f64::min);
    let t1 = timelines
        .iter()
        .map(Timeline::end)
        .fold(f64::NEG_INFINITY, f64::max);
    let samples = ((t1 - t0) / opts.step_h).ceil() as usize + 1;
    let mut pos = Vec::with_capacity(timelines.len());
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
                        radars.iter().any(|r| r.position.distance(here) <= r.radius)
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
    (t0, pos, jobs)
}

/// Each job cut into pieces of about `piece_h`; neighbours share their boundary sample, so the
/// UAV has a relay at every sample whichever duty each piece joins.
fn pieces(jobs: &[Job], opts: &RelayOptions) -> Vec<Job> {
    let len = ((opts.piece_h / opts.step_h).round() as usize).max(1);
    let mut out = Vec::new();
    for job in jobs {
        let mut a = job.start;
        loop {
            let b = (a + len).min(job.end);
            out.push(Job {
                recon: job.recon,
                start: a,
                end: b,
            });
            if b >= job.end {
                break;
            }
            a = b;
        }
    }
    out
}

/// One cover per served sortie and stretch: pieces of one work window served back to back by
/// the same relay read as one.
fn merge_covers(mut covers: Vec<Cover>) -> Vec<Cover> {
    covers.sort_by(|a, b| {
        a.sortie
            .cmp(&b.sortie)
            .then(a.from_h.0.total_cmp(&b.from_h.0))
    });
    let mut out: Vec<Cover> = Vec::with_capacity(covers.len());
    for c in covers {
        match out.last_mut() {
            Some(last) if last.sortie == c.sortie && c.from_h.0 <= last.to_h.0 + 1e-9 => {
                last.to_h = Hours(last.to_h.0.max(c.to_h.0));
            }
            _ => out.push(c),
        }
    }
    out.sort_by(|a, b| a.from_h.0.total_cmp(&b.from_h.0));
    out
}

/// The stretches of samples in which some job of `duty` is under way, in order.
fn spans_of(duty: &[usize], jobs: &[Job]) -> Vec<(usize, usize)> {
    let mut windows: Vec<(usize, usize)> =
        duty.iter().map(|&j| (jobs[j].start, jobs[j].end)).collect();
    windows.sort_unstable();
    let mut out: Vec<(usize, usize)> = Vec::with_capacity(windows.len());
    for (s, e) in windows {
        match out.last_mut() {
            Some(last) if s <= last.1 => last.1 = last.1.max(e),
            _ => out.push((s, e)),
        }
    }
    out
}

/// Jobs one relay serves together, and its track from sample `k0`.
struct Duty {
    jobs: Vec<usize>,
    k0: usize,
    track: Vec<Point2>,
}

/// Duties: jobs that one relay can serve together, grouped greedily in order of start.
fn duties(
    problem: &Problem<'_>,
    recon: &[Sortie],
    stop: &dyn Fn() -> bool,
) -> Result<Vec<Duty>, RelayError> {
    let mut order: Vec<usize> = (0..problem.jobs.len()).collect();
    order.sort_by_key(|&j| (problem.jobs[j].start, j));
    let mut duties: Vec<Duty> = Vec::new();
    let mut last_duty: std::collections::HashMap<usize, usize> = Default::default();
    for (n, j) in order.into_iter().enumerate() {
        if stop() {
            return Err(RelayError::TimeLimit(format!(
                "{n} of {} pieces of work grouped into duties",
                problem.jobs.len()
            )));
        }
        // The duty already serving this UAV's previous piece, else the first whose track stays
        // feasible with `j`, and that track.
        let recon_of = problem.jobs[j].recon;
        let previous = last_duty.get(&recon_of).copied();
        let mut tries: Vec<usize> = previous.into_iter().collect();
        tries.extend((0..duties.len()).filter(|&d| Some(d) != previous));
        let joined = tries.into_iter().find_map(|di| {
            let d = &duties[di];
            if !problem.may_share(&d.jobs, j) {
                return None;
            }
            let mut with = d.jobs.clone();
            with.push(j);
            problem
                .track_from(&with, Some((d.k0, &d.track)))
                .map(|t| (di, with, t))
        });
        match joined {
            Some((di, jobs, (k0, track))) => {
                duties[di] = Duty { jobs, k0, track };
                last_duty.insert(recon_of, di);
            }
            None => {
                let Some((k0, track)) = problem.track(&[j]) else {
                    return Err(RelayError::Uncoverable {
                        sortie: recon[problem.jobs[j].recon].id.clone(),
                        at_h: problem.time(problem.jobs[j].start),
                        why: "a relay cannot keep up with it".into(),
                    });
                };
                last_duty.insert(recon_of, duties.len());
                duties.push(Duty {
                    jobs: vec![j],
                    k0,
                    track,
                });
            }
        }
    }
    Ok(duties)
}

/// Every airframe of the relay type, base by base, with no flight booked yet.
fn fleet_of(scenario: &Scenario, ty: &AirframeType) -> Vec<Airframe> {
    let mut fleet: Vec<Airframe> = Vec::new();
    for (b, base) in scenario.bases.iter().enumerate() {
        for n in 1..=base.owns(&ty.name) {
            fleet.push(Airframe {
                id: crate::scenario::ids::airframe(&base.name, &ty.name, n),
                base: b,
                busy: vec![],
            });
        }
    }
    fleet
}
