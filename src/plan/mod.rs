//! Planning: from a validated scenario to a [`Plan`] — the paper's Algorithm 1 end to end.
//! Pure: no I/O, no clock (the caller passes `stop` for a time limit), seeded randomness.
//!
//! The levels and the modules that own them:
//! 1. [`cluster`] — single-linkage clustering of subgroups into target groups (Eq. 12).
//!    K is chosen automatically as the fewest groups whose sorties fit the fleet, its bases
//!    and its endurance, unless [`PlanOptions::clusters`] forces it. Chosen automatically,
//!    each sensor gets its own grouping (an S-2 route over the same targets is shorter than an
//!    S-1 route, so it often fits in fewer groups); the clusters are then named by sensor
//!    ("S-1 A", "S-2 A", …), and all sorties share the fleet in one allocation. The fewest K
//!    is searched two ways and the smaller taken: the K-cut of Eq. 12 as written (K = 1, 2, …;
//!    small scenarios only) and divisive single linkage (split only the groups that do not fit,
//!    each at its longest link), which avoids single linkage's chaining.
//!    By default ([`Split::Cost`]) that split is then improved by [`split`]'s local search over
//!    which subgroups each sortie flies, by what the sorties cost to fly (docs/planner.md).
//! 2. [`routes`] / [`entry_exit`] — the global route of a group between its subgroups
//!    (subgroups as points: the centroid of their targets) and each subgroup's entry and exit
//!    (Algorithm 3).
//! 3. [`allocate`] — sorties to bases and airframes (capacity Eq. 9, endurance Eq. 10,
//!    turnaround).
//! 4. [`routes`] — the local route inside each subgroup, entry to exit.
//! 5. [`sensors`] — the flown polyline per sensor (S-1 imaging legs, S-2 disc touching), its
//!    order then shortened by what that sensor flies ([`reorder`]).
//! 6. [`exposure`] — time inside (t1) and outside (t2) radar range, exact per segment.
//!
//! Readings we take (stated where the paper is silent or self-contradictory):
//! - The scenario is a local plane in km; flight distance is the Euclidean polyline length in
//!   the plane, time is length over the airframe type's cruise speed.
//! - A reconnaissance airframe carries one sensor per sortie; every target needs one
//!   observation by each of the scenario's `required_sensors`. Each target group is flown by
//!   one sortie per required sensor, each with the route that suits its sensor (the paper
//!   flies S-1 and S-2 on one route; [`paper`] does that).
//! - Level 2–4 routes are computed for each of the (up to [`MAX_BASES`]) bases nearest the
//!   group, and level 3 chooses among them, so "the base nearest the group" (Algorithm 1,
//!   step 3) becomes "the base that serves the objective with an airframe free".
//! - Endurance is planned against `endurance × (1 − reserve_fraction)` (see [`allocate`]).
//! - The objective (least flight time, least exposure, least makespan) acts where the plan has
//!   a choice between whole sorties — which base and airframe fly each, and when. Routes are
//!   the shortest the engine finds under every objective; the exposure objective does not
//!   bend routes around radar discs (the targets lie inside them anyway).

pub mod aco;
pub mod allocate;
pub mod bounds;
pub mod cluster;
pub mod entry_exit;
pub mod exposure;
pub mod fixed;
pub mod model;
mod notes;
pub mod paper;
pub mod ranges;
pub mod relay;
pub mod reorder;
pub mod routes;
mod search;
pub mod sensors;
mod split;
pub mod timeline;

pub use allocate::Objective;
pub use model::{
    Cluster, Cover, Delay, Flown, Observation, PLAN_SCHEMA, Plan, RelaySummary, Sortie, Totals,
};

use crate::scenario::{Role, Scenario, SensorKind};
use crate::units::{Hours, Km, Point2};
use allocate::{Job, JobOption};
use rayon::prelude::*;
use sensors::SensorRoute;
use std::collections::{BTreeMap, HashMap};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use thiserror::Error;

/// The colony run that prices the split's moves ([`split`]): a few ants, each tour polished by
/// the engine's local search; the chosen split's sorties then get the full run.
const SPLIT_ITERATIONS: usize = 3;
const SPLIT_ANTS: usize = 4;

/// The colony run for a sortie's tour through all its targets at once ([`Ctx::sensor_routes`]).
const WHOLE_ITERATIONS: usize = 10;
const WHOLE_ANTS: usize = 8;

/// Above this many targets a sortie's routes keep the order given ([`Ctx::sensor_routes`]):
/// the reorder pass and its colony grow faster than the targets (1.1 s for each of the
/// hundreds-of-targets groups the search for K tries on 1 000 targets, 8× the whole plan),
/// and a group that large is one no airframe can fly in one sortie anyway (the largest
/// sorties that fit are about 70 targets: the paper's, and 40 on generated scenarios).
const REORDER_MAX_TARGETS: usize = 150;

/// How many of the bases nearest a target group get their own routes to it.
pub const MAX_BASES: usize = 4;

/// Share of a sortie's planned time added, at least, for what the flown mission has on top of
/// the planning polyline: Dubins turns (about 0.3 % on the paper's S-1 routes) and WGS84 legs.
/// Scenarios that reach far from their origin get more (see [`flown_allowance`]).
pub const FLOWN_ALLOWANCE: f64 = 0.01;

/// The turns' share of [`flown_allowance`], with room over the 0.3 % measured.
const TURN_ALLOWANCE: f64 = 0.005;

/// Mean Earth radius, km: the plane's shrink below is a sphere's, 0.3 % off the ellipsoid's.
const EARTH_RADIUS_KM: f64 = 6371.0;

