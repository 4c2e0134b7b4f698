//! The planner's promises on the paper scenario, recomputed from the flown polylines.

mod common;

use sortie::plan::{Objective, PlanError, PlanOptions, plan};
use sortie::scenario::Target;
use sortie::units::Point2;

fn quiet(_: sortie::plan::Progress) {}

fn run(opts: &PlanOptions) -> sortie::plan::Plan {
    plan(&common::paper(), opts, &quiet, &|| false).expect("the paper scenario plans")
}

#[test]
fn default_plan_meets_every_constraint() {
    let p = run(&PlanOptions::default());
    let bad = common::violations(&p, true);
    assert!(bad.is_empty(), "{bad:#?}");
    // Every target appears in exactly one observation per sensor.
    for sensor in ["S-1", "S-2"] {
        let mut seen: Vec<&str> = p
            .sorties
            .iter()
            .flat_map(|s| &s.observations)
            .filter(|o| o.sensor == sensor)
            .map(|o| o.target.as_str())
            .collect();
        seen.sort();
        assert_eq!(seen.len(), 68, "{sensor}");
        seen.dedup();
        assert_eq!(seen.len(), 68, "{sensor}");
    }
    // Totals add up: distance over the reconnaissance sorties (relays have their own).
    let d: f64 = p
        .sorties
        .iter()
        .filter(|s| s.role == sortie::scenario::Role::Recon)
        .map(|s| s.length_km.0)
        .sum();
    assert!((d - p.totals.distance_km.0).abs() < 1e-6);
    let landing = p.sorties.iter().map(|s| s.landing_h.0).fold(0.0, f64::max);
    assert!((landing - p.totals.makespan_h.0).abs() < 1e-9);
    for ty in ["FY-1", "FY-2"] {
        let of_type: Vec<_> = p.sorties.iter().filter(|s| s.airframe_type == ty).collect();
        assert_eq!(
            p.totals.airframes_used.get(ty).copied().unwrap_or(0) as usize,
            common::airframes(&of_type),
            "{ty}"
        );
    }
    // The lat/lon path is the local path in WGS84.
    let frame = p.scenario.frame();
    for s in &p.sorties {
        assert_eq!(s.path_km.len(), s.path_latlon.len());
        for (xy, ll) in s.path_km.iter().zip(&s.path_latlon) {
            assert!(frame.to_local(*ll).distance(*xy).0 < 1e-6);
        }
    }
}

