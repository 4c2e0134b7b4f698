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

/// `sortie plan SCENARIO --out OUT --quiet` with `extra` flags.
fn plan_into(scenario: &str, out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    sortie()
        .args(["plan", scenario, "--quiet", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("runs")
}

/// The names in `dir`, sorted.
fn listing(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("ls")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The files a plan directory holds for `plan.json`: four of its own, two per sortie.
fn files_of(dir: &std::path::Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("plan.json")).expect("plan.json");
    let plan: sortie::plan::Plan = serde_json::from_str(&text).expect("a plan");
    let mut names: Vec<String> = ["plan.json", "report.md", "map.svg", "plan.geojson"]
        .map(String::from)
        .into();
    for s in &plan.sorties {
        let stem = sortie::formats::flight_files::file_stem(&s.id);
        names.push(format!("{stem}.waypoints"));
        names.push(format!("{stem}.plan"));
    }
    names.sort();
    names
}

#[test]
fn planning_twice_into_one_directory_leaves_only_the_second_plan() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let first = plan_into(&paper_toml(), &out, &["--clusters", "3"]);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let before = listing(&out);
    assert_eq!(before, files_of(&out));
    let second = plan_into(&paper_toml(), &out, &[]);
    assert!(
        second.status.success(),
        "{}",
        String::from_utf8_lossy(&second.stderr)
    );
    let after = listing(&out);
    assert_eq!(after, files_of(&out), "only the second plan's files");
    assert!(
        before.iter().any(|f| !after.contains(f)),
        "the two plans share every file name; the test proves nothing"
    );
    // What is there is the second plan: every mission of its plan.json validates.
    let run = sortie().arg("validate").arg(&out).output().expect("runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

#[test]
fn a_directory_holding_files_sortie_did_not_write_is_refused_untouched() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let first = plan_into(&paper_toml(), &out, &["--clusters", "3"]);
    assert!(first.status.success());
    // A stray .waypoints no sortie of the previous plan names, and a note.
    std::fs::write(out.join("edited-by-hand.waypoints"), "QGC WPL 110\n").expect("write");
    std::fs::write(out.join("notes.txt"), "mine").expect("write");
    let snapshot = |d: &std::path::Path| -> Vec<(String, Vec<u8>)> {
        listing(d)
            .into_iter()
            .map(|n| {
                let bytes = std::fs::read(d.join(&n)).expect("read");
                (n, bytes)
            })
            .collect()
    };
    let before = snapshot(&out);
    let run = plan_into(&paper_toml(), &out, &[]);
    assert_eq!(run.status.code(), Some(2));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("edited-by-hand.waypoints")
            && err.contains("notes.txt")
            && err.contains("sortie did not write"),
        "{err}"
    );
    assert!(
        !err.contains("P01-FY-1"),
        "only the strays are named: {err}"
    );
    assert_eq!(snapshot(&out), before, "the directory is untouched");

    // A directory of someone else's, with no plan.json at all: refused too.
    let theirs = dir.path().join("theirs");
    std::fs::create_dir(&theirs).expect("mkdir");
    std::fs::write(theirs.join("mission.waypoints"), "QGC WPL 110\n").expect("write");
    let run = plan_into(&paper_toml(), &theirs, &[]);
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("mission.waypoints"));
    assert_eq!(listing(&theirs), ["mission.waypoints"]);
}

/// The paper scenario with the turn radii of FY-1 and FY-2 (70 m each in the paper) set to
/// `fy1` and `fy2` metres, and `strict` in its options.
fn paper_with_turn_radii(dir: &std::path::Path, fy1: f64, fy2: f64, strict: bool) -> String {
    let text = std::fs::read_to_string(paper_toml()).expect("paper.toml");
    let radius = "turn_radius_m = 70.0";
    let reserve = "reserve_fraction = 0.10";
    assert!(
        text.matches(radius).count() == 2 && text.contains(reserve),
        "paper.toml states FY-1's and FY-2's {radius} and {reserve}"
    );
    let changed = text
        .replacen(radius, &format!("turn_radius_m = {fy1:.1}"), 1)
        .replacen(radius, &format!("turn_radius_m = {fy2:.1}"), 1)
        .replace(reserve, &format!("{reserve}\nstrict = {strict}"));
    let path = dir.join(format!("scenario-{fy1}-{fy2}-{strict}.toml"));
    std::fs::write(&path, changed).expect("write");
    path.to_string_lossy().into_owned()
}