/// Share of a sortie's planned time added for what its flown mission has on top: the turns,
/// and the plane's shrink. The scenario's plane is tangent at its origin, and a ground distance
/// r km out projects onto it shortened along the radius by cos(asin(r / R)); so a route whose
/// every point lies within `r` of the origin flies at most 1 / cos(asin(r / R)) times its
/// plane length (0.6 % at 700 km, 4.6 % at 1 900 km). `reach_km` is the farthest a route can
/// go: the farthest base or target, and a sensor's range beyond.
pub fn flown_allowance(reach_km: f64) -> f64 {
    let s = (reach_km / EARTH_RADIUS_KM).clamp(0.0, 0.99);
    let shrink = 1.0 / (1.0 - s * s).sqrt() - 1.0;
    (TURN_ALLOWANCE + shrink).max(FLOWN_ALLOWANCE)
}

/// The climb and descent angle the pre-takeoff check assumes (`sortie export`'s default).
pub const CLIMB_ANGLE_DEG: f64 = 8.0;

#[derive(Clone, Debug)]
pub struct PlanOptions {
    /// Overrides the scenario's seed.
    pub seed: Option<u64>,
    /// Forces K, the number of target groups.
    pub clusters: Option<usize>,
    pub objective: Objective,
    /// Reproduce the paper as written ([`paper`]).
    pub paper: bool,
    /// How target subgroups are split into sorties (level 1).
    pub split: Split,
    /// Route engine settings; its seed is derived from the plan's.
    pub colony: aco::Params,
    /// Plan communication relays for the reconnaissance sorties ([`relay`]).
    pub relays: bool,
    /// How much a reconnaissance take-off may be delayed so that fewer relays serve.
    pub relay_max_delay: Hours,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            seed: None,
            clusters: None,
            objective: Objective::FlightTime,
            paper: false,
            split: Split::Cost,
            colony: aco::Params::default(),
            relays: true,
            relay_max_delay: Hours(4.0),
        }
    }
}

/// How level 1 splits the target subgroups into sorties.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// Single linkage as the paper's Algorithm 1 (the fewest groups that fit, split at their
    /// longest link), then a local search over the split by what the sorties cost to fly
    /// ([`split`]); the single-linkage split is kept where it scores better.
    Cost,
    /// Single linkage only: the paper's level 1 (the ablation of [`Split::Cost`]).
    Linkage,
}

/// What the planner is doing, for a progress bar.
#[derive(Clone, Debug, PartialEq)]
pub enum Progress {
    /// A new stage; `total` routes will be computed in it.
    Stage { name: String, total: usize },
    /// Routes computed so far in the current stage.
    Routes { done: usize },
    /// A new stage with nothing to count (relays, for one).
    Step { name: String },
}