#[test]
fn s1_legs_are_straight_segments_with_the_target_abeam_on_the_right() {
    let p = run(&PlanOptions::default());
    let sc = &p.scenario;
    for s in p
        .sorties
        .iter()
        .filter(|s| s.sensor.as_deref() == Some("S-1"))
    {
        for o in &s.observations {
            let t = sc
                .groups
                .iter()
                .flat_map(|g| &g.targets)
                .find(|t| t.name == o.target)
                .expect("target");
            // The segment holding the observation: at least 1 km long, target at 1 km right.
            let w = s
                .path_km
                .windows(2)
                .find(|w| common::seg_dist(w[0], w[1], o.at_km) < 1e-9)
                .expect("on path");
            assert!(w[0].distance(w[1]).0 >= 1.0 - 1e-9);
            assert!((o.at_km.distance(t.position).0 - 1.0).abs() < 1e-6);
            assert!(common::imaged_on_right(w, t.position, 2.0));
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_plan() {
    let a = serde_json::to_string(&run(&PlanOptions::default())).expect("json");
    let b = serde_json::to_string(&run(&PlanOptions::default())).expect("json");
    assert_eq!(a, b);
}

#[test]
fn forced_clusters_and_objectives_still_meet_every_constraint() {
    for (k, objective) in [
        (Some(3), Objective::FlightTime),
        (Some(10), Objective::FlightTime),
        (None, Objective::Makespan),
        (None, Objective::Exposure),
    ] {
        let p = run(&PlanOptions {
            clusters: k,
            objective,
            ..PlanOptions::default()
        });
        let bad = common::violations(&p, true);
        assert!(bad.is_empty(), "{k:?} {objective:?}: {bad:#?}");
        if let Some(k) = k {
            assert_eq!(p.clusters.len(), k);
            let recon = p
                .sorties
                .iter()
                .filter(|s| s.role == sortie::scenario::Role::Recon);
            assert_eq!(recon.count(), 2 * k);
            let relay_bad = common::relay_violations(&p.scenario, &p.sorties);
            assert!(relay_bad.is_empty(), "{k:?}: {relay_bad:#?}");
        }
    }
}

#[test]
fn makespan_objective_lands_no_later_than_the_flight_time_objective() {
    let t = run(&PlanOptions {
        clusters: Some(4),
        ..PlanOptions::default()
    });
    let m = run(&PlanOptions {
        clusters: Some(4),
        objective: Objective::Makespan,
        ..PlanOptions::default()
    });
    assert!(m.totals.makespan_h.0 <= t.totals.makespan_h.0 + 1e-9);
    assert!(t.totals.flight_time_h.0 <= m.totals.flight_time_h.0 + 1e-9);
}

#[test]
fn an_unreachable_target_is_refused_with_the_shortfall() {
    let mut sc = common::paper();
    sc.groups[0].targets.push(Target {
        name: "FAR".into(),
        position: Point2::new(264.0, 1700.0),
    });
    let err = plan(&sc, &PlanOptions::default(), &quiet, &|| false).expect_err("infeasible");
    let PlanError::Endurance(msg) = &err else {
        panic!("{err:?}")
    };
    assert!(msg.contains("over by"), "{msg}");
    assert!(err.to_string().starts_with("endurance (Eq. 10)"), "{err}");
}

#[test]
fn auto_k_is_the_fewest_that_fit_and_fewer_are_refused() {
    // With the paper's 10 h, one group of all ten subgroups fits (two sorties in all); with a
    // 5 h airframe it does not, and K grows until every sortie fits.
    let one = run(&PlanOptions::default());
    assert_eq!(one.clusters.len(), 1);
    let mut sc = common::paper();
    sc.airframes[0].endurance = sortie::units::Hours(5.0);
    // Single linkage's own per-sensor grouping (the cost split would move subgroups on).
    let linkage = PlanOptions {
        split: sortie::plan::Split::Linkage,
        ..PlanOptions::default()
    };
    let auto = plan(&sc, &linkage, &quiet, &|| false).expect("plans");
    // Each sensor may get its own groups ("S-1 A", …); S-1 routes are the longer ones.
    let s1 = auto
        .clusters
        .iter()
        .filter(|c| c.name.starts_with("S-1 "))
        .count();
    let k = if s1 > 0 { s1 } else { auto.clusters.len() };
    assert!(k > 1);
    let bad = common::violations(&auto, true);
    assert!(bad.is_empty(), "{bad:#?}");
    let fewer = plan(
        &sc,
        &PlanOptions {
            clusters: Some(k - 1),
            ..PlanOptions::default()
        },
        &quiet,
        &|| false,
    );
    match fewer {
        Err(PlanError::Endurance(msg)) => {
            assert!(
                msg.contains(&format!("--clusters {}", k - 1)) && msg.contains("over by"),
                "{msg}"
            )
        }
        other => panic!("{:?}", other.map(|p| p.totals)),
    }
}

#[test]
fn a_scenario_without_reconnaissance_airframes_is_refused() {
    let mut sc = common::paper();
    for b in &mut sc.bases {
        b.fleet.remove("FY-1");
    }
    assert_eq!(
        plan(&sc, &PlanOptions::default(), &quiet, &|| false).map(|_| ()),
        Err(PlanError::NoRecon)
    );
}

#[test]
fn a_time_limit_that_has_already_run_out_still_gives_a_valid_plan() {
    // The route engine returns its first orders at once; every constraint must still hold.
    let p = plan(&common::paper(), &PlanOptions::default(), &quiet, &|| true).expect("plans");
    let bad = common::violations(&p, true);
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn a_time_limit_that_has_run_out_ends_the_search_for_k_and_the_plan_says_so() {
    // FY-1 at 6 h cannot fly one target group of the paper's ten subgroups. With the limit gone
    // before the search starts, only the first split (K = 1) is tried; none fitting, the finest
    // (every subgroup its own target group, which fits if any split does) is planned once per
    // sensor and once more for the allocation over both: no K in between, and the notes say so.
    let mut sc = common::paper();
    for a in &mut sc.airframes {
        if a.name == "FY-1" {
            a.endurance = sortie::units::Hours(6.0);
        }
    }
    let stages = std::sync::Mutex::new(Vec::new());
    let heard = |p: sortie::plan::Progress| {
        if let sortie::plan::Progress::Stage { name, .. } = p
            && let Ok(mut s) = stages.lock()
        {
            s.push(name);
        }
    };
    let opts = PlanOptions {
        split: sortie::plan::Split::Linkage,
        ..PlanOptions::default()
    };
    let p = plan(&sc, &opts, &heard, &|| true).expect("plans");
    let bad = common::violations(&p, true);
    assert!(bad.is_empty(), "{bad:#?}");
    let n = sc.groups.len();
    let searched: Vec<String> = stages
        .lock()
        .expect("stages")
        .iter()
        .filter(|s| s.starts_with("K = "))
        .cloned()
        .collect();
    assert!(
        searched.len() <= 5
            && searched
                .iter()
                .all(|s| *s == "K = 1" || *s == format!("K = {n}")),
        "splits planned after the time limit: {searched:?}"
    );
    assert_eq!(p.clusters.len(), n, "{:?}", p.clusters);
    assert!(
        p.notes.iter().any(|n| n.contains(
            "time limit ran out in the search for K after 1 split tried with none that fits"
        )),
        "{:#?}",
        p.notes
    );
}

#[test]
fn a_time_limit_that_runs_out_mid_search_keeps_the_best_split_found() {
    // The limit fires once the first split (K = 1) has been planned: the search goes no
    // further, and what it found is a valid plan.
    let planned = std::sync::atomic::AtomicUsize::new(0);
    let heard = |p: sortie::plan::Progress| {
        if let sortie::plan::Progress::Stage { name, .. } = p
            && name.starts_with("K = ")
        {
            planned.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        }
    };
    let stop = || planned.load(std::sync::atomic::Ordering::SeqCst) >= 1;
    let opts = PlanOptions {
        split: sortie::plan::Split::Linkage,
        ..PlanOptions::default()
    };
    let p = plan(&common::paper(), &opts, &heard, &stop).expect("plans");
    let bad = common::violations(&p, true);
    assert!(bad.is_empty(), "{bad:#?}");
    // K = 1, then per sensor the finest split, then the allocation over both: no K = 2, 3, ...
    assert!(
        planned.load(std::sync::atomic::Ordering::SeqCst) <= 4,
        "{} splits planned",
        planned.load(std::sync::atomic::Ordering::SeqCst)
    );
    assert!(
        p.notes.iter().any(|n| n.contains("after 1 split tried")),
        "{:#?}",
        p.notes
    );
}

#[test]
fn a_generated_scenario_plans_within_every_constraint() {
    use sortie::scenario::generate::{GenerateParams, generate};
    let sc = generate(&GenerateParams::for_targets(120, 4)).expect("generates");
    let p = plan(&sc, &PlanOptions::default(), &quiet, &|| false).expect("plans");
    let bad = common::violations(&p, true);
    assert!(bad.is_empty(), "{bad:#?}");
    let observed: usize = p.sorties.iter().map(|s| s.observations.len()).sum();
    assert_eq!(observed, 2 * 120);
}

#[test]
fn exposure_objective_exposes_no_more_than_the_time_objective() {
    for k in [Some(3), Some(5)] {
        let t = run(&PlanOptions {
            clusters: k,
            ..PlanOptions::default()
        });
        let e = run(&PlanOptions {
            clusters: k,
            objective: Objective::Exposure,
            ..PlanOptions::default()
        });
        assert!(
            e.totals.exposure_h.0 <= t.totals.exposure_h.0 + 1e-9,
            "{k:?}"
        );
        assert!(
            t.totals.flight_time_h.0 <= e.totals.flight_time_h.0 + 1e-9,
            "{k:?}"
        );
    }
}

#[test]
fn s2_routes_touch_discs_and_beat_flying_over_the_targets() {
    let p = run(&PlanOptions {
        clusters: Some(3),
        ..PlanOptions::default()
    });
    let sc = &p.scenario;
    for s in p
        .sorties
        .iter()
        .filter(|s| s.sensor.as_deref() == Some("S-2"))
    {
        let base = sc.base(&s.base).expect("base").position;
        let mut obs: Vec<_> = s.observations.iter().collect();
        obs.sort_by(|a, b| a.along_km.0.total_cmp(&b.along_km.0));
        let mut over = vec![base];
        for o in &obs {
            let t = sc
                .groups
                .iter()
                .flat_map(|g| &g.targets)
                .find(|t| t.name == o.target)
                .expect("target");
            over.push(t.position);
            // The observation is made at the edge of the sensor's reach, not overhead.
            assert!(o.at_km.distance(t.position).0 <= 7.5 + 1e-9);
        }
        over.push(base);
        let over_km = common::length(&over);
        // Reaching the first disc and leaving the last alone save almost 2 × 7.5 km.
        assert!(
            s.length_km.0 < over_km - 10.0,
            "{}: {} km touching discs vs {over_km} km over the targets",
            s.id,
            s.length_km.0
        );
        // Fewer turn points than targets: discs crossed on the way need none.
        assert!(s.path_km.len() - 2 < obs.len(), "{}", s.id);
    }
}

#[test]
fn the_report_says_where_the_paper_breaks_capacity() {
    let p = run(&PlanOptions::default());
    let report = sortie::formats::report::render(&p);
    assert!(report.contains("breaks its own Eq. 9"), "{report}");
    assert!(report.contains("| Target group |") && report.contains("| Airframe |"));
}

#[test]
fn s2_gets_fewer_larger_groups_when_that_fits_and_flies_less() {
    // With 5 h airframes, S-1 routes need more groups than S-2 routes over the same targets.
    let mut sc = common::paper();
    sc.airframes[0].endurance = sortie::units::Hours(5.0);
    // Single linkage's own per-sensor grouping (the cost split would move subgroups on).
    let linkage = PlanOptions {
        split: sortie::plan::Split::Linkage,
        ..PlanOptions::default()
    };
    let auto = plan(&sc, &linkage, &quiet, &|| false).expect("plans");
    let count = |prefix: &str| {
        auto.clusters
            .iter()
            .filter(|c| c.name.starts_with(prefix))
            .count()
    };
    let (k1, k2) = (count("S-1 "), count("S-2 "));
    assert!(k2 > 0 && k2 < k1, "S-1 {k1} groups, S-2 {k2}");
    assert!(common::violations(&auto, true).is_empty());
    // Against one grouping for both sensors (the S-1 one), the S-2 sorties fly less.
    let joint = plan(
        &sc,
        &PlanOptions {
            clusters: Some(k1),
            ..linkage.clone()
        },
        &quiet,
        &|| false,
    )
    .expect("plans");
    let s2_km = |p: &sortie::plan::Plan| -> f64 {
        p.sorties
            .iter()
            .filter(|s| s.sensor.as_deref() == Some("S-2"))
            .map(|s| s.length_km.0)
            .sum()
    };
    assert!(
        s2_km(&auto) < s2_km(&joint),
        "{} vs {}",
        s2_km(&auto),
        s2_km(&joint)
    );
}