#[test]
fn a_plan_that_fails_its_checks_is_kept_for_a_look_but_not_written() {
    // 3 km turns: the planner's allowance for turns is 1 %, and the S-1 routes flown at that
    // radius need more than the 9 h usable.
    let dir = tempfile::tempdir().expect("tempdir");
    let scenario = paper_with_turn_radii(dir.path(), 3000.0, 3000.0, false);
    let out = dir.path().join("out");
    let run = plan_into(&scenario, &out, &[]);
    assert_eq!(run.status.code(), Some(1));
    let err = String::from_utf8_lossy(&run.stderr);
    let kept = dir.path().join("out.rejected");
    assert!(!out.exists(), "nothing in --out");
    assert!(
        err.contains("fail the pre-takeoff checks")
            && err.contains("nothing was written to")
            && err.contains(&kept.display().to_string())
            && err.contains("needs ")
            && err.contains(" h, has 9.000 h"),
        "{err}"
    );
    assert_eq!(listing(&kept), files_of(&kept), "the whole plan is kept");
    let report = std::fs::read_to_string(kept.join("report.md")).expect("report.md");
    let section = report
        .split("## REJECTED: missions that fail the pre-takeoff checks")
        .nth(1)
        .expect("a section of the failures")
        .split("\n## ")
        .next()
        .unwrap_or_default();
    let failing: Vec<&str> = section.lines().filter(|l| l.starts_with("- **")).collect();
    // One line per failing mission, as the error counted them.
    assert!(err.contains(&format!("{} of ", failing.len())), "{section}");
    assert!(
        failing[0].contains("P01-FY-1-1-S1") && failing[0].contains("has 9.000 h"),
        "{section}"
    );
    // The kept missions are the ones that failed: validate says so again.
    let run = sortie().arg("validate").arg(&kept).output().expect("runs");
    assert_eq!(run.status.code(), Some(1));

    // --keep-rejected puts it elsewhere, and planning again replaces it there.
    let elsewhere = dir.path().join("look");
    for _ in 0..2 {
        let run = plan_into(
            &scenario,
            &out,
            &["--keep-rejected", elsewhere.to_str().unwrap()],
        );
        assert_eq!(run.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&run.stderr).contains(&elsewhere.display().to_string()));
        assert_eq!(listing(&elsewhere), files_of(&elsewhere));
    }
    assert!(!out.exists());
}

