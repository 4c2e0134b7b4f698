//! `sortie plan` end to end: files written, read back, checked; failures write nothing.

mod common;

use std::process::Command;

fn sortie() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sortie"))
}

/// Run `cmd` and insist it succeeded, showing its stderr when it did not.
fn succeeds(cmd: &mut Command) -> std::process::Output {
    let run = cmd.output().expect("runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    run
}

fn paper_toml() -> String {
    format!("{}/missions/paper.toml", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn plan_writes_a_plan_that_reads_back_and_meets_every_constraint() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let run = succeeds(
        sortie()
            .args(["plan", &paper_toml(), "--out"])
            .arg(&out)
            .args(["--json", "--seed", "7"]),
    );
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).expect("json summary");
    assert_eq!(summary["seed"], 7);
    let text = std::fs::read_to_string(out.join("plan.json")).expect("plan.json");
    let plan: sortie::plan::Plan = serde_json::from_str(&text).expect("plan.json parses as a Plan");
    assert_eq!(plan.schema, sortie::plan::PLAN_SCHEMA);
    assert_eq!(plan.seed, 7);
    assert_eq!(summary["sorties"], plan.sorties.len());
    let bad = common::violations(&plan, true);
    assert!(bad.is_empty(), "{bad:#?}");
    // Field names the flight helper and other readers rely on.
    let raw: serde_json::Value = serde_json::from_str(&text).expect("json");
    let s0 = &raw["sorties"][0];
    for key in [
        "id",
        "airframe_type",
        "airframe_id",
        "base",
        "role",
        "sensor",
        "takeoff_h",
        "landing_h",
        "path_km",
        "path_latlon",
        "observations",
        "length_km",
        "time_h",
        "exposure_h",
    ] {
        assert!(!s0[key].is_null(), "sortie field {key} missing");
    }
    assert_eq!(s0["role"], "recon");
    assert!(raw["totals"]["makespan_h"].is_number());
    let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(report.contains("Table 4") && report.contains("Table 5"));
    for s in &plan.sorties {
        assert!(
            report.contains(&s.airframe_id),
            "{} not in the report",
            s.airframe_id
        );
    }
}

#[test]
fn an_infeasible_plan_exits_1_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let run = sortie()
        .args(["plan", &paper_toml(), "--clusters", "1", "--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    // K = 1 fits the paper's FY-1; make it not fit by shortening endurance in a copy.
    assert!(run.status.success());
    let text = std::fs::read_to_string(paper_toml()).expect("paper.toml");
    let short = text.replace("endurance_h = 10.0", "endurance_h = 5.0");
    assert_ne!(
        short, text,
        "paper.toml states FY-1 endurance as endurance_h = 10.0"
    );
    let scenario = dir.path().join("short.toml");
    std::fs::write(&scenario, short).expect("write");
    let out2 = dir.path().join("out2");
    let run = sortie()
        .args(["plan", "--clusters", "1", "--quiet", "--out"])
        .arg(&out2)
        .arg(&scenario)
        .output()
        .expect("runs");
    assert_eq!(run.status.code(), Some(1));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("endurance (Eq. 10)") && err.contains("over by"),
        "{err}"
    );
    assert!(!out2.exists(), "nothing may be written when planning fails");
    // Nor is a staging directory left behind.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .expect("ls")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(left.is_empty());
}

#[test]
fn bad_usage_exits_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let run = sortie()
        .args([
            "plan",
            &paper_toml(),
            "--clusters",
            "11",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("runs");
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("K must be 1 to 10"));
    assert!(!out.exists());
    let run = sortie()
        .args(["plan", "no/such/file.toml", "--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert_eq!(run.status.code(), Some(2));
    assert!(!out.exists());
}

#[test]
fn every_planned_sortie_passes_the_pre_takeoff_check_as_flown() {
    // Short endurance, so that sorties are planned close to the limit; the flown missions
    // (Dubins turns, climb and descent, WGS84 legs) must still pass `sortie validate`.
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(paper_toml()).expect("paper.toml");
    let short = text.replace("endurance_h = 10.0", "endurance_h = 5.0");
    let scenario = dir.path().join("short.toml");
    std::fs::write(&scenario, short).expect("write");
    let out = dir.path().join("out");
    succeeds(
        sortie()
            .args(["plan", "--quiet", "--out"])
            .arg(&out)
            .arg(&scenario),
    );
    let flight = dir.path().join("flight");
    succeeds(
        sortie()
            .arg("export")
            .arg(out.join("plan.json"))
            .arg("--out")
            .arg(&flight),
    );
    let run = sortie()
        .arg("validate")
        .arg(&flight)
        .output()
        .expect("runs");
    assert!(
        run.status.success(),
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
}
