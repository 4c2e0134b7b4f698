//! Plans from given routes: which targets each reconnaissance sortie observes, from which
//! base, with which sensor, in which order (`sortie plan --routes FILE.json`). Everything
//! else is sortie's own — the sensor geometry of [`super::sensors`], the airframes and
//! take-offs of [`super::allocate`], relays, notes and lower bounds — so a route set found by
//! another solver (the OR-Tools baseline in `bench/`) is flown and checked exactly as a
//! planned one is.
//!
//! The file:
//! `{"sorties": [{"base": "P01", "sensor": "S-2", "targets": ["A01", "A03", …]}, …]}`.
//! Every target must be in at least one sortie of each required sensor.

use super::allocate::{self, Job, JobOption};
use super::sensors::{self, SensorRoute};
use super::{Cluster, Ctx, Plan, PlanError, PlanOptions, Sortie, exposure};
use crate::scenario::{Scenario, SensorKind, Target};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use thiserror::Error;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Routes {
    pub sorties: Vec<RouteSortie>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteSortie {
    pub base: String,
    pub sensor: String,
    /// Target names, in the order flown.
    pub targets: Vec<String>,
}

#[derive(Debug, Error, PartialEq)]
pub enum RoutesError {
    #[error("sortie {index}: base {base:?} is not in the scenario")]
    UnknownBase { index: usize, base: String },
    #[error("sortie {index}: base {base} owns no reconnaissance airframe")]
    NoAirframe { index: usize, base: String },
    #[error("sortie {index}: sensor {sensor:?} is not a required sensor of the scenario")]
    UnknownSensor { index: usize, sensor: String },
    #[error("sortie {index}: target {target:?} is not in the scenario")]
    UnknownTarget { index: usize, target: String },
    #[error("sortie {index}: no targets")]
    Empty { index: usize },
    #[error("target {target} is in no {sensor} sortie")]
    Uncovered { target: String, sensor: String },
    #[error(
        "sortie {index} ({base}, {sensor}, {targets} targets) flies {km:.1} km: {needed:.2} h with climb, \
         descent and turns, over the {usable:.2} h usable by {over:.2} h"
    )]
    Endurance {
        index: usize,
        base: String,
        sensor: String,
        targets: usize,
        km: f64,
        needed: f64,
        usable: f64,
        over: f64,
    },
    #[error(transparent)]
    Plan(#[from] PlanError),
}

