//! The per-sensor lower bounds (src/plan/bounds.rs) against plans: never above what a plan's
//! sorties fly, on the paper scenario, generated scenarios, paper mode and given routes; and
//! the report says "lower bound", never "bound" for an estimate.

mod common;

use sortie::plan::bounds::sensor_bounds;
use sortie::plan::fixed::{RouteSortie, Routes, plan_routes};
use sortie::plan::{Plan, PlanOptions, plan};
use sortie::scenario::generate::{GenerateParams, generate};
use sortie::scenario::{Role, Scenario};

fn planned(sc: &Scenario, opts: &PlanOptions) -> Plan {
    plan(sc, opts, &|_| {}, &|| false).expect("plans")
}

/// Every sensor's bound is positive and at most the plan's length with that sensor, which is
/// summed here from the sorties' own paths (not from the bound's `plan_km`).
fn assert_below(sc: &Scenario, p: &Plan, what: &str) {
    let bounds = sensor_bounds(sc, &p.sorties);
    assert_eq!(bounds.len(), sc.required_sensors.len(), "{what}");
    for b in &bounds {
        let flown: f64 = p
            .sorties
            .iter()
            .filter(|s| s.role == Role::Recon && s.sensor.as_deref() == Some(&b.sensor))
            .map(|s| common::length(&s.path_km))
            .sum();
        assert!(b.bound_km.0 > 0.0, "{what} {}: no bound", b.sensor);
        assert!(
            b.bound_km.0 <= flown + 1e-6,
            "{what} {}: bound {:.1} km above the plan's {flown:.1} km",
            b.sensor,
            b.bound_km.0
        );
        assert!(b.sorties_at_least >= 1);
        assert!(
            p.notes
                .iter()
                .any(|n| n.starts_with(&format!("lower bound, sensor {}:", b.sensor))),
            "{what}: no note for {}",
            b.sensor
        );
    }
    assert!(
        !p.notes.iter().any(|n| n.starts_with("bound:")),
        "{what}: an estimate called a bound"
    );
}

#[test]
fn bounds_stay_below_the_paper_plans() {
    let sc = common::paper();
    assert_below(&sc, &planned(&sc, &PlanOptions::default()), "paper");
    let paper = PlanOptions {
        paper: true,
        ..PlanOptions::default()
    };
    assert_below(&sc, &planned(&sc, &paper), "paper mode");
    // Every subgroup its own pair of sorties from its nearest FY-1 base: far from optimal,
    // still above the bound.
    let mut sorties = Vec::new();
    for sensor in ["S-1", "S-2"] {
        for g in &sc.groups {
            let base = sc
                .bases
                .iter()
                .filter(|b| b.owns("FY-1") > 0)
                .min_by(|a, b| {
                    let d = |x: &sortie::scenario::Base| x.position.distance(g.radar.position).0;
                    d(a).total_cmp(&d(b))
                })
                .expect("a FY-1 base");
            sorties.push(RouteSortie {
                base: base.name.clone(),
                sensor: sensor.into(),
                targets: g.targets.iter().map(|t| t.name.clone()).collect(),
            });
        }
    }
    let p = plan_routes(&sc, &PlanOptions::default(), &Routes { sorties }).expect("routes");
    assert_below(&sc, &p, "one sortie per subgroup");
}

#[test]
fn bounds_stay_below_generated_plans() {
    for (n, seed) in [(60, 3), (150, 1), (300, 2)] {
        let sc = generate(&GenerateParams::for_targets(n, seed)).expect("generates");
        assert_below(
            &sc,
            &planned(&sc, &PlanOptions::default()),
            &format!("{n} targets"),
        );
    }
}