#[test]
fn turns_the_airframe_cannot_bank_for_warn_and_with_strict_refuse() {
    // The paper's 70 m at 200 km/h: 77.5° of bank, 4.6 g, where the default limit is 45°.
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let run = plan_into(&paper_toml(), &out, &[]);
    assert!(run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    let line = err
        .lines()
        .find(|l| l.starts_with("warning: sorties ") && l.contains("(FY-1)"))
        .unwrap_or_else(|| panic!("no FY-1 bank warning in: {err}"));
    assert!(
        line.ends_with(
            "(FY-1): 70 m at 55.6 m/s needs a 77.5° bank (4.6 g); max_bank_deg is 45: the airframe turns no tighter than 315 m"
        ),
        "{line}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(
        report.contains("| FY-1 | 55.6 | 70 | 77.5° | 4.6 g | 45° | 315 | **beyond the limit**"),
        "{report}"
    );
    // validate warns the same, naming the sortie.
    let wp = std::fs::read_dir(&out)
        .expect("ls")
        .flatten()
        .map(|e| e.path())
        .find(|p| p.to_string_lossy().ends_with("-S1.waypoints"))
        .expect("an S-1 mission");
    let run = sortie().arg("validate").arg(&wp).output().expect("runs");
    assert!(run.status.success());
    let stem = wp.file_stem().unwrap().to_string_lossy().into_owned();
    assert!(
        String::from_utf8_lossy(&run.stderr).contains(&format!(
            "warning: sortie {stem} (FY-1): 70 m at 55.6 m/s needs a 77.5° bank"
        )),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );

    // strict = true: the same plan is refused (exit 1), each mission named with its bank.
    let scenario = paper_with_turn_radii(dir.path(), 70.0, 70.0, true);
    let out2 = dir.path().join("strict");
    let run = plan_into(&scenario, &out2, &[]);
    assert_eq!(run.status.code(), Some(1));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("77.5° bank (4.6 g); max_bank_deg is 45: the airframe turns no tighter than 315 m (strict = true)"),
        "{err}"
    );
    assert!(!out2.exists());
    // Turn radii the airframes fly at 45° (315 m and 708 m at least) pass, strict or not.
    let wide = paper_with_turn_radii(dir.path(), 320.0, 710.0, true);
    let run = plan_into(&wide, &dir.path().join("wide"), &[]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(!String::from_utf8_lossy(&run.stderr).contains("warning"));
}

#[test]
fn every_output_gives_a_sortie_the_length_and_time_its_mission_flies() {
    // plan.json, report.md, map.svg and `validate` print one figure per sortie: the mission's
    // own, measured on its items (WGS84, every arc), to the metre.
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    succeeds(sortie().args(["plan", &paper_toml(), "--out"]).arg(&out));
    let plan: sortie::plan::Plan =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    let run = succeeds(sortie().arg("validate").arg(&out));
    let table = String::from_utf8_lossy(&run.stdout).into_owned();
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let map = std::fs::read_to_string(out.join("map.svg")).unwrap();
    let mut recon_rows = report
        .lines()
        .filter(|l| l.starts_with("| ") && l.contains(" | recon | "));
    for s in &plan.sorties {
        let f = s
            .flown
            .as_ref()
            .unwrap_or_else(|| panic!("{}: no flown figures", s.id));
        let km = format!("{:.3}", f.length_km.0);
        let row = table
            .lines()
            .find(|l| l.split_whitespace().next() == Some(s.id.as_str()))
            .unwrap_or_else(|| panic!("{} not in validate's table:\n{table}", s.id));
        let cols: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(
            (cols[3], cols[4]),
            (km.as_str(), format!("{:.3}", f.time_h.0).as_str()),
            "{}: validate says {row}",
            s.id
        );
        let in_report = match s.role {
            sortie::scenario::Role::Recon => recon_rows.next().unwrap_or(""),
            sortie::scenario::Role::Relay => report
                .lines()
                .find(|l| l.contains(&format!("| {} |", s.id)))
                .unwrap_or(""),
        };
        assert!(
            in_report.contains(&format!("| {km} |")),
            "{}: {km} km not in report row {in_report:?}",
            s.id
        );
        assert!(
            map.contains(&format!("{km} km")),
            "{}: {km} km not in map.svg",
            s.id
        );
        assert!(f.margin_h.0 >= 0.0, "{}: {f:?}", s.id);
    }
    let total: f64 = plan
        .sorties
        .iter()
        .filter(|s| s.role == sortie::scenario::Role::Recon)
        .map(|s| s.flown.as_ref().unwrap().length_km.0)
        .sum();
    assert!(
        report.contains(&format!("| Distance flown | {total:.3} km |")),
        "total {total:.3} not in the report"
    );
}

#[test]
fn a_theatre_far_from_its_origin_plans_missions_that_fly_as_planned() {
    // The paper's theatre moved 1 500 km east of its origin. The scenario's plane, tangent at
    // the origin, shrinks ground distances along the radius there by 5 %: turns drawn in it at
    // 70 m were 67 m on the ground (three of five missions failed their turn checks), and
    // lengths measured in it fall short of what the missions fly.
    let text = std::fs::read_to_string(paper_toml()).unwrap();
    let mut far = String::new();
    for line in text.lines() {
        let mut out = line.to_owned();
        if let Some(i) = line.find("x_km = ") {
            let rest = &line[i + 7..];
            let end = rest.find([',', ' ', '}']).unwrap_or(rest.len());
            let x: f64 = rest[..end].parse().unwrap();
            out = format!("{}x_km = {:.2}{}", &line[..i], x + 1500.0, &rest[end..]);
        }
        far.push_str(&out);
        far.push('\n');
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let scenario = dir.path().join("far.toml");
    std::fs::write(&scenario, far).unwrap();
    let out = dir.path().join("out");
    succeeds(sortie().arg("plan").arg(&scenario).arg("--out").arg(&out));
    let run = succeeds(sortie().arg("validate").arg(&out));
    let table = String::from_utf8_lossy(&run.stdout);
    let rows: Vec<&str> = table
        .lines()
        .filter(|l| {
            l.split_whitespace()
                .next()
                .is_some_and(|id| id.contains("-FY-"))
        })
        .collect();
    // Two reconnaissance sorties and their relays, every one checked.
    assert!(rows.len() >= 4, "{table}");
    for row in rows {
        assert!(row.ends_with("  ok"), "{row}");
    }
}

/// Run `args`; insist on exit 2 and return stderr's lines.
fn usage_error(args: &[&std::ffi::OsStr]) -> Vec<String> {
    let run = sortie().args(args).output().expect("runs");
    let err = String::from_utf8_lossy(&run.stderr).into_owned();
    assert_eq!(run.status.code(), Some(2), "{args:?}: {err}");
    assert!(run.stdout.is_empty(), "{args:?}");
    err.lines()
        .filter(|l| !l.starts_with("warning:"))
        .map(str::to_owned)
        .collect()
}

#[test]
fn usage_errors_exit_2_with_one_sentence_and_a_hint() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("a-file");
    std::fs::write(&file, "mine").expect("write");
    let paper = paper_toml();
    let os = |s: &str| std::ffi::OsString::from(s);
    // --out names a file.
    let lines = usage_error(&[&os("plan"), &os(&paper), &os("--out"), file.as_os_str()]);
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert!(
        lines[0].starts_with("error: ")
            && lines[0].contains("a-file: exists and is not a directory"),
        "{lines:?}"
    );
    assert!(
        lines[1].starts_with("hint: give --out a directory"),
        "{lines:?}"
    );
    assert_eq!(std::fs::read_to_string(&file).expect("read"), "mine");
    // --out cannot be created: the user's path is named, not a temporary of ours, and the
    // refusal comes before any planning.
    let nested = file.join("plan");
    let lines = usage_error(&[&os("plan"), &os(&paper), &os("--out"), nested.as_os_str()]);
    assert!(
        lines[0].contains(&format!("{}: cannot be created", nested.display())),
        "{lines:?}"
    );
    assert!(!lines.iter().any(|l| l.contains(".partial")), "{lines:?}");
    assert!(lines[1].starts_with("hint: "), "{lines:?}");
    // export given the plan's directory instead of its plan.json: the cause once, and a hint
    // with the command that works.
    let out = dir.path().join("out");
    succeeds(
        sortie()
            .args(["plan", &paper, "--quiet", "--out"])
            .arg(&out),
    );
    let again = dir.path().join("again");
    let lines = usage_error(&[
        &os("export"),
        out.as_os_str(),
        &os("--out"),
        again.as_os_str(),
    ]);
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert!(lines[0].contains("is a directory"), "{lines:?}");
    assert_eq!(lines[0].matches("directory").count(), 1, "{lines:?}");
    let suggested = format!(
        "hint: sortie export {} --out DIR",
        out.join("plan.json").display()
    );
    assert_eq!(lines[1], suggested);
    assert!(!again.exists());
}

#[test]
fn with_json_errors_are_json_on_stdout() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("a-file");
    std::fs::write(&file, "mine").expect("write");
    for args in [
        vec![
            "plan".to_owned(),
            paper_toml(),
            "--json".into(),
            "--out".into(),
            file.display().to_string(),
        ],
        // clap's own usage errors too.
        vec!["plan".into(), "--json".into()],
        vec![
            "check".into(),
            "/no/such/scenario.toml".into(),
            "--json".into(),
        ],
    ] {
        let run = sortie().args(&args).output().expect("runs");
        assert_eq!(run.status.code(), Some(2), "{args:?}");
        let v: serde_json::Value = serde_json::from_slice(&run.stdout)
            .unwrap_or_else(|e| panic!("{args:?}: not JSON ({e}): {:?}", run.stdout));
        assert_eq!(v["exit_code"], 2, "{v}");
        let error = v["error"].as_str().expect("error");
        assert!(!error.is_empty() && !error.starts_with("error:"), "{v}");
        assert!(v["hint"].is_string() || v["hint"].is_null(), "{v}");
        assert!(
            !String::from_utf8_lossy(&run.stderr).contains("error:"),
            "{args:?}: the error was printed twice"
        );
    }
}