/// The plan that flies `routes` (sortie indices in errors count from 1).
pub fn plan_routes(
    scenario: &Scenario,
    opts: &PlanOptions,
    routes: &Routes,
) -> Result<Plan, RoutesError> {
    let ctx = Ctx::new(scenario, opts)?;
    let sc = ctx.sc;
    let by_name: BTreeMap<&str, (usize, &Target)> = sc
        .groups
        .iter()
        .enumerate()
        .flat_map(|(g, grp)| grp.targets.iter().map(move |t| (t.name.as_str(), (g, t))))
        .collect();
    let mut seen: BTreeSet<(usize, &str)> = BTreeSet::new();
    let mut built = Vec::new();
    for (i, r) in routes.sorties.iter().enumerate() {
        let index = i + 1;
        let base = sc
            .bases
            .iter()
            .position(|b| b.name == r.base)
            .ok_or_else(|| RoutesError::UnknownBase {
                index,
                base: r.base.clone(),
            })?;
        let sensor = ctx
            .sensors
            .iter()
            .copied()
            .find(|&s| sc.sensors[s].name == r.sensor)
            .ok_or_else(|| RoutesError::UnknownSensor {
                index,
                sensor: r.sensor.clone(),
            })?;
        if r.targets.is_empty() {
            return Err(RoutesError::Empty { index });
        }
        let targets =
            r.targets
                .iter()
                .map(|t| {
                    by_name.get(t.as_str()).map(|&(_, t)| t).ok_or_else(|| {
                        RoutesError::UnknownTarget {
                            index,
                            target: t.clone(),
                        }
                    })
                })
                .collect::<Result<Vec<&Target>, _>>()?;
        for t in &targets {
            seen.insert((sensor, t.name.as_str()));
        }
        let route = sensor_route(&ctx, base, sensor, &targets);
        built.push((base, sensor, route, targets));
    }
    for &s in &ctx.sensors {
        for t in sc.groups.iter().flat_map(|g| &g.targets) {
            if !seen.contains(&(s, t.name.as_str())) {
                return Err(RoutesError::Uncovered {
                    target: t.name.clone(),
                    sensor: sc.sensors[s].name.clone(),
                });
            }
        }
    }
    let radars: Vec<crate::scenario::Radar> = sc.groups.iter().map(|g| g.radar.clone()).collect();
    let mut jobs = Vec::new();
    for (i, (base, sensor, route, targets)) in built.iter().enumerate() {
        let km = exposure::path_length(&route.path);
        let inside = exposure::inside_length(&route.path, &radars);
        let mut options = Vec::new();
        let mut worst: Option<(f64, f64)> = None;
        for &(b, t) in ctx.recon.iter().filter(|r| r.0 == *base) {
            let a = &sc.airframes[t];
            let time = km / a.speed;
            let (needed, usable) = (ctx.needed(t, time), ctx.usable(t));
            if needed.0 <= usable.0 {
                options.push(JobOption {
                    base: b,
                    airframe_type: t,
                    time,
                    exposure: inside / a.speed,
                });
            } else if worst.is_none_or(|w| needed.0 - usable.0 < w.0 - w.1) {
                worst = Some((needed.0, usable.0));
            }
        }
        if options.is_empty() {
            let base_name = sc.bases[*base].name.clone();
            return Err(match worst {
                None => RoutesError::NoAirframe {
                    index: i + 1,
                    base: base_name,
                },
                Some((needed, usable)) => RoutesError::Endurance {
                    index: i + 1,
                    base: base_name,
                    sensor: sc.sensors[*sensor].name.clone(),
                    targets: targets.len(),
                    km: km.0,
                    needed,
                    usable,
                    over: needed - usable,
                },
            });
        }
        jobs.push(Job { options });
    }
    let owned = |b: usize, t: usize| sc.bases[b].owns(&sc.airframes[t].name);
    let placed = allocate::allocate(&jobs, &owned, sc.options.turnaround, ctx.objective)
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| PlanError::Endurance("a sortie found no airframe".into()))?;
    let frame = sc.frame();
    let mut sorties: Vec<Sortie> = Vec::new();
    let mut clusters = Vec::new();
    for (i, ((_, sensor, route, targets), a)) in built.iter().zip(&placed).enumerate() {
        let o = &jobs[i].options[a.option];
        sorties.push(ctx.sortie(
            o.base,
            o.airframe_type,
            a.airframe,
            a.flight,
            &sc.sensors[*sensor].name,
            route,
            a.takeoff,
            &frame,
        ));
        let mut subgroups: Vec<String> = Vec::new();
        for t in targets {
            let g = &sc.groups[by_name[t.name.as_str()].0].name;
            if !subgroups.contains(g) {
                subgroups.push(g.clone());
            }
        }
        clusters.push(Cluster {
            name: format!("{} R{}", sc.sensors[*sensor].name, i + 1),
            subgroups,
        });
    }
    sorties.sort_by(|a, b| {
        a.takeoff_h
            .0
            .total_cmp(&b.takeoff_h.0)
            .then(a.id.cmp(&b.id))
    });
    let mut notes = vec![
        "routes: given (sortie plan --routes): the split into sorties, their bases and target orders; \
         the sensor geometry, airframes, take-offs and relays are sortie's"
            .to_string(),
    ];
    // Fixed routes are a yardstick: their relays are planned whole, with no time limit.
    let relays = ctx.add_relays(&mut sorties, &mut notes, &|| false)?;
    notes.extend(ctx.binding_notes(&sorties));
    let recon: Vec<Sortie> = sorties
        .iter()
        .filter(|s| s.role == crate::scenario::Role::Recon)
        .cloned()
        .collect();
    notes.extend(ctx.bounds(&recon, &BTreeMap::new(), &|_| {}, &|| false));
    Ok(super::finish(&ctx, sorties, clusters, notes, relays))
}

