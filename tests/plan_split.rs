//! Sorties chosen by cost (the default split) against single linkage alone (`--split
//! linkage`, the paper's level 1): never more flying, every target still covered once per
//! sensor, within endurance and base capacity, the same plan for the same seed.

mod common;

use sortie::plan::{Objective, Plan, PlanOptions, Split, plan};
use sortie::scenario::generate::{GenerateParams, generate};
use sortie::scenario::{Role, Scenario};

fn quiet(_: sortie::plan::Progress) {}

fn run(sc: &Scenario, split: Split, objective: Objective) -> Plan {
    plan(
        sc,
        &PlanOptions {
            split,
            objective,
            // Relays are another module's; the split is about the reconnaissance sorties.
            relays: false,
            ..PlanOptions::default()
        },
        &quiet,
        &|| false,
    )
    .expect("the scenario plans")
}

fn generated(targets: usize) -> Scenario {
    generate(&GenerateParams::for_targets(targets, 1)).expect("generated")
}

fn recon(p: &Plan) -> impl Iterator<Item = &sortie::plan::Sortie> {
    p.sorties.iter().filter(|s| s.role == Role::Recon)
}

/// Every promise a plan makes, recomputed: coverage (each target observed exactly once per
/// sensor, and seen by the flown path), capacity and turnaround, lengths, exposure, and the
/// usable endurance (the reserve kept out).
fn assert_sound(p: &Plan) {
    let bad = common::violations(p, true);
    assert!(bad.is_empty(), "{bad:#?}");
    let targets: usize = p.scenario.groups.iter().map(|g| g.targets.len()).sum();
    for sensor in ["S-1", "S-2"] {
        let mut seen: Vec<&str> = recon(p)
            .flat_map(|s| &s.observations)
            .filter(|o| o.sensor == sensor)
            .map(|o| o.target.as_str())
            .collect();
        seen.sort();
        assert_eq!(seen.len(), targets, "{sensor}: one observation per target");
        seen.dedup();
        assert_eq!(seen.len(), targets, "{sensor}: no target observed twice");
    }
    let reserve = p.scenario.options.reserve_fraction;
    for s in recon(p) {
        let a = p.scenario.airframe(&s.airframe_type).expect("type");
        assert!(
            s.time_h.0 <= a.endurance.0 * (1.0 - reserve),
            "{} flies {:.3} h, {:.3} h usable",
            s.id,
            s.time_h.0,
            a.endurance.0 * (1.0 - reserve)
        );
    }
}

fn km(p: &Plan) -> f64 {
    recon(p).map(|s| s.length_km.0).sum()
}

#[test]
fn on_the_paper_scenario_the_cost_split_flies_no_more_than_single_linkage() {
    let sc = common::paper();
    let cost = run(&sc, Split::Cost, Objective::FlightTime);
    let linkage = run(&sc, Split::Linkage, Objective::FlightTime);
    assert_sound(&cost);
    assert_sound(&linkage);
    assert!(
        km(&cost) <= km(&linkage) + 1e-6,
        "cost {:.1} km, linkage {:.1} km",
        km(&cost),
        km(&linkage)
    );
    assert!((km(&cost) - cost.totals.distance_km.0).abs() < 1e-6);
}

#[test]
fn on_300_generated_targets_the_cost_split_flies_less_in_fewer_sorties() {
    let sc = generated(300);
    let cost = run(&sc, Split::Cost, Objective::FlightTime);
    let linkage = run(&sc, Split::Linkage, Objective::FlightTime);
    assert_sound(&cost);
    assert_sound(&linkage);
    // Single linkage flies lone subgroups as sorties of their own here; the moves absorb them.
    assert!(
        km(&cost) < 0.9 * km(&linkage),
        "cost {:.1} km, linkage {:.1} km",
        km(&cost),
        km(&linkage)
    );
    assert!(recon(&cost).count() < recon(&linkage).count());
    // Least flight time first, then exposure: this split is no worse on either here.
    assert!(cost.totals.exposure_h.0 <= linkage.totals.exposure_h.0 + 1e-9);
}

#[test]
fn the_exposure_and_makespan_objectives_are_honoured_by_the_split() {
    let sc = generated(300);
    let e_cost = run(&sc, Split::Cost, Objective::Exposure);
    let e_link = run(&sc, Split::Linkage, Objective::Exposure);
    assert_sound(&e_cost);
    assert!(e_cost.totals.exposure_h.0 <= e_link.totals.exposure_h.0 + 1e-9);
    let m_cost = run(&sc, Split::Cost, Objective::Makespan);
    let m_link = run(&sc, Split::Linkage, Objective::Makespan);
    assert_sound(&m_cost);
    assert!(
        m_cost.totals.makespan_h.0 <= m_link.totals.makespan_h.0 + 1e-9,
        "makespan {:.2} h vs {:.2} h",
        m_cost.totals.makespan_h.0,
        m_link.totals.makespan_h.0
    );
}

#[test]
fn the_same_seed_gives_the_same_split() {
    let sc = generated(300);
    let a = serde_json::to_string(&run(&sc, Split::Cost, Objective::FlightTime)).expect("json");
    let b = serde_json::to_string(&run(&sc, Split::Cost, Objective::FlightTime)).expect("json");
    assert_eq!(a, b);
}