#[test]
fn an_overflowing_count_says_what_is_wrong_in_words() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(paper_toml())
        .expect("paper")
        .replacen("FY-1 = 2", "FY-1 = 99999999999999999999", 1);
    let path = dir.path().join("big.toml");
    std::fs::write(&path, text).expect("write");
    let lines = usage_error(&[std::ffi::OsStr::new("check"), path.as_os_str()]);
    let all = lines.join("\n");
    assert!(
        all.contains(
            "fleet: 99999999999999999999 is too large; expected a whole number from 0 to 4294967295"
        ),
        "{all}"
    );
    assert!(!all.contains("i128"), "{all}");
}

#[test]
fn a_fleet_file_reports_every_problem_at_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    succeeds(
        sortie()
            .args(["plan", &paper_toml(), "--quiet", "--out"])
            .arg(&out),
    );
    let fleet = dir.path().join("fleet.toml");
    std::fs::write(
        &fleet,
        "[[vehicle]]\nid = \"P01-FY-1-1-S1\"\nconnect = \"tcp:1:2\"\nsysid = 0\n\n[[vehicle]]\nid = \"P01-FY-1-1-S1\"\nconnect = \"udpin:127.0.0.1:14551\"\nsysid = 3\n",
    )
    .expect("write");
    let lines = usage_error(&[
        std::ffi::OsStr::new("upload"),
        out.as_os_str(),
        std::ffi::OsStr::new("--fleet"),
        fleet.as_os_str(),
    ]);
    let f = fleet.display();
    assert_eq!(
        lines,
        [
            format!("error: {f} has 3 problems:"),
            format!(
                "  {f}:3: vehicle 1 (`P01-FY-1-1-S1`): `tcp:1:2`: the scheme must be udpin or udpout, not `tcp`"
            ),
            format!("  {f}:4: vehicle 1 (`P01-FY-1-1-S1`): sysid 0 is not 1..254"),
            format!("  {f}:7: vehicle 2 (`P01-FY-1-1-S1`): the id is also vehicle 1's"),
        ]
    );
}