#[derive(Debug, Error, PartialEq)]
pub enum PlanError {
    #[error("the scenario has no targets")]
    NoTargets,
    #[error("capacity (Eq. 9): no base owns a reconnaissance airframe")]
    NoRecon,
    #[error("required sensor {0:?} is not defined in the scenario")]
    UnknownSensor(String),
    #[error("--clusters {asked}: the scenario has {groups} subgroups, so K must be 1 to {groups}")]
    BadClusterCount { asked: usize, groups: usize },
    /// A sortie cannot be flown within endurance from any base (Eq. 10).
    #[error("endurance (Eq. 10): {0}")]
    Endurance(String),
    #[error("reproduction mode: {0}")]
    Paper(String),
    #[error("relays: {0}")]
    Relay(#[from] relay::RelayError),
}

/// Plan a scenario. `progress` hears about stages and routes; `stop` returning true makes
/// the route engine finish with the best routes found so far.
pub fn plan(
    scenario: &Scenario,
    opts: &PlanOptions,
    progress: &(dyn Fn(Progress) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Plan, PlanError> {
    let ctx = Ctx::new(scenario, opts)?;
    if opts.paper {
        return paper::plan(&ctx, progress, stop);
    }
    let dendrogram = cluster::Dendrogram::new(&ctx.targets);
    if opts.clusters.is_some() {
        let (ev, notes) = search::choose(&ctx, opts, &dendrogram, progress, stop)?;
        return ctx.assemble(ev, notes, progress, stop);
    }
    // Each sensor gets the grouping that suits it: S-2 routes are shorter than S-1 routes over
    // the same targets, so they often fit in fewer, larger groups.
    let subs: Vec<Ctx> = if ctx.sensors.len() > 1 {
        ctx.sensors
            .iter()
            .map(|&s| Ctx {
                sensors: vec![s],
                ..ctx.clone()
            })
            .collect()
    } else {
        vec![ctx.clone()]
    };
    let mut per = Vec::new();
    for sub in &subs {
        per.push(search::choose(sub, opts, &dendrogram, progress, stop)?);
    }
    let by_cost = match opts.split {
        Split::Cost => Some(ctx.by_cost(&subs, &per, progress, stop)),
        Split::Linkage => None,
    };
    let (ev, notes) = ctx.combine(per, progress, stop)?;
    let (ev, notes) = match by_cost {
        Some(Ok((better, mut better_notes))) if ctx.score_less(&better, &ev) => {
            better_notes.push(format!(
                "sorties: split by cost, {} sorties, {:.1} h of flight, {:.2} h in radar range; single linkage alone: \
                 {} sorties, {:.1} h, {:.2} h",
                better.jobs.len(),
                ctx.totals(&better).0,
                ctx.totals(&better).1,
                ev.jobs.len(),
                ctx.totals(&ev).0,
                ctx.totals(&ev).1,
            ));
            (better, better_notes)
        }
        Some(_) => {
            let mut notes = notes;
            notes.push(
                "sorties: the local search over the split by cost found nothing better than single linkage"
                    .to_string(),
            );
            (ev, notes)
        }
        None => {
            let mut notes = notes;
            notes.push("sorties: single linkage only (--split linkage)".to_string());
            (ev, notes)
        }
    };
    ctx.assemble(ev, notes, progress, stop)
}

/// What every level needs to know about the scenario, computed once.
#[derive(Clone)]
pub(crate) struct Ctx<'a> {
    pub sc: &'a Scenario,
    pub seed: u64,
    pub params: aco::Params,
    pub objective: Objective,
    /// Scenario group indices that have targets; planning indices refer to this list.
    pub groups: Vec<usize>,
    pub targets: Vec<Vec<Point2>>,
    /// Representative points of the subgroups (centroids; radar points in paper mode).
    pub reps: Vec<Point2>,
    /// (base, airframe type) pairs with at least one reconnaissance airframe.
    pub recon: Vec<(usize, usize)>,
    /// Required sensors (scenario indices).
    pub sensors: Vec<usize>,
    pub leg: Km,
    pub relays: bool,
    /// Zero when take-offs must stay where allocation put them (the makespan objective).
    pub relay_max_delay: Hours,
    /// What a sortie's flown mission adds to its planned time ([`flown_allowance`]).
    pub flown_allowance: f64,
}

/// One way to fly a target group from one base: the order, and one route per sensor.
#[derive(Clone, Debug)]
pub(crate) struct Candidate {
    pub base: usize,
    pub order: routes::TargetOrder,
    pub routes: Vec<SensorRoute>,
    pub lengths: Vec<f64>,
    pub inside: Vec<f64>,
}

/// A plan for one K before it becomes a [`Plan`].
#[derive(Clone)]
pub(crate) struct Evaluation {
    pub clusters: Vec<Vec<usize>>,
    pub candidates: Vec<Vec<Candidate>>,
    /// Display names of the clusters ("A", "B", …).
    pub names: Vec<String>,
    /// One job per cluster and sensor; `assignments[i]` places `jobs[i]`.
    pub jobs: Vec<JobRef>,
    pub assignments: Vec<allocate::Assignment>,
}

/// A sortie to place: which cluster, which sensor, its options and where they come from.
#[derive(Clone, Debug)]
pub(crate) struct JobRef {
    pub cluster: usize,
    /// Scenario sensor index.
    pub sensor: usize,
    /// Index of the sensor's route in the candidates' `routes`.
    pub route: usize,
    pub job: Job,
    /// The candidate (of the cluster's) behind each option.
    pub which: Vec<usize>,
}

/// Why a clustering cannot be flown.
#[derive(Clone, Debug)]
pub(crate) struct Infeasible {
    /// Clusters with a sortie that fits no base's airframes.
    pub failing: Vec<usize>,
    /// The worst shortfall, in words.
    pub why: String,
}

/// Local routes by (subgroup, entry, exit).
pub(crate) type LocalCache = Mutex<HashMap<(usize, usize, usize), Vec<usize>>>;

#[derive(Default)]
struct Cache {
    candidates: HashMap<Vec<usize>, Vec<Candidate>>,
    local: LocalCache,
}

impl<'a> Ctx<'a> {
    pub(crate) fn new(sc: &'a Scenario, opts: &PlanOptions) -> Result<Self, PlanError> {
        let seed = opts.seed.unwrap_or(sc.options.seed);
        let groups: Vec<usize> = (0..sc.groups.len())
            .filter(|&g| !sc.groups[g].targets.is_empty())
            .collect();
        if groups.is_empty() {
            return Err(PlanError::NoTargets);
        }
        let targets: Vec<Vec<Point2>> = groups
            .iter()
            .map(|&g| sc.groups[g].targets.iter().map(|t| t.position).collect())
            .collect();
        let reps = if opts.paper {
            groups
                .iter()
                .map(|&g| sc.groups[g].radar.position)
                .collect()
        } else {
            targets
                .iter()
                .map(|ts| {
                    let n = ts.len() as f64;
                    Point2::new(
                        ts.iter().map(|p| p.x).sum::<f64>() / n,
                        ts.iter().map(|p| p.y).sum::<f64>() / n,
                    )
                })
                .collect()
        };
        let mut recon = Vec::new();
        for (b, base) in sc.bases.iter().enumerate() {
            for (t, a) in sc.airframes.iter().enumerate() {
                if a.role == Role::Recon && base.owns(&a.name) > 0 {
                    recon.push((b, t));
                }
            }
        }
        if recon.is_empty() && !opts.paper {
            return Err(PlanError::NoRecon);
        }
        let sensors = sc
            .required_sensors
            .iter()
            .map(|name| {
                sc.sensors
                    .iter()
                    .position(|s| &s.name == name)
                    .ok_or_else(|| PlanError::UnknownSensor(name.clone()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let turn = sc
            .airframes
            .iter()
            .filter(|a| a.role == Role::Recon)
            .map(|a| a.turn_radius)
            .fold(
                crate::units::Metres(0.0),
                |m, r| if r.0 > m.0 { r } else { m },
            );
        Ok(Ctx {
            sc,
            seed,
            // One thread per route: the planner runs routes of different groups in parallel.
            params: aco::Params {
                seed,
                threads: 1,
                ..opts.colony.clone()
            },
            objective: opts.objective,
            groups,
            targets,
            reps,
            recon,
            sensors,
            leg: sensors::imaging_leg_length(turn),
            relays: opts.relays,
            // The paper flies every sortie at once; makespan would only lose by a delay.
            relay_max_delay: if opts.paper || opts.objective == Objective::Makespan {
                Hours(0.0)
            } else {
                opts.relay_max_delay
            },
            flown_allowance: flown_allowance(reach_km(sc)),
        })
    }

    /// The flight time the pre-takeoff check will count for a sortie planned at `time`:
    /// with [`flown_allowance`] for Dubins turns and WGS84 distances, and the climb and
    /// descent at [`CLIMB_ANGLE_DEG`] to and from cruise altitude.
    pub(crate) fn needed(&self, airframe_type: usize, time: Hours) -> Hours {
        let a = &self.sc.airframes[airframe_type];
        let climb = Km(2.0 * a.altitude.to_km().0 / CLIMB_ANGLE_DEG.to_radians().sin());
        time * (1.0 + self.flown_allowance) + climb / a.speed
    }

    pub(crate) fn usable(&self, airframe_type: usize) -> Hours {
        let a = &self.sc.airframes[airframe_type];
        a.endurance * (1.0 - self.sc.options.reserve_fraction)
    }

    /// The bases (scenario indices) nearest a cluster that own reconnaissance airframes.
    fn candidate_bases(&self, members: &[usize]) -> Vec<usize> {
        let mut bases: Vec<usize> = self.recon.iter().map(|r| r.0).collect();
        bases.dedup();
        let dist = |b: usize| {
            let p = self.sc.bases[b].position;
            members
                .iter()
                .map(|&g| p.distance(self.reps[g]).0)
                .fold(f64::INFINITY, f64::min)
        };
        bases.sort_by(|&a, &b| dist(a).total_cmp(&dist(b)).then(a.cmp(&b)));
        bases.truncate(MAX_BASES);
        bases
    }

    /// The sensor routes of one target order from `base`, each sensor's order then shortened
    /// by what it flies ([`reorder`]; never longer than the order as given). The pass starts
    /// from the order given and, when `whole`, from the route engine's tour through all the
    /// targets at once (the order given comes subgroup by subgroup); the shorter is kept.
    pub(crate) fn sensor_routes(
        &self,
        base: Point2,
        order: &routes::TargetOrder,
        params: &aco::Params,
        stop: &(dyn Fn() -> bool + Sync),
        whole: bool,
    ) -> Vec<SensorRoute> {
        if order.targets.len() > REORDER_MAX_TARGETS {
            return self.sensor_routes_as_ordered(base, order);
        }
        let targets = self.order_targets(order);
        let given: Vec<Point2> = targets.iter().map(|t| t.position).collect();
        let mut starts = vec![(0..given.len()).collect::<Vec<usize>>()];
        if whole {
            // A short colony run: its tours are polished by the engine's local search, and
            // the pass below polishes the better of the two starts again.
            let whole_params = aco::Params {
                seed: routes::mix_seed(params.seed, &[given.len() as u64, 0x5752]),
                iterations: params.iterations.min(WHOLE_ITERATIONS),
                ants: params.ants.min(WHOLE_ANTS),
                ..params.clone()
            };
            starts.push(routes::global_order(base, &given, &whole_params, stop));
        }
        let shorter = |a: SensorRoute, b: SensorRoute| {
            if exposure::path_length(&b.path).0 < exposure::path_length(&a.path).0 - 1e-9 {
                b
            } else {
                a
            }
        };
        self.sensors
            .iter()
            .map(|&s| {
                let sensor = &self.sc.sensors[s];
                let mut best: Option<SensorRoute> = None;
                for (k, start) in starts.iter().enumerate() {
                    if k > 0 && *start == starts[0] {
                        continue;
                    }
                    let ts: Vec<&crate::scenario::Target> =
                        start.iter().map(|&i| targets[i]).collect();
                    let centres: Vec<Point2> = ts.iter().map(|t| t.position).collect();
                    let pick = |o: &[usize]| -> Vec<&crate::scenario::Target> {
                        o.iter().map(|&i| ts[i]).collect()
                    };
                    let route = match &sensor.kind {
                        SensorKind::Optical { range } => {
                            let as_given = sensors::optical_route(base, &ts, *range, &sensor.name);
                            let (o, touch) =
                                reorder::optical(base, &centres, sensors::optical_aim(*range));
                            let flown = sensors::optical_route_through(
                                base,
                                &pick(&o),
                                *range,
                                &sensor.name,
                                &touch,
                            );
                            shorter(as_given, flown)
                        }
                        SensorKind::SideLooking { side, swath } => {
                            let geo = sensors::ImagingLeg::new(*side, *swath, self.leg);
                            let as_given = sensors::side_looking_route(
                                base,
                                &ts,
                                *side,
                                *swath,
                                self.leg,
                                &sensor.name,
                            );
                            let (o, dirs) = reorder::side_looking(base, &centres, &geo);
                            let flown = sensors::side_looking_along(
                                base,
                                &pick(&o),
                                &geo,
                                &dirs,
                                &sensor.name,
                            );
                            shorter(as_given, flown)
                        }
                    };
                    best = Some(match best {
                        Some(b) => shorter(b, route),
                        None => route,
                    });
                }
                best.unwrap_or(SensorRoute {
                    path: vec![base, base],
                    observations: vec![],
                })
            })
            .collect()
    }

    /// The sensor routes of one target order from `base`, in that order (the paper's mode).
    pub(crate) fn sensor_routes_as_ordered(
        &self,
        base: Point2,
        order: &routes::TargetOrder,
    ) -> Vec<SensorRoute> {
        let targets = self.order_targets(order);
        self.sensors
            .iter()
            .map(|&s| {
                let sensor = &self.sc.sensors[s];
                match &sensor.kind {
                    SensorKind::Optical { range } => {
                        sensors::optical_route(base, &targets, *range, &sensor.name)
                    }
                    SensorKind::SideLooking { side, swath } => sensors::side_looking_route(
                        base,
                        &targets,
                        *side,
                        *swath,
                        self.leg,
                        &sensor.name,
                    ),
                }
            })
            .collect()
    }

    fn order_targets(&self, order: &routes::TargetOrder) -> Vec<&crate::scenario::Target> {
        order
            .targets
            .iter()
            .map(|&(g, t)| &self.sc.groups[self.groups[g]].targets[t])
            .collect()
    }

    fn local_solver<'c>(
        &'c self,
        params: &'c aco::Params,
        cache: &'c LocalCache,
        stop: &'c (dyn Fn() -> bool + Sync),
    ) -> impl Fn(usize, usize, usize) -> Vec<usize> + Sync + 'c {
        move |g, entry, exit| {
            if let Ok(c) = cache.lock()
                && let Some(o) = c.get(&(g, entry, exit))
            {
                return o.clone();
            }
            // The seed depends only on the call, so the cache cannot make runs differ.
            let p = aco::Params {
                seed: routes::mix_seed(params.seed, &[g as u64, entry as u64, exit as u64]),
                ..params.clone()
            };
            let o = routes::local_order(&self.targets[g], entry, exit, &p, stop);
            if let Ok(mut c) = cache.lock() {
                c.insert((g, entry, exit), o.clone());
            }
            o
        }
    }

    /// The route through a cluster's `members` from base `b` — global order between the
    /// subgroups, entries and exits, local orders — in planning indices.
    pub(crate) fn cluster_order(
        &self,
        b: usize,
        members: &[usize],
        params: &aco::Params,
        local: &(dyn Fn(usize, usize, usize) -> Vec<usize> + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> routes::TargetOrder {
        let base = self.sc.bases[b].position;
        let reps: Vec<Point2> = members.iter().map(|&g| self.reps[g]).collect();
        let targets: Vec<Vec<Point2>> = members.iter().map(|&g| self.targets[g].clone()).collect();
        let p = aco::Params {
            seed: routes::mix_seed(params.seed, &[b as u64, members[0] as u64]),
            ..params.clone()
        };
        let local_m = |i: usize, e: usize, x: usize| local(members[i], e, x);
        let mut order = routes::target_order(base, &reps, &targets, &p, stop, &local_m);
        order.subgroups = order.subgroups.iter().map(|&i| members[i]).collect();
        order.targets = order
            .targets
            .iter()
            .map(|&(i, t)| (members[i], t))
            .collect();
        order
    }

    fn candidates(
        &self,
        members: &[usize],
        params: &aco::Params,
        local: &(dyn Fn(usize, usize, usize) -> Vec<usize> + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Vec<Candidate> {
        let radars: Vec<crate::scenario::Radar> =
            self.sc.groups.iter().map(|g| g.radar.clone()).collect();
        let mut bases = self.candidate_bases(members);
        if params.iterations < self.params.iterations {
            // The quick search for K only asks whether a group fits: its nearest base will do.
            bases.truncate(1);
        }
        bases
            .into_iter()
            .map(|b| {
                let base = self.sc.bases[b].position;
                let order = self.cluster_order(b, members, params, local, stop);
                let routes = self.sensor_routes(base, &order, params, stop, true);
                let lengths = routes
                    .iter()
                    .map(|r| exposure::path_length(&r.path).0)
                    .collect();
                let inside = routes
                    .iter()
                    .map(|r| exposure::inside_length(&r.path, &radars).0)
                    .collect();
                Candidate {
                    base: b,
                    order,
                    routes,
                    lengths,
                    inside,
                }
            })
            .collect()
    }

    /// Plan one clustering. Err: which clusters cannot be flown, and the worst shortfall.
    fn evaluate(
        &self,
        clusters: &[Vec<usize>],
        params: &aco::Params,
        cache: &mut Cache,
        progress: &(dyn Fn(Progress) + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Evaluation, Infeasible> {
        let todo: Vec<&Vec<usize>> = clusters
            .iter()
            .filter(|c| !cache.candidates.contains_key(*c))
            .collect();
        progress(Progress::Stage {
            name: format!("K = {}", clusters.len()),
            total: todo.len(),
        });
        let done = AtomicUsize::new(0);
        let local = self.local_solver(params, &cache.local, stop);
        let fresh: Vec<(Vec<usize>, Vec<Candidate>)> = todo
            .par_iter()
            .map(|c| {
                let cands = self.candidates(c, params, &local, stop);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(Progress::Routes { done: d });
                ((*c).clone(), cands)
            })
            .collect();
        cache.candidates.extend(fresh);
        let candidates: Vec<Vec<Candidate>> = clusters
            .iter()
            .map(|c| cache.candidates.get(c).cloned().unwrap_or_default())
            .collect();

        let mut jobs = Vec::new();
        let mut worst: Option<(f64, String)> = None;
        let mut failing = Vec::new();
        for (ci, cands) in candidates.iter().enumerate() {
            for si in 0..self.sensors.len() {
                let mut options = Vec::new();
                let mut which = Vec::new();
                let mut shortfall: Option<(f64, String)> = None;
                for (k, c) in cands.iter().enumerate() {
                    for &(b, t) in self.recon.iter().filter(|r| r.0 == c.base) {
                        let a = &self.sc.airframes[t];
                        let time = Km(c.lengths[si]) / a.speed;
                        let usable = self.usable(t);
                        let needed = self.needed(t, time);
                        if needed.0 <= usable.0 {
                            options.push(JobOption {
                                base: b,
                                airframe_type: t,
                                time,
                                exposure: Km(c.inside[si]) / a.speed,
                            });
                            which.push(k);
                        } else if shortfall.as_ref().is_none_or(|s| needed.0 - usable.0 < s.0) {
                            shortfall = Some((
                                needed.0 - usable.0,
                                format!(
                                    "target group {} ({}): its {} sortie is {:.1} km = {:.2} h from {} at {} km/h, \
                                     {:.2} h with climb, descent and turns; {} may fly {:.2} h ({} h less the {:.0} % \
                                     reserve): over by {:.2} h",
                                    cluster::cluster_name(ci),
                                    self.group_list(&c.order.subgroups),
                                    self.sc.sensors[self.sensors[si]].name,
                                    c.lengths[si],
                                    time.0,
                                    self.sc.bases[b].name,
                                    a.speed.0,
                                    needed.0,
                                    a.name,
                                    usable.0,
                                    a.endurance.0,
                                    self.sc.options.reserve_fraction * 100.0,
                                    needed.0 - usable.0
                                ),
                            ));
                        }
                    }
                }
                if options.is_empty() {
                    failing.push(ci);
                    if let Some(s) = shortfall
                        && worst.as_ref().is_none_or(|w| s.0 > w.0)
                    {
                        worst = Some(s);
                    }
                }
                jobs.push(JobRef {
                    cluster: ci,
                    sensor: self.sensors[si],
                    route: si,
                    job: Job { options },
                    which,
                });
            }
        }
        if !failing.is_empty() {
            failing.dedup();
            // A group that does not fit is split and never asked about again.
            for &ci in &failing {
                cache.candidates.remove(&clusters[ci]);
            }
            return Err(Infeasible {
                failing,
                why: worst.map_or_else(|| "no base can fly it".to_string(), |w| w.1),
            });
        }
        let assignments = self.allocate(&jobs)?;
        Ok(Evaluation {
            clusters: clusters.to_vec(),
            candidates,
            names: (0..clusters.len()).map(cluster::cluster_name).collect(),
            jobs,
            assignments,
        })
    }

    /// The single-linkage plan from one evaluation per sensor (`per`, from [`search::choose`]):
    /// one allocation over them all, on common clusters when every sensor chose the same.
    fn combine(
        &self,
        mut per: Vec<(Evaluation, Vec<String>)>,
        progress: &(dyn Fn(Progress) + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<(Evaluation, Vec<String>), PlanError> {
        if per.len() > 1 && per.iter().all(|(e, _)| e.clusters == per[0].0.clusters) {
            let clusters = per[0].0.clusters.clone();
            let ev = self
                .evaluate(
                    &clusters,
                    &self.params,
                    &mut Cache::default(),
                    progress,
                    stop,
                )
                .map_err(|inf| PlanError::Endurance(inf.why))?;
            let mut notes = per.swap_remove(0).1;
            // The other sensors' notes, where they say something new (a time limit that cut
            // their search short).
            for (_, more) in per {
                for n in more {
                    if !notes.contains(&n) {
                        notes.push(n);
                    }
                }
            }
            notes.push("clusters: the same target groups suit every sensor".to_string());
            Ok((ev, notes))
        } else if per.len() > 1 {
            self.merge(per).map_err(|inf| PlanError::Endurance(inf.why))
        } else {
            per.pop()
                .ok_or_else(|| PlanError::Endurance("no sensor to plan".to_string()))
        }
    }

    /// Level 1 by cost ([`split`]): each sensor's single-linkage split improved by the local
    /// search, its sorties planned with the full route engine, all in one allocation.
    fn by_cost(
        &self,
        subs: &[Ctx],
        per: &[(Evaluation, Vec<String>)],
        progress: &(dyn Fn(Progress) + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<(Evaluation, Vec<String>), Infeasible> {
        let mut out = Vec::new();
        for (sub, (ev, notes)) in subs.iter().zip(per) {
            progress(Progress::Stage {
                name: "sorties by cost".to_string(),
                total: 0,
            });
            // A short colony run prices the moves (most routes here are small enough to be
            // solved exactly anyway); the chosen split then gets the full one.
            let quick = aco::Params {
                iterations: sub.params.iterations.min(SPLIT_ITERATIONS),
                ants: sub.params.ants.min(SPLIT_ANTS),
                ..sub.params.clone()
            };
            let found = split::improve(sub, &ev.clusters, &quick, stop);
            let mut notes = notes.clone();
            let sensor = sub
                .sensors
                .iter()
                .map(|&s| self.sc.sensors[s].name.as_str())
                .collect::<Vec<_>>()
                .join(", ");
            let improved = if found.moves == 0 {
                None
            } else {
                // Sorties the search left as single linkage made them are planned already, with
                // the same colony (a cluster's routes depend on its sorted members alone).
                let mut cache = Cache::default();
                for (c, cands) in ev.clusters.iter().zip(&ev.candidates) {
                    if c.is_sorted() {
                        cache.candidates.insert(c.clone(), cands.clone());
                    }
                }
                match sub.evaluate(&found.clusters, &sub.params, &mut cache, progress, stop) {
                    Ok(better) => Some(better),
                    Err(inf) => {
                        notes.push(format!(
                            "sorties by cost ({sensor}): the {} sorties the search found did not \
                             fit once planned with the full colony ({}), so single linkage's {} are kept",
                            found.clusters.len(),
                            inf.why,
                            ev.clusters.len()
                        ));
                        None
                    }
                }
            };
            match improved {
                Some(better) => {
                    notes.push(format!(
                        "sorties by cost ({sensor}): {} moves of whole subgroups between sorties (merge, relocate, \
                         exchange, split) took the {} single-linkage groups to {}, each flown from its best base",
                        found.moves,
                        ev.clusters.len(),
                        better.clusters.len()
                    ));
                    out.push((better, notes));
                }
                None => out.push((ev.clone(), notes)),
            }
        }
        if out.len() > 1 {
            self.merge(out)
        } else {
            out.pop().ok_or_else(|| Infeasible {
                failing: vec![],
                why: "no sensor to plan".to_string(),
            })
        }
    }

    /// Total flight time and time in radar range of an evaluation's sorties, hours.
    fn totals(&self, ev: &Evaluation) -> (f64, f64) {
        ev.jobs
            .iter()
            .zip(&ev.assignments)
            .map(|(j, a)| {
                let o = &j.job.options[a.option];
                (o.time.0, o.exposure.0)
            })
            .fold((0.0, 0.0), |s, x| (s.0 + x.0, s.1 + x.1))
    }

    /// Whether `a` serves the objective better than `b`: least flight time then exposure,
    /// least exposure then flight time, or the earliest last landing then flight time.
    fn score_less(&self, a: &Evaluation, b: &Evaluation) -> bool {
        let key = |ev: &Evaluation| {
            let (time, inside) = self.totals(ev);
            let last = ev
                .assignments
                .iter()
                .map(|x| x.landing.0)
                .fold(0.0, f64::max);
            match self.objective {
                Objective::FlightTime => (time, inside),
                Objective::Exposure => (inside, time),
                Objective::Makespan => (last, time),
            }
        };
        let (ka, kb) = (key(a), key(b));
        const EPS: f64 = 1e-9;
        ka.0 < kb.0 - EPS || ((ka.0 - kb.0).abs() <= EPS && ka.1 < kb.1 - EPS)
    }

    /// One evaluation per sensor (each with its own clusters) into one plan: the clusters are
    /// named by sensor, and all sorties share the fleet in one allocation.
    fn merge(
        &self,
        per: Vec<(Evaluation, Vec<String>)>,
    ) -> Result<(Evaluation, Vec<String>), Infeasible> {
        let mut out = Evaluation {
            clusters: vec![],
            candidates: vec![],
            names: vec![],
            jobs: vec![],
            assignments: vec![],
        };
        let mut notes = Vec::new();
        for (ev, ev_notes) in per {
            let offset = out.clusters.len();
            let sensor = ev
                .jobs
                .first()
                .map_or(String::new(), |j| self.sc.sensors[j.sensor].name.clone());
            out.names
                .extend(ev.names.iter().map(|n| format!("{sensor} {n}")));
            out.clusters.extend(ev.clusters);
            out.candidates.extend(ev.candidates);
            out.jobs.extend(ev.jobs.into_iter().map(|j| JobRef {
                cluster: j.cluster + offset,
                ..j
            }));
            notes.extend(ev_notes.into_iter().map(|n| format!("{sensor} {n}")));
        }
        out.assignments = self.allocate(&out.jobs)?;
        Ok((out, notes))
    }

    /// Level 3 on a list of jobs.
    fn allocate(&self, jobs: &[JobRef]) -> Result<Vec<allocate::Assignment>, Infeasible> {
        let owned = |b: usize, t: usize| self.sc.bases[b].owns(&self.sc.airframes[t].name);
        let job_list: Vec<Job> = jobs.iter().map(|j| j.job.clone()).collect();
        allocate::allocate(
            &job_list,
            &owned,
            self.sc.options.turnaround,
            self.objective,
        )
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| Infeasible {
            failing: vec![],
            why: "a sortie found no airframe".to_string(),
        })
    }

    /// The sortie record for a path flown by one airframe.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn sortie(
        &self,
        base: usize,
        airframe_type: usize,
        airframe_no: u32,
        flight: u32,
        sensor: &str,
        route: &SensorRoute,
        takeoff: Hours,
        frame: &crate::geo::LocalFrame,
    ) -> Sortie {
        let a = &self.sc.airframes[airframe_type];
        let radars: Vec<crate::scenario::Radar> =
            self.sc.groups.iter().map(|g| g.radar.clone()).collect();
        let airframe_id =
            crate::scenario::ids::airframe(&self.sc.bases[base].name, &a.name, airframe_no);
        let id = crate::scenario::ids::recon(&airframe_id, sensor, flight);
        let length = exposure::path_length(&route.path);
        let time = length / a.speed;
        let inside = exposure::inside_length(&route.path, &radars);
        Sortie {
            id,
            airframe_type: a.name.clone(),
            airframe_id,
            base: self.sc.bases[base].name.clone(),
            role: Role::Recon,
            sensor: Some(sensor.to_string()),
            takeoff_h: takeoff,
            landing_h: takeoff + time,
            path_latlon: route.path.iter().map(|p| frame.to_latlon(*p)).collect(),
            path_km: route.path.clone(),
            times_h: None,
            observations: route.observations.clone(),
            length_km: length,
            time_h: time,
            exposure_h: inside / a.speed,
            covers: vec![],
            flown: None,
        }
    }

    /// Turn an evaluation into the Plan, with its notes on what binds.
    fn assemble(
        &self,
        ev: Evaluation,
        mut notes: Vec<String>,
        progress: &(dyn Fn(Progress) + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Plan, PlanError> {
        let frame = self.sc.frame();
        let mut sorties = Vec::new();
        let mut clusters = Vec::new();
        let mut external: BTreeMap<String, f64> = BTreeMap::new();
        for (ci, members) in ev.clusters.iter().enumerate() {
            let mut order_names = None;
            for (ji, j) in ev.jobs.iter().enumerate() {
                if j.cluster != ci {
                    continue;
                }
                let a = &ev.assignments[ji];
                let o = &j.job.options[a.option];
                let cand = &ev.candidates[ci][j.which[a.option]];
                let sensor = &self.sc.sensors[j.sensor].name;
                *external.entry(sensor.clone()).or_default() += cand.order.external_km;
                if order_names.is_none() {
                    order_names = Some(
                        cand.order
                            .subgroups
                            .iter()
                            .map(|&g| self.sc.groups[self.groups[g]].name.clone())
                            .collect::<Vec<_>>(),
                    );
                }
                sorties.push(self.sortie(
                    o.base,
                    o.airframe_type,
                    a.airframe,
                    a.flight,
                    sensor,
                    &cand.routes[j.route],
                    a.takeoff,
                    &frame,
                ));
            }
            clusters.push(Cluster {
                name: ev.names[ci].clone(),
                subgroups: order_names.unwrap_or_else(|| {
                    members
                        .iter()
                        .map(|&g| self.sc.groups[self.groups[g]].name.clone())
                        .collect()
                }),
            });
        }
        notes.push(
            "clusters: single linkage (Eq. 12) between subgroups on the shortest target-to-target distance"
                .to_string(),
        );
        sorties.sort_by(|a, b| {
            a.takeoff_h
                .0
                .total_cmp(&b.takeoff_h.0)
                .then(a.id.cmp(&b.id))
        });
        progress(Progress::Step {
            name: "relays".into(),
        });
        let relays = self.add_relays(&mut sorties, &mut notes, stop)?;
        notes.extend(self.binding_notes(&sorties));
        let recon: Vec<Sortie> = sorties
            .iter()
            .filter(|s| s.role == Role::Recon)
            .cloned()
            .collect();
        notes.extend(self.bounds(&recon, &external, progress, stop));
        notes.extend(paper::comparison(self, &recon));
        Ok(finish(self, sorties, clusters, notes, relays))
    }

    /// Plan relays for the reconnaissance sorties among `sorties` and add them, delaying
    /// take-offs where that lets fewer relays serve.
    pub(crate) fn add_relays(
        &self,
        sorties: &mut Vec<Sortie>,
        notes: &mut Vec<String>,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Option<RelaySummary>, PlanError> {
        if !self.relays {
            return Ok(None);
        }
        let mut recon: Vec<Sortie> = sorties
            .iter()
            .filter(|s| s.role == Role::Recon)
            .cloned()
            .collect();
        let (plan, delays) = relay::plan_relays_shifting_until(
            self.sc,
            &mut recon,
            &relay::RelayOptions::default(),
            self.relay_max_delay.0,
            stop,
        )?;
        if plan.sorties.is_empty() && plan.lower_bound == 0 {
            return Ok(None);
        }
        notes.extend(plan.notes.iter().cloned());
        let summary = RelaySummary {
            airframes: plan.airframes,
            lower_bound: plan.lower_bound,
            bound_reason: plan.bound_reason.clone(),
            distance_km: plan.sorties.iter().map(|s| s.length_km).sum(),
            flight_time_h: plan.sorties.iter().map(|s| s.time_h).sum(),
            delays: delays
                .into_iter()
                .map(|(sortie, by)| Delay {
                    sortie,
                    by_h: Hours(by),
                })
                .collect(),
        };
        *sorties = recon;
        sorties.extend(plan.sorties);
        sorties.sort_by(|a, b| {
            a.takeoff_h
                .0
                .total_cmp(&b.takeoff_h.0)
                .then(a.id.cmp(&b.id))
        });
        Ok(Some(summary))
    }

    /// Subgroup names for a message: the first few, and how many in all.
    fn group_list(&self, subgroups: &[usize]) -> String {
        let names: Vec<&str> = subgroups
            .iter()
            .take(6)
            .map(|&g| self.sc.groups[self.groups[g]].name.as_str())
            .collect();
        if subgroups.len() > names.len() {
            format!("{}, … {} subgroups", names.join(", "), subgroups.len())
        } else {
            names.join(", ")
        }
    }
}

/// How far from the scenario's origin a route can go, km: its farthest base or target, and the
/// longest sensor reach (an S-2 range, an S-1 swath) and a kilometre of turning beyond.
pub(crate) fn reach_km(sc: &Scenario) -> f64 {
    let origin = Point2::new(0.0, 0.0);
    let places = sc.bases.iter().map(|b| b.position).chain(
        sc.groups
            .iter()
            .flat_map(|g| g.targets.iter().map(|t| t.position)),
    );
    let farthest = places.map(|p| p.distance(origin).0).fold(0.0, f64::max);
    let sensor = sc
        .sensors
        .iter()
        .map(|s| match s.kind {
            SensorKind::SideLooking { swath, .. } => swath.0,
            SensorKind::Optical { range } => range.0,
        })
        .fold(0.0, f64::max);
    farthest + sensor + 1.0
}

/// Totals and the Plan value.
pub(crate) fn finish(
    ctx: &Ctx,
    sorties: Vec<Sortie>,
    clusters: Vec<Cluster>,
    notes: Vec<String>,
    relays: Option<RelaySummary>,
) -> Plan {
    let mut used: BTreeMap<String, std::collections::BTreeSet<String>> = BTreeMap::new();
    for s in &sorties {
        used.entry(s.airframe_type.clone())
            .or_default()
            .insert(s.airframe_id.clone());
    }
    let recon = || sorties.iter().filter(|s| s.role == Role::Recon);
    let totals = Totals {
        distance_km: recon().map(|s| s.length_km).sum(),
        flight_time_h: recon().map(|s| s.time_h).sum(),
        exposure_h: recon().map(|s| s.exposure_h).sum(),
        outside_h: recon().map(|s| s.time_h - s.exposure_h).sum(),
        makespan_h: Hours(sorties.iter().map(|s| s.landing_h.0).fold(0.0, f64::max)),
        airframes_used: used.into_iter().map(|(k, v)| (k, v.len() as u32)).collect(),
        flown_km: None,
        flown_time_h: None,
    };
    Plan {
        schema: PLAN_SCHEMA.to_string(),
        seed: ctx.seed,
        scenario: ctx.sc.clone(),
        clusters,
        sorties,
        totals,
        notes,
        relays,
        start_utc: ctx.sc.start,
    }
}