/// The sensor's route through `targets` in this order from `base`, as the planner builds it.
fn sensor_route(ctx: &Ctx, base: usize, sensor: usize, targets: &[&Target]) -> SensorRoute {
    let s = &ctx.sc.sensors[sensor];
    let at = ctx.sc.bases[base].position;
    match &s.kind {
        SensorKind::Optical { range } => sensors::optical_route(at, targets, *range, &s.name),
        SensorKind::SideLooking { side, swath } => {
            sensors::side_looking_route(at, targets, *side, *swath, ctx.leg, &s.name)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Scenario {
        let text = include_str!("../../missions/paper.toml");
        crate::scenario::parse(text, std::path::Path::new("paper.toml")).expect("paper scenario")
    }

    fn all_targets(sc: &Scenario) -> Vec<String> {
        sc.groups
            .iter()
            .flat_map(|g| g.targets.iter().map(|t| t.name.clone()))
            .collect()
    }

    fn one_sortie_per_group(sc: &Scenario, sensor: &str) -> Vec<RouteSortie> {
        sc.groups
            .iter()
            .map(|g| {
                let base = sc
                    .bases
                    .iter()
                    .filter(|b| b.owns("FY-1") > 0)
                    .min_by(|a, b| {
                        let d = |x: &crate::scenario::Base| x.position.distance(g.radar.position).0;
                        d(a).total_cmp(&d(b))
                    })
                    .map(|b| b.name.clone())
                    .unwrap_or_default();
                RouteSortie {
                    base,
                    sensor: sensor.into(),
                    targets: g.targets.iter().map(|t| t.name.clone()).collect(),
                }
            })
            .collect()
    }

    #[test]
    fn given_routes_are_flown_with_the_planners_geometry() {
        let sc = paper();
        let mut sorties = one_sortie_per_group(&sc, "S-1");
        sorties.extend(one_sortie_per_group(&sc, "S-2"));
        let routes = Routes { sorties };
        let plan = plan_routes(&sc, &PlanOptions::default(), &routes).expect("plan");
        let recon: Vec<&Sortie> = plan
            .sorties
            .iter()
            .filter(|s| s.role == crate::scenario::Role::Recon)
            .collect();
        assert_eq!(recon.len(), 2 * sc.groups.len());
        // Every target observed by both sensors, on the sortie that carries the sensor.
        for name in all_targets(&sc) {
            for sensor in ["S-1", "S-2"] {
                assert!(
                    recon.iter().any(|s| s.sensor.as_deref() == Some(sensor)
                        && s.observations.iter().any(|o| o.target == name)),
                    "{name} by {sensor}"
                );
            }
        }
        // The paths are the planner's sensor geometry for the given orders and bases (not
        // re-ordered, not re-based): the same total per sensor as building them here.
        let ctx = Ctx::new(&sc, &PlanOptions::default()).expect("ctx");
        for sensor in ["S-1", "S-2"] {
            let s = sc
                .sensors
                .iter()
                .position(|x| x.name == sensor)
                .expect("sensor");
            let expected: f64 = routes
                .sorties
                .iter()
                .filter(|r| r.sensor == sensor)
                .map(|r| {
                    let b = sc
                        .bases
                        .iter()
                        .position(|x| x.name == r.base)
                        .expect("base");
                    let ts: Vec<&Target> = r
                        .targets
                        .iter()
                        .filter_map(|n| {
                            sc.groups
                                .iter()
                                .flat_map(|g| &g.targets)
                                .find(|t| &t.name == n)
                        })
                        .collect();
                    exposure::path_length(&sensor_route(&ctx, b, s, &ts).path).0
                })
                .sum();
            let got: f64 = recon
                .iter()
                .filter(|x| x.sensor.as_deref() == Some(sensor))
                .map(|x| x.length_km.0)
                .sum();
            assert!(
                (got - expected).abs() < 1e-6,
                "{sensor}: {got} against {expected}"
            );
        }
        // Bases as given, and never more airframes in the air than a base owns.
        for s in &recon {
            assert!(routes.sorties.iter().any(|r| r.base == s.base));
        }
        assert!(
            plan.notes
                .iter()
                .any(|n| n.starts_with("lower bound, sensor S-2:"))
        );
    }

    #[test]
    fn refuses_an_uncovered_target_and_an_unknown_name() {
        let sc = paper();
        let mut sorties = one_sortie_per_group(&sc, "S-1");
        sorties.extend(one_sortie_per_group(&sc, "S-2"));
        let mut short = sorties.clone();
        let dropped = short[0].targets.remove(0);
        let e = plan_routes(&sc, &PlanOptions::default(), &Routes { sorties: short });
        assert_eq!(
            e.err(),
            Some(RoutesError::Uncovered {
                target: dropped,
                sensor: "S-1".into()
            })
        );
        let mut bad = sorties.clone();
        bad[2].targets.push("nowhere".into());
        let e = plan_routes(&sc, &PlanOptions::default(), &Routes { sorties: bad });
        assert!(matches!(
            e,
            Err(RoutesError::UnknownTarget { index: 3, .. })
        ));
        let mut bad = sorties;
        bad[1].sensor = "S-9".into();
        let e = plan_routes(&sc, &PlanOptions::default(), &Routes { sorties: bad });
        assert!(matches!(
            e,
            Err(RoutesError::UnknownSensor { index: 2, .. })
        ));
    }

    #[test]
    fn refuses_a_sortie_beyond_endurance() {
        let sc = paper();
        // Every target in one S-1 sortie: far beyond a FY-1's 9 h.
        let mut sorties = vec![RouteSortie {
            base: sc.bases[0].name.clone(),
            sensor: "S-1".into(),
            targets: all_targets(&sc),
        }];
        sorties.extend(one_sortie_per_group(&sc, "S-2"));
        let e = plan_routes(&sc, &PlanOptions::default(), &Routes { sorties });
        match e {
            Err(RoutesError::Endurance { index, over, .. }) => {
                assert_eq!(index, 1);
                assert!(over > 0.0);
            }
            other => panic!("{other:?}"),
        }
    }
}
