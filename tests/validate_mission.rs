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
    assert!(lone.stdout.contains("1 mission passes"));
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
        r.stderr.contains("1 of 1 mission fails")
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

const FIGURES: [&str; 6] = [
    "--speed-kmh",
    "200",
    "--endurance-h",
    "10",
    "--turn-radius-m",
    "70",
];

/// `text` with field `col` of the row of item `seq` (a .waypoints file) set to `value`.
fn with_field(text: &str, seq: usize, col: usize, value: &str) -> String {
    text.lines()
        .map(|l| {
            let mut f: Vec<&str> = l.split('\t').collect();
            if f.len() == 12 && f[0] == seq.to_string() {
                f[col] = value;
            }
            f.join("\t")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Speeds and altitudes no airframe flies, in a `.waypoints` file edited by hand: once
/// measured as "0.000 h ... ok" or replaced by the cruise speed, now bad input (exit 2) that
/// names the file, the line, the item and the range.
#[test]
fn a_waypoints_speed_or_altitude_out_of_range_is_refused_with_file_line_item_and_range() {
    let s = setup();
    let text = std::fs::read_to_string(s.planned.join("FY1-01.waypoints")).unwrap();
    let row = |seq: usize| text.lines().nth(seq + 1).unwrap().to_owned();
    assert!(
        row(2).contains("\t178\t"),
        "item 2 is DO_CHANGE_SPEED: {}",
        row(2)
    );
    assert!(
        row(3).starts_with("3\t0\t3\t16\t"),
        "item 3 is a waypoint: {}",
        row(3)
    );
    let file = s.lone.join("m.waypoints");
    let path = file.to_str().unwrap().to_owned();
    let run = |edited: String| {
        std::fs::write(&file, edited).unwrap();
        let mut args = vec![path.as_str()];
        args.extend(FIGURES);
        validate(&args)
    };
    for speed in ["inf", "1e39", "0", "-5", "nan", "NaN"] {
        let r = run(with_field(&text, 2, 5, speed));
        assert_eq!(r.code, 2, "speed {speed}: {}{}", r.stdout, r.stderr);
        assert!(
            r.stderr
                .contains("m.waypoints: line 4: item 2 DO_CHANGE_SPEED param2 (speed): ")
                && r.stderr.contains("within 1..=850 m/s"),
            "speed {speed}: {}",
            r.stderr
        );
        assert!(!r.stdout.contains("ok"), "{}", r.stdout);
    }
    let inf = run(with_field(&text, 2, 5, "1e39"));
    assert!(inf.stderr.contains(": 1e39 m/s; "), "{}", inf.stderr);
    // MAVLink's "no change" stays what it means: the airframe's cruise speed.
    let unchanged = run(with_field(&text, 2, 5, "-1"));
    assert_eq!(unchanged.code, 0, "{}", unchanged.stderr);
    for (alt, words) in [
        ("nan", "NaN m; it must be finite and within -9500..=30000 m"),
        (
            "-1e39",
            "-1e39 m; it must be finite and within -9500..=30000 m",
        ),
        (
            "-5000",
            "-5000 m above home (584 m AMSL) is -4416 m AMSL; altitudes must lie within -500..=39000 m AMSL",
        ),
    ] {
        let r = run(with_field(&text, 3, 10, alt));
        assert_eq!(r.code, 2, "altitude {alt}: {}{}", r.stdout, r.stderr);
        let named =
            format!("m.waypoints: line 5: item 3 NAV_WAYPOINT altitude (relative): {words}");
        assert!(r.stderr.contains(&named), "`{named}` in {}", r.stderr);
    }
}

/// The same in a QGroundControl `.plan`: JSON has no infinity, but 1e39 overflows MAVLink's
/// f32 to one, and null is NaN.
#[test]
fn a_qgc_plans_speed_or_altitude_out_of_range_is_refused_with_file_item_and_range() {
    let s = setup();
    let text = std::fs::read_to_string(s.planned.join("FY1-01.plan")).unwrap();
    let plan: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(plan["mission"]["items"][1]["command"], 178);
    let file = s.lone.join("m.plan");
    let path = file.to_str().unwrap().to_owned();
    let run = |edited: &serde_json::Value| {
        std::fs::write(&file, edited.to_string()).unwrap();
        let mut args = vec![path.as_str()];
        args.extend(FIGURES);
        validate(&args)
    };
    for speed in [
        serde_json::json!(1e39),
        serde_json::json!(0),
        serde_json::json!(-5),
        serde_json::Value::Null,
    ] {
        let mut edited = plan.clone();
        edited["mission"]["items"][1]["params"][1] = speed.clone();
        let r = run(&edited);
        assert_eq!(r.code, 2, "speed {speed}: {}{}", r.stdout, r.stderr);
        assert!(
            r.stderr.contains(
                "m.plan: mission.items[1].params: item 2 DO_CHANGE_SPEED param2 (speed): "
            ) && r.stderr.contains("within 1..=850 m/s"),
            "speed {speed}: {}",
            r.stderr
        );
    }
    for alt in [
        serde_json::Value::Null,
        serde_json::json!(-1e39),
        serde_json::json!(-5000),
    ] {
        let mut edited = plan.clone();
        edited["mission"]["items"][2]["params"][6] = alt.clone();
        let r = run(&edited);
        assert_eq!(r.code, 2, "altitude {alt}: {}{}", r.stdout, r.stderr);
        assert!(
            r.stderr.contains(
                "m.plan: mission.items[2].params: item 3 NAV_WAYPOINT altitude (relative): "
            ) && (r.stderr.contains("m AMSL") || r.stderr.contains("-9500..=30000 m")),
            "altitude {alt}: {}",
            r.stderr
        );
    }
}

/// MISSION_COUNT carries at most 65 535 items: a longer mission is refused when its file is
/// read, at the row past the limit, not after a vehicle has been reached.
#[test]
fn a_mission_of_65536_items_is_refused_when_read() {
    let s = setup();
    let mut wpl =
        String::from("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.3632620\t149.1652370\t584\t1\n");
    wpl.push_str("1\t0\t3\t22\t15\t0\t0\t0\t-35.3632620\t149.1652370\t300\t1\n");
    for seq in 2..65_536 {
        wpl.push_str(&format!(
            "{seq}\t0\t3\t16\t0\t0\t0\t0\t-35.36\t149.16\t300\t1\n"
        ));
    }
    let file = s.lone.join("big.waypoints");
    std::fs::write(&file, &wpl).unwrap();
    let mut args = vec![file.to_str().unwrap()];
    args.extend(FIGURES);
    let r = validate(&args);
    assert_eq!(r.code, 2, "{}{}", r.stdout, r.stderr);
    assert!(
        r.stderr
            .contains("big.waypoints: line 65537: 65536 items or more")
            && r.stderr.contains("at most 65535 items"),
        "{}",
        r.stderr
    );
    // One row fewer is a mission MAVLink can carry.
    let cut = wpl.trim_end().rsplit_once('\n').unwrap().0.to_owned();
    std::fs::write(&file, cut).unwrap();
    let r = validate(&args);
    assert_ne!(r.code, 2, "{}", r.stderr);

    let mut items: Vec<serde_json::Value> = Vec::new();
    for _ in 0..65_535 {
        items.push(serde_json::json!({
            "type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": true,
            "params": [0, 0, 0, null, -35.36, 149.16, 300],
        }));
    }
    let plan = serde_json::json!({
        "fileType": "Plan",
        "mission": { "plannedHomePosition": [-35.363262, 149.165237, 584], "items": items },
    });
    let file = s.lone.join("big.plan");
    std::fs::write(&file, plan.to_string()).unwrap();
    let mut args = vec![file.to_str().unwrap()];
    args.extend(FIGURES);
    let r = validate(&args);
    assert_eq!(r.code, 2, "{}{}", r.stdout, r.stderr);
    assert!(
        r.stderr
            .contains("big.plan: mission.items: 65536 items or more"),
        "{}",
        r.stderr
    );
}