/// One vocabulary (docs/scenario.md#words) and counts with their right plurals, in what `plan`
/// prints and in report.md; each figure says what it counts (relays apart from
/// reconnaissance, their km apart too).
#[test]
fn plan_and_report_count_in_the_papers_words() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let run = succeeds(sortie().args(["plan", &paper_toml(), "--out"]).arg(&out));
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    let plan: sortie::plan::Plan =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).expect("plan.json"))
            .expect("plan");
    use sortie::scenario::Role;
    let (relays, recon): (Vec<_>, Vec<_>) =
        plan.sorties.iter().partition(|s| s.role == Role::Relay);
    assert_eq!(plan.clusters.len(), 1, "the paper plan is one target group");
    let head = stdout.lines().next().expect("summary");
    assert!(
        head.contains(
            "1 target group of 10 target subgroups (68 targets); 2 reconnaissance sorties: "
        ),
        "{head}"
    );
    // The km beside the reconnaissance sorties are theirs, the relays' their own.
    let recon_km: f64 = recon
        .iter()
        .map(|s| s.flown.as_ref().expect("flown").length_km.0)
        .sum();
    assert!(
        head.contains(&format!("sorties: {recon_km:.1} km")),
        "{head}"
    );
    let relay_km: f64 = relays
        .iter()
        .map(|s| s.flown.as_ref().expect("flown").length_km.0)
        .sum();
    let relay_line = stdout.lines().nth(1).expect("relays line");
    assert!(
        relay_line.starts_with(&format!(
            "relays: {} relay sorties by 2 airframes",
            relays.len()
        )) && relay_line.contains(&format!("{relay_km:.1} km")),
        "{relay_line}"
    );
    assert!(
        report.contains(&format!(
            "68 targets in 10 target subgroups (one radar each), clustered into 1 target group; 2 reconnaissance sorties and {} relay sorties on 4 airframes.",
            relays.len()
        )),
        "{report}"
    );
    for text in [&stdout, &report] {
        for wrong in [
            "(s)",
            "/duties",
            " 1 sorties",
            " 1 target groups",
            " 1 airframes",
            " 1 missions",
            " 1 relay sorties",
            "sub-group",
        ] {
            assert!(!text.contains(wrong), "`{wrong}` in:\n{text}");
        }
    }
    // Table 6's mileage columns are defined beneath it.
    assert!(
        report.contains(
            "External flight mileage: the length of the relay's route outside every radar"
        )
    );
}

