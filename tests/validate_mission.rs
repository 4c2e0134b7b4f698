//! `sortie validate` on one mission file with no plan beside it: as edited in a ground station,
//! copied elsewhere, or read back from a vehicle. The airframe comes from `--scenario` and
//! `--airframe`, or from flags; the checks are the plan directory's.

#[path = "flight_common/mod.rs"]
mod common;

use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame};
use num_traits::FromPrimitive;
use sortie::flight::FlightOptions;
use sortie::formats::{self, wpl};
use std::path::{Path, PathBuf};
use std::process::Command;

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

fn validate(args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .arg("validate")
        .args(args)
        .output()
        .expect("runs");
    Run {
        code: out.status.code().expect("not killed"),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// A planned directory (the test plan's files), its scenario as TOML, and an empty directory
/// for lone missions.
struct Setup {
    _tmp: tempfile::TempDir,
    planned: PathBuf,
    scenario: String,
    lone: PathBuf,
}

fn setup() -> Setup {
    let tmp = tempfile::tempdir().expect("tempdir");
    let planned = tmp.path().join("planned");
    let plan = common::plan();
    formats::write_flight_files(&plan, &FlightOptions::default(), &planned).expect("writes");
    let scenario = tmp.path().join("scenario.toml");
    std::fs::write(
        &scenario,
        sortie::scenario::generate::to_toml(&plan.scenario),
    )
    .expect("write");
    let lone = tmp.path().join("lone");
    std::fs::create_dir(&lone).expect("mkdir");
    Setup {
        planned,
        scenario: scenario.to_string_lossy().into_owned(),
        lone,
        _tmp: tmp,
    }
}

fn items(path: &Path) -> Vec<MISSION_ITEM_INT_DATA> {
    wpl::parse(&std::fs::read_to_string(path).expect("read")).expect("parses")
}

fn put(path: &Path, items: &[MISSION_ITEM_INT_DATA]) -> String {
    std::fs::write(path, wpl::write(items)).expect("write");
    path.to_string_lossy().into_owned()
}

/// The "required h" figure of the one mission in validate's table.
fn required_h(stdout: &str) -> f64 {
    let row = stdout.lines().nth(1).expect("a table row");
    row.split_whitespace()
        .nth(4)
        .expect("five columns")
        .parse()
        .expect("a number")
}

#[test]
fn a_lone_mission_validates_against_the_scenarios_airframe_as_in_its_plan() {
    let s = setup();
    let file = put(
        &s.lone.join("FY1-01.waypoints"),
        &items(&s.planned.join("FY1-01.waypoints")),
    );
    // Nothing says which airframe flies it: a usage error that says what to pass.
    let bare = validate(&[&file]);
    assert_eq!(bare.code, 2);
    for part in [
        "no plan.json beside it",
        "--scenario SCENARIO.toml --airframe TYPE",
        "--speed-kmh",
        "--endurance-h",
        "--turn-radius-m",
    ] {
        assert!(bare.stderr.contains(part), "`{part}` in {}", bare.stderr);
    }
    // With the scenario's airframe: the same verdict and figures as in the plan directory.
    let lone = validate(&[&file, "--scenario", &s.scenario, "--airframe", "FY-1"]);
    assert_eq!(lone.code, 0, "{}{}", lone.stdout, lone.stderr);
    assert!(lone.stdout.contains("1 mission(s) pass"));
    let planned = validate(&[s.planned.join("FY1-01.waypoints").to_str().unwrap()]);
    assert_eq!(planned.code, 0, "{}", planned.stderr);
    assert_eq!(required_h(&lone.stdout), required_h(&planned.stdout));
    // Or with the airframe's figures as flags.
    let flags = validate(&[
        &file,
        "--speed-kmh",
        "200",
        "--endurance-h",
        "10",
        "--turn-radius-m",
        "70",
    ]);
    assert_eq!(flags.code, 0, "{}", flags.stderr);
    assert_eq!(required_h(&flags.stdout), required_h(&planned.stdout));
    // An airframe type the scenario lacks, a bank out of range: usage errors.
    let r = validate(&[&file, "--scenario", &s.scenario, "--airframe", "FY-9"]);
    assert!(
        r.code == 2 && r.stderr.contains("--airframe FY-9") && r.stderr.contains("FY-1"),
        "{}",
        r.stderr
    );
    let r = validate(&[
        &file,
        "--speed-kmh",
        "200",
        "--endurance-h",
        "10",
        "--turn-radius-m",
        "70",
        "--max-bank-deg",
        "90",
    ]);
    assert!(
        r.code == 2 && r.stderr.contains("--max-bank-deg 90"),
        "{}",
        r.stderr
    );
    let r = validate(&[&file, "--speed-kmh", "200", "--turn-radius-m", "70"]);
    assert!(
        r.code == 2 && r.stderr.contains("give --endurance-h"),
        "{}",
        r.stderr
    );
}

#[test]
fn the_same_mission_as_a_qgc_plan_file_validates_the_same() {
    let s = setup();
    let plan_file = s.lone.join("FY1-01.plan");
    std::fs::copy(s.planned.join("FY1-01.plan"), &plan_file).expect("copy");
    let wp = put(
        &s.lone.join("FY1-01.waypoints"),
        &items(&s.planned.join("FY1-01.waypoints")),
    );
    let a = validate(&[
        plan_file.to_str().unwrap(),
        "--scenario",
        &s.scenario,
        "--airframe",
        "FY-1",
    ]);
    let b = validate(&[&wp, "--scenario", &s.scenario, "--airframe", "FY-1"]);
    assert_eq!((a.code, b.code), (0, 0), "{}{}", a.stderr, b.stderr);
    assert_eq!(required_h(&a.stdout), required_h(&b.stdout));
}

#[test]
fn a_waypoint_moved_far_away_fails_with_the_endurance_shortfall() {
    let s = setup();
    let mut moved = items(&s.planned.join("FY1-01.waypoints"));
    let k = moved
        .iter()
        .position(|i| i.seq > 3 && i.command == MavCmd::MAV_CMD_NAV_WAYPOINT)
        .expect("a waypoint");
    moved[k].x += 100_000_000; // 10° north: some 2 200 km there and back at 200 km/h
    let file = put(&s.lone.join("FY1-01.waypoints"), &moved);
    let r = validate(&[&file, "--scenario", &s.scenario, "--airframe", "FY-1"]);
    assert_eq!(r.code, 1, "{}{}", r.stdout, r.stderr);
    assert!(
        r.stderr.contains("1 of 1 mission(s) fail")
            && r.stderr
                .contains("has 9.000 h (10.000 h endurance less 10 % reserve)"),
        "{}",
        r.stderr
    );
    let needs: f64 = r
        .stderr
        .split("needs ")
        .find_map(|t| t.split(' ').next()?.parse().ok())
        .expect("needs N h");
    assert!(needs > 10.0, "{needs}");
}

#[test]
fn a_mission_as_a_vehicle_returns_it_validates_the_same() {
    let s = setup();
    // The mission with a loiter, as planned (relays loiter to keep their timetable).
    let mut planned = items(&s.planned.join("FY1-01.waypoints"));
    let at = planned
        .iter()
        .position(|i| i.seq > 3 && i.command == MavCmd::MAV_CMD_NAV_WAYPOINT)
        .expect("a waypoint");
    let loiter = MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_NAV_LOITER_TIME,
        param1: 120.0,
        param3: 70.0,
        param4: 1.0,
        ..planned[at]
    };
    planned.insert(at + 1, loiter);
    for (seq, it) in planned.iter_mut().enumerate() {
        it.seq = seq as u16;
    }
    // As ArduPilot sends it back: its own home (a GPS fix a metre off, its own altitude),
    // frames 5/6 for 0/3, and of the loiter's radius only the direction.
    let mut back = planned.clone();
    back[0].x += 7;
    back[0].y -= 5;
    back[0].z = 584.3;
    for it in &mut back {
        it.frame = match it.frame {
            MavFrame::MAV_FRAME_GLOBAL => MavFrame::from_u8(5).expect("frame 5"),
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT => MavFrame::from_u8(6).expect("frame 6"),
            f => f,
        };
        if it.command == MavCmd::MAV_CMD_NAV_LOITER_TIME {
            it.param3 = 1.0;
        }
    }
    let a = put(&s.lone.join("planned.waypoints"), &planned);
    let b = put(&s.lone.join("downloaded.waypoints"), &back);
    let args = ["--scenario", &s.scenario, "--airframe", "FY-1"];
    let ra = validate(&[&[a.as_str()], &args[..]].concat());
    let rb = validate(&[&[b.as_str()], &args[..]].concat());
    assert_eq!(ra.code, 0, "{}{}", ra.stdout, ra.stderr);
    assert_eq!(rb.code, 0, "{}{}", rb.stdout, rb.stderr);
    let (ha, hb) = (required_h(&ra.stdout), required_h(&rb.stdout));
    assert!(ha > 120.0 / 3600.0, "the loiter counts: {ha}");
    assert!(
        (ha - hb).abs() <= 0.001,
        "{ha} h as planned, {hb} h as read back"
    );
}

#[test]
fn turns_beyond_the_bank_limit_warn_and_with_strict_fail() {
    let s = setup();
    let file = put(
        &s.lone.join("m.waypoints"),
        &items(&s.planned.join("FY1-01.waypoints")),
    );
    let base = [
        file.as_str(),
        "--speed-kmh",
        "200",
        "--endurance-h",
        "10",
        "--turn-radius-m",
        "70",
    ];
    let r = validate(&base);
    assert_eq!(r.code, 0);
    assert!(
        r.stderr.contains("warning: sortie m: 70 m at 55.6 m/s needs a 77.5° bank (4.6 g); max_bank_deg is 45: the airframe turns no tighter than 315 m"),
        "{}",
        r.stderr
    );
    let r = validate(&[&base[..], &["--strict"]].concat());
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("needs a 77.5° bank") && r.stderr.contains("(strict = true)"),
        "{}",
        r.stderr
    );
    // An airframe that banks 80° flies it.
    let r = validate(&[&base[..], &["--strict", "--max-bank-deg", "80"]].concat());
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(!r.stderr.contains("warning"), "{}", r.stderr);
}
