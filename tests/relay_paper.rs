//! Relays on the paper scenario, end to end: the plan `sortie plan` makes, checked by
//! simulation (tests/common), against the lower bound it reports.

mod common;

use sortie::plan::{PlanOptions, plan};
use sortie::scenario::Role;
use std::process::Command;

#[test]
fn paper_relays_keep_every_uav_in_range_with_the_fewest_airframes() {
    let p = plan(&common::paper(), &PlanOptions::default(), &|_| {}, &|| {
        false
    })
    .expect("plans");
    let bad = common::relay_violations(&p.scenario, &p.sorties);
    assert!(bad.is_empty(), "{bad:#?}");
    let relays: Vec<_> = p.sorties.iter().filter(|s| s.role == Role::Relay).collect();
    let summary = p
        .relays
        .as_ref()
        .expect("the paper's FY-1s work inside radar range");
    assert_eq!(summary.airframes as usize, common::airframes(&relays));
    // The plan meets its own lower bound (two FY-1s work more than 100 km apart at once).
    assert_eq!(
        summary.airframes, summary.lower_bound,
        "{}",
        summary.bound_reason
    );
    assert_eq!(
        p.totals.airframes_used.get("FY-2").copied(),
        Some(summary.airframes)
    );
    // Every relay sortie says whom it covers, within its own flight.
    for s in &relays {
        assert!(!s.covers.is_empty(), "{} covers no one", s.id);
        for c in &s.covers {
            assert!(
                c.from_h.0 >= s.takeoff_h.0 && c.to_h.0 <= s.landing_h.0,
                "{}: {c:?}",
                s.id
            );
            assert!(
                p.sorties
                    .iter()
                    .any(|r| r.id == c.sortie && r.role == Role::Recon)
            );
        }
    }
    // Delays are reported, and the reconnaissance plan still meets every constraint.
    assert!(common::violations(&p, true).is_empty());
    let report = sortie::formats::report::render(&p);
    assert!(
        report.contains("## Table 6. Communication relays"),
        "{report}"
    );
    assert!(report.contains(&format!("Lower bound: {}", summary.lower_bound)));
}

#[test]
fn too_few_relays_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/missions/paper.toml"))
        .unwrap();
    // Keep one FY-2 in all, at P02, the base farthest from the targets.
    let one = text
        .replace(", FY-2 = 1 }", " }")
        .replace("fleet = { FY-2 = 1 }", "fleet = { }");
    let one = one.replacen(
        "name = \"P02\"\nx_km = 264.0\ny_km = 44.0\nfleet = { }",
        "name = \"P02\"\nx_km = 264.0\ny_km = 44.0\nfleet = { FY-2 = 1 }",
        1,
    );
    assert!(one.contains("fleet = { FY-2 = 1 }"), "test edit failed");
    let scenario = dir.path().join("one-relay.toml");
    std::fs::write(&scenario, one).unwrap();
    let out_dir = dir.path().join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args([
            "plan",
            scenario.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("relays:") && stderr.contains("P01-FY-1"),
        "{stderr}"
    );
    assert!(
        stderr.contains(" h"),
        "the refusal names the time: {stderr}"
    );
    assert!(
        !out_dir.exists(),
        "a refused plan wrote {}",
        out_dir.display()
    );
}

#[test]
fn a_generated_scenario_plans_with_relays_and_every_mission_passes_its_checks() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("g300.toml");
    let out_dir = dir.path().join("out");
    let sortie = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_sortie"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    sortie(&[
        "scenario",
        "generate",
        "--targets",
        "300",
        "--seed",
        "3",
        "--out",
        scenario.to_str().unwrap(),
    ]);
    // `plan` refuses to write anything unless every mission passes its pre-takeoff checks.
    sortie(&[
        "plan",
        scenario.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
    ]);
    sortie(&["validate", out_dir.to_str().unwrap()]);
    let p = sortie::formats::read_plan(&out_dir.join("plan.json")).unwrap();
    let relays: Vec<_> = p.sorties.iter().filter(|s| s.role == Role::Relay).collect();
    assert!(!relays.is_empty());
    let bad = common::relay_violations(&p.scenario, &p.sorties);
    assert!(bad.is_empty(), "{bad:#?}");
    assert!(common::violations(&p, true).is_empty());
    let summary = p.relays.as_ref().unwrap();
    assert!(summary.airframes >= summary.lower_bound);
    for s in &p.sorties {
        assert!(
            out_dir.join(format!("{}.waypoints", s.id)).exists(),
            "{}",
            s.id
        );
    }
}