/// Hour 0 is the scenario's `[mission] start` (given here at +02:00, kept in UTC): plan.json
/// records it, and report.md and map.svg give each take-off and landing as a UTC time of day
/// that is that start plus the sortie's hours.
#[test]
fn a_mission_start_gives_utc_take_off_and_landing_times() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(paper_toml())
        .expect("paper")
        .replacen(
            "[origin]",
            "[mission]\nstart = \"2026-12-22T08:00:00+02:00\"\n\n[origin]",
            1,
        );
    let scenario = dir.path().join("started.toml");
    std::fs::write(&scenario, text).expect("write");
    let out = dir.path().join("out");
    succeeds(
        sortie()
            .arg("plan")
            .arg(&scenario)
            .arg("--quiet")
            .arg("--out")
            .arg(&out),
    );
    let raw: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).expect("plan.json"))
            .expect("json");
    assert_eq!(raw["start_utc"], "2026-12-22T06:00:00Z");
    let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(
        report.contains(
            "Hour 0 (mission start): 2026-12-22 06:00:00 UTC, the scenario's [mission] start."
        ),
        "{report}"
    );
    let map = std::fs::read_to_string(out.join("map.svg")).expect("map.svg");
    // 06:00 UTC plus h hours, to the minute, on a 24-hour clock, by hand.
    let clock = |h: f64| {
        let minutes = (6.0 * 60.0 + h * 60.0).round() as i64;
        let (day, m) = (minutes.div_euclid(1440), minutes.rem_euclid(1440));
        let hm = format!("{:02}:{:02}", m / 60, m % 60);
        if day == 0 {
            hm
        } else {
            format!("{hm} {day:+}d")
        }
    };
    let sorties = raw["sorties"].as_array().expect("sorties");
    assert!(sorties.len() >= 2);
    for s in sorties {
        let id = s["id"].as_str().expect("id");
        let (off, on) = (
            s["takeoff_h"].as_f64().expect("takeoff_h"),
            s["landing_h"].as_f64().expect("landing_h"),
        );
        let span = format!("{}–{}", clock(off), clock(on));
        let airframe = s["airframe_id"].as_str().expect("airframe");
        let row = report
            .lines()
            .find(|l| {
                l.contains(&format!("| {id} |"))
                    || (l.starts_with(&format!("| {airframe} |"))
                        && l.contains(&format!("| {off:.2} | {on:.2} |")))
            })
            .unwrap_or_else(|| panic!("{id}: no row in report.md"));
        assert!(
            row.contains(&format!("| {off:.2} | {on:.2} | {span} |")),
            "{id}: {row}"
        );
        assert!(
            map.contains(&format!("{id} ·"))
                && map.contains(&format!("{off:.2}–{on:.2} h, {span} UTC")),
            "{id}: {span} not in map.svg's legend"
        );
    }
}

/// Without a `[mission] start` hour 0 is when the plan was made.
#[test]
fn without_a_mission_start_hour_0_is_the_time_the_plan_is_made() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let before = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("clock")
        .as_secs();
    succeeds(
        sortie()
            .args(["plan", &paper_toml(), "--quiet", "--out"])
            .arg(&out),
    );
    let after = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("clock")
        .as_secs();
    let plan: sortie::plan::Plan =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).expect("plan.json"))
            .expect("plan");
    let start = plan.start_utc.expect("start_utc").unix_timestamp() as u64;
    assert!(
        (before..=after).contains(&start),
        "{before} ≤ {start} ≤ {after}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(report.contains("the time the plan was made (the scenario gives no [mission] start)"));
}

#[test]
fn a_mission_start_that_is_not_rfc_3339_is_refused_with_its_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(paper_toml())
        .expect("paper")
        .replacen(
            "[origin]",
            "[mission]\nstart = \"22/12/2026 06:00\"\n\n[origin]",
            1,
        );
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, &text).expect("write");
    let line = text
        .lines()
        .position(|l| l.starts_with("start = "))
        .expect("line")
        + 1;
    let all = usage_error(&[std::ffi::OsStr::new("check"), path.as_os_str()]).join("\n");
    assert!(
        all.contains(&format!("bad.toml:{line}:9: mission: start: \"22/12/2026 06:00\" is not an RFC 3339 date and time")),
        "{all}"
    );
}

