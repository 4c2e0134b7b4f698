//! Level 3 (Algorithm 1, step 3): sorties to bases and physical airframes, in time.
//!
//! Constraints:
//! - **Capacity (Eq. 9)** counts airframes *in the air at once*: each of a base's owned
//!   airframes is a timeline, and a sortie is put on one of them, so a base never has more of a
//!   type in the air than it owns. An airframe flies again `turnaround` after it lands.
//!   (The paper's Table 5 flies four FY-1 from P01, which owns two, and two from P06, which
//!   owns none; this allocator cannot produce that.)
//! - **Endurance (Eq. 10)** per sortie against the *usable* endurance, `endurance × (1 −
//!   reserve_fraction)`: the pre-takeoff check applies the reserve to the Dubins-accurate
//!   length later, and a plan that check refuses is useless, so the planner keeps the reserve
//!   out of its own budget, and counts a sortie at what that check will count: its planned
//!   time plus 1 % (Dubins turns, WGS84 legs) plus the climb and descent at 8°
//!   ([`super::FLOWN_ALLOWANCE`], [`super::CLIMB_ANGLE_DEG`]). Options over it are never
//!   offered here.
//!
//! Objectives: least total flight time, then least exposure (the default, Eq. 11); least
//! exposure first; or least makespan (when the last airframe lands). Without a mission
//! deadline, capacity never makes a plan infeasible — a sortie waits for an airframe — so
//! under the time and exposure objectives each sortie takes its best base and the sorties are
//! list-scheduled longest first on that base's airframes; under makespan each sortie (longest
//! first) takes the base and airframe that land it earliest.

use crate::units::Hours;

/// One way to fly a job: from `base` on an airframe of type `airframe_type`.
#[derive(Clone, Debug, PartialEq)]
pub struct JobOption {
    pub base: usize,
    pub airframe_type: usize,
    pub time: Hours,
    pub exposure: Hours,
}

/// A sortie to be placed, with its feasible options (within endurance).
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    pub options: Vec<JobOption>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    /// Least total flight time (Eq. 11), then least time in radar range.
    FlightTime,
    /// Least time in radar range, then least total flight time.
    Exposure,
    /// Least time until the last airframe lands, then least flight time.
    Makespan,
}

/// Where and when a job flies.
#[derive(Clone, Debug, PartialEq)]
pub struct Assignment {
    pub option: usize,
    /// Airframe number at its base, 1-based, among the base's airframes of the type.
    pub airframe: u32,
    /// 1 for the airframe's first sortie, 2 for its second, …
    pub flight: u32,
    pub takeoff: Hours,
    pub landing: Hours,
}

/// Place every job. `owned(base, type)` is the fleet. Jobs without options are not placed
/// (`None`); the caller reports them.
pub fn allocate(
    jobs: &[Job],
    owned: &dyn Fn(usize, usize) -> u32,
    turnaround: Hours,
    objective: Objective,
) -> Vec<Option<Assignment>> {
    // Airframe timelines: (base, type) → free-at time and flights so far per airframe.
    let mut free: std::collections::BTreeMap<(usize, usize), Vec<(f64, u32)>> = Default::default();
    let timeline =
        |base: usize, ty: usize| -> Vec<(f64, u32)> { vec![(0.0, 0); owned(base, ty) as usize] };
    let key = |o: &JobOption| match objective {
        Objective::FlightTime | Objective::Makespan => (o.time.0, o.exposure.0),
        Objective::Exposure => (o.exposure.0, o.time.0),
    };
    // Longest first, ties by index: list scheduling's classic order.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    let longest = |j: &Job| {
        j.options
            .iter()
            .map(|o| o.time.0)
            .fold(f64::INFINITY, f64::min)
    };
    order.sort_by(|&a, &b| {
        longest(&jobs[b])
            .total_cmp(&longest(&jobs[a]))
            .then(a.cmp(&b))
    });
    let mut out = vec![None; jobs.len()];
    for j in order {
        let mut best: Option<(f64, f64, f64, usize, usize)> = None; // (k1, k2, landing, option, airframe)
        for (oi, o) in jobs[j].options.iter().enumerate() {
            let slots = free
                .entry((o.base, o.airframe_type))
                .or_insert_with(|| timeline(o.base, o.airframe_type));
            let Some((ai, &(at, _))) = slots
                .iter()
                .enumerate()
                .min_by(|x, y| x.1.0.total_cmp(&y.1.0).then(x.0.cmp(&y.0)))
            else {
                continue;
            };
            let landing = at + o.time.0;
            let (k1, k2) = key(o);
            let cand = match objective {
                Objective::Makespan => (landing, k1, k2, oi, ai),
                _ => (k1, k2, landing, oi, ai),
            };
            let better = match &best {
                None => true,
                Some(b) => (cand.0, cand.1, cand.2)
                    .partial_cmp(&(b.0, b.1, b.2))
                    .is_some_and(|c| c == std::cmp::Ordering::Less),
            };
            if better {
                best = Some(cand);
            }
        }
        if let Some((_, _, _, oi, ai)) = best {
            let o = &jobs[j].options[oi];
            let slots = free.entry((o.base, o.airframe_type)).or_default();
            let (at, flights) = slots[ai];
            let landing = at + o.time.0;
            slots[ai] = (landing + turnaround.0, flights + 1);
            out[j] = Some(Assignment {
                option: oi,
                airframe: ai as u32 + 1,
                flight: flights + 1,
                takeoff: Hours(at),
                landing: Hours(landing),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opt(base: usize, time: f64) -> JobOption {
        JobOption {
            base,
            airframe_type: 0,
            time: Hours(time),
            exposure: Hours(time / 2.0),
        }
    }

    #[test]
    fn never_more_in_the_air_than_owned() {
        // Base 0 owns one airframe; three jobs prefer it. Flight-time objective: they wait.
        let jobs = vec![
            Job {
                options: vec![opt(0, 3.0), opt(1, 4.0)],
            },
            Job {
                options: vec![opt(0, 2.0), opt(1, 3.0)],
            },
            Job {
                options: vec![opt(0, 1.0), opt(1, 1.5)],
            },
        ];
        let owned = |b: usize, _t: usize| if b == 0 { 1 } else { 2 };
        let a = allocate(&jobs, &owned, Hours(1.0), Objective::FlightTime);
        let a: Vec<Assignment> = a.into_iter().map(|x| x.expect("placed")).collect();
        assert!(a.iter().all(|x| x.option == 0 && x.airframe == 1));
        // 0–3, 4–6, 7–8: one at a time, turnaround respected.
        let mut spans: Vec<(f64, f64)> = a.iter().map(|x| (x.takeoff.0, x.landing.0)).collect();
        spans.sort_by(|p, q| p.0.total_cmp(&q.0));
        assert_eq!(spans, vec![(0.0, 3.0), (4.0, 6.0), (7.0, 8.0)]);
        // Makespan objective spreads them over both bases instead.
        let m = allocate(&jobs, &owned, Hours(1.0), Objective::Makespan);
        let last = m.iter().flatten().map(|x| x.landing.0).fold(0.0, f64::max);
        assert!(last <= 3.0 + 1e-12, "makespan {last}");
    }

    #[test]
    fn jobs_without_options_are_not_placed() {
        let jobs = vec![Job { options: vec![] }];
        let a = allocate(&jobs, &|_, _| 1, Hours(1.0), Objective::FlightTime);
        assert_eq!(a, vec![None]);
    }
}