#[test]
fn plan_on_a_pipe_prints_a_line_per_stage_and_quiet_prints_none() {
    let dir = tempfile::tempdir().expect("tempdir");
    // `output()` pipes stderr: not a terminal, so stage lines rather than a bar.
    let run = succeeds(
        sortie()
            .args(["plan", &paper_toml(), "--out"])
            .arg(dir.path().join("a")),
    );
    let err = String::from_utf8_lossy(&run.stderr);
    let stages: Vec<&str> = err.lines().filter(|l| l.starts_with("plan: ")).collect();
    for want in ["relays", "missions and pre-takeoff checks", "writing files"] {
        assert!(stages.iter().any(|l| l.ends_with(want)), "{want}: {err}");
    }
    // Route stages say how many routes they compute, never zero.
    let counted: Vec<usize> = stages
        .iter()
        .filter_map(|l| {
            l.strip_suffix(" routes to compute")
                .or_else(|| l.strip_suffix(" route to compute"))
        })
        .filter_map(|l| l.rsplit(": ").next()?.parse().ok())
        .collect();
    assert!(
        !counted.is_empty() && counted.iter().all(|&n| n > 0),
        "{err}"
    );
    // Seconds since the start, in order.
    let secs: Vec<f64> = stages
        .iter()
        .filter_map(|l| l["plan: ".len()..].split(" s ").next()?.trim().parse().ok())
        .collect();
    assert_eq!(secs.len(), stages.len(), "{err}");
    assert!(secs.windows(2).all(|w| w[0] <= w[1]), "{secs:?}");

    let quiet = succeeds(
        sortie()
            .args(["plan", &paper_toml(), "--quiet", "--out"])
            .arg(dir.path().join("b")),
    );
    let err = String::from_utf8_lossy(&quiet.stderr);
    assert!(!err.lines().any(|l| l.starts_with("plan: ")), "{err}");
    // The trace logs the planning stages too, --quiet or not.
    let traced = succeeds(
        sortie()
            .env("SORTIE_LOG", "sortie=debug")
            .args(["plan", &paper_toml(), "--quiet", "--out"])
            .arg(dir.path().join("c")),
    );
    let err = String::from_utf8_lossy(&traced.stderr);
    assert!(
        err.lines()
            .any(|l| l.contains("planning stage") && l.contains("relays")),
        "{err}"
    );
}

#[test]
fn a_time_limit_that_runs_out_in_the_search_for_k_is_said_on_the_stage_lines_and_in_the_report() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("p");
    let run = succeeds(
        sortie()
            .args(["plan", &paper_toml(), "--time-limit", "0", "--out"])
            .arg(&out),
    );
    let err = String::from_utf8_lossy(&run.stderr);
    for sensor in ["S-1", "S-2"] {
        let said = format!(
            "clusters ({sensor}): the time limit ran out in the search for K after 1 split tried"
        );
        assert!(
            err.lines()
                .any(|l| l.starts_with("plan: ") && l.ends_with(&said)),
            "{err}"
        );
        let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
        assert!(report.contains(&said), "{report}");
    }
    succeeds(sortie().arg("validate").arg(&out));
}

#[test]
fn a_tiny_time_limit_on_a_big_scenario_ends_promptly_with_a_plan_or_a_clear_refusal() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scenario = dir.path().join("g2000.toml");
    let out = dir.path().join("out");
    succeeds(
        sortie()
            .args([
                "scenario",
                "generate",
                "--targets",
                "2000",
                "--seed",
                "1",
                "--out",
            ])
            .arg(&scenario),
    );
    let mut child = sortie()
        .arg("plan")
        .arg(&scenario)
        .args(["--time-limit", "0.2", "--quiet", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    // Only a generous bound (machines are noisy): the limit must end every planning stage,
    // not only the colony; the missions and checks after it take seconds.
    let started = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("waits") {
            break s;
        }
        if started.elapsed() > std::time::Duration::from_secs(600) {
            let _ = child.kill();
            panic!("plan --time-limit 0.2 still running after 600 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().expect("stderr"), &mut err)
        .expect("reads");
    match status.code() {
        Some(0) => {
            succeeds(sortie().arg("validate").arg(&out));
        }
        Some(1) => {
            assert!(err.contains("time limit"), "{err}");
            assert!(!out.exists(), "a refused plan wrote {}", out.display());
        }
        other => panic!("exit {other:?}: {err}"),
    }
}
