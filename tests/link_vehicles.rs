//! Every vehicle side, end to end through `sortie`: MAVSDK's own C++ `MissionRawServer`
//! (sitl/mavsdk_vehicle.py, an implementation sortie did not write), the mock answering as PX4's
//! `mavlink_mission.cpp` does, and the mock answering as ArduPilot does. Each gets a relay
//! sortie of a real plan (loiters, speed changes, camera triggers, RTL) with `upload --verify`,
//! then `download` and `clear`, lossless and through a seeded relay that loses 20 % of the
//! datagrams each way and duplicates and reorders 10 %. What the vehicle ends up holding (its
//! own record) is compared with the file, field by field as the vehicle keeps them.

mod link_common;

use link_common::{Proc, Run, free_port, planned, root, setup, sortie};
use mavlink::dialects::common::MISSION_ITEM_INT_DATA;
use serde_json::Value;
use sortie::link::Autopilot;
use sortie::link::storage;
use std::path::{Path, PathBuf};

use std::sync::OnceLock;
use std::time::Duration;

/// A lossy read-back from MAVSDK may take several passes.
const SLOW: Duration = Duration::from_secs(120);

fn run(args: &[&str]) -> Run {
    sortie(args, SLOW)
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Side {
    Mavsdk,
    Px4,
    ArduPilot,
}

impl Side {
    fn autopilot(self) -> Autopilot {
        match self {
            Side::Mavsdk => {
                Autopilot::Other(mavlink::dialects::common::MavAutopilot::MAV_AUTOPILOT_GENERIC)
            }
            Side::Px4 => Autopilot::Px4,
            Side::ArduPilot => Autopilot::ArduPilot,
        }
    }
}

/// A vehicle of `side`, at the mission's take-off, behind a relay with `faults` (none: none).
/// Returns the processes, our connection string and the vehicle's record file.
fn vehicle(
    side: Side,
    sysid: u8,
    home: &MISSION_ITEM_INT_DATA,
    faults: &[&str],
    tmp: &Path,
) -> (Vec<Proc>, String, PathBuf) {
    setup();
    let (gcs_port, vehicle_port) = (free_port(), free_port());
    let ours = format!("udpin:127.0.0.1:{gcs_port}");
    let mut procs = Vec::new();
    let vehicle_link = if faults.is_empty() {
        format!("udpout:127.0.0.1:{gcs_port}")
    } else {
        let ready = tmp.join(format!("relay-{sysid}.ready"));
        let mut args: Vec<String> = vec![
            root().join("sitl/lossy_relay.py").display().to_string(),
            "--vehicle".into(),
            format!("udpin:127.0.0.1:{vehicle_port}"),
            "--gcs".into(),
            format!("udpout:127.0.0.1:{gcs_port}"),
            "--ready-file".into(),
            ready.display().to_string(),
        ];
        args.extend(faults.iter().map(|s| s.to_string()));
        procs.push(Proc::start(&args, &ready));
        format!("udpout:127.0.0.1:{vehicle_port}")
    };
    let ready = tmp.join(format!("vehicle-{sysid}.ready"));
    let dump = tmp.join(format!("vehicle-{sysid}.json"));
    let at = format!(
        "--home={:.7},{:.7},{}",
        f64::from(home.x) / 1e7,
        f64::from(home.y) / 1e7,
        home.z
    );
    let mut args: Vec<String> = match side {
        Side::Mavsdk => vec![root().join("sitl/mavsdk_vehicle.py").display().to_string()],
        _ => vec![root().join("sitl/mock_autopilot.py").display().to_string()],
    };
    args.extend([
        "--sysid".into(),
        sysid.to_string(),
        "--link".into(),
        vehicle_link,
        "--ready-file".into(),
        ready.display().to_string(),
        "--dump".into(),
        dump.display().to_string(),
        at,
    ]);
    match side {
        Side::Px4 => args.extend(
            [
                "--autopilot",
                "px4",
                "--param",
                "FW_AIRSPD_MAX=92",
                "--param",
                "FW_R_LIM=85",
            ]
            .map(String::from),
        ),
        Side::ArduPilot => args.extend(
            ["--param", "AIRSPEED_MAX=92", "--param", "ROLL_LIMIT_DEG=85"].map(String::from),
        ),
        Side::Mavsdk => {}
    }
    procs.push(Proc::start(&args, &ready));
    (procs, ours, dump)
}

/// The paper plan, once per test binary: its directory and its shortest sortie (a relay's).
fn plan() -> &'static (tempfile::TempDir, String, Vec<MISSION_ITEM_INT_DATA>) {
    static PLAN: OnceLock<(tempfile::TempDir, String, Vec<MISSION_ITEM_INT_DATA>)> =
        OnceLock::new();
    PLAN.get_or_init(|| {
        let (dir, mut sorties) = planned("paper.toml");
        sorties.sort_by_key(|(_, items)| items.len());
        let (id, items) = sorties.swap_remove(0);
        (dir, id, items)
    })
}

/// What the vehicle's record says it holds.
fn held(dump: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(dump).expect("vehicle record");
    let v: Value = serde_json::from_str(&text).expect("record json");
    v["mission"].as_array().cloned().unwrap_or_default()
}

/// The vehicle holds `file` as it keeps missions: what `storage::kept` says of each item it
/// was sent (non-ArduPilot vehicles get it without the home item), field by field.
fn assert_holds(side: Side, file: &[MISSION_ITEM_INT_DATA], dump: &Path) {
    let autopilot = side.autopilot();
    let sent = autopilot.mission_for(file);
    let got = held(dump);
    assert_eq!(got.len(), sent.len(), "{side:?} holds {} items", got.len());
    for (s, g) in sent.iter().zip(&got) {
        // The mock records items as uploaded; MAVSDK as it stored them (everything).
        let want = if side == Side::Mavsdk {
            storage::kept(autopilot, s).item
        } else {
            s.clone()
        };
        let num = |k: &str| g[k].as_f64().unwrap_or(f64::NAN);
        assert_eq!(
            g["command"].as_u64(),
            Some(want.command as u64),
            "{side:?} seq {}",
            s.seq
        );
        assert_eq!(
            g["x"].as_i64(),
            Some(i64::from(want.x)),
            "{side:?} seq {}",
            s.seq
        );
        assert_eq!(
            g["y"].as_i64(),
            Some(i64::from(want.y)),
            "{side:?} seq {}",
            s.seq
        );
        assert!(
            (num("z") - f64::from(want.z)).abs() < 1e-3,
            "{side:?} seq {} z",
            s.seq
        );
        for (k, v) in [
            ("param1", want.param1),
            ("param2", want.param2),
            ("param3", want.param3),
        ] {
            assert!(
                (num(k) - f64::from(v)).abs() < 1e-4,
                "{side:?} seq {} {k}: {} against {v}",
                s.seq,
                num(k)
            );
        }
    }
}

/// Upload with verify, read back, clear, and upload again right after, against `side`.
fn round_trip(side: Side, sysid: u8, faults: &[&str]) {
    let (dir, id, items) = plan();
    let plan_dir = dir.path().join("plan");
    let tmp = tempfile::tempdir().unwrap();
    let (mut procs, url, dump) = vehicle(side, sysid, &items[0], faults, tmp.path());
    let fleet = tmp.path().join("fleet.toml");
    std::fs::write(
        &fleet,
        format!("[[vehicle]]\nid = \"{id}\"\nconnect = \"{url}\"\nsysid = {sysid}\n"),
    )
    .unwrap();
    let p = plan_dir.to_str().unwrap();
    let f = fleet.to_str().unwrap();
    let label = format!("{side:?} {faults:?}");

    let up = run(&["upload", p, "--fleet", f, "--verify"]);
    assert_eq!(up.code, 0, "{label}\n{}\n{}", up.stdout, up.stderr);
    assert!(
        up.stdout.contains("uploaded, verified"),
        "{label}: {}",
        up.stdout
    );
    let strategy = if side == Side::ArduPilot {
        "pipelined"
    } else {
        "spec"
    };
    assert!(up.stdout.contains(strategy), "{label}: {}", up.stdout);

    let back = tmp.path().join("back.waypoints");
    let sys = sysid.to_string();
    let down = run(&[
        "download",
        "--connect",
        &url,
        "--sysid",
        &sys,
        "--out",
        back.to_str().unwrap(),
    ]);
    assert_eq!(down.code, 0, "{label}\n{}\n{}", down.stdout, down.stderr);
    let got = sortie::formats::wpl::parse(&std::fs::read_to_string(&back).unwrap()).unwrap();
    // The file read back is the mission as the vehicle keeps it, with a home in item 0.
    assert_eq!(got.len(), items.len(), "{label}");
    let autopilot = side.autopilot();
    let sent = autopilot.mission_for(items);
    let back_items = autopilot.mission_for(&got);
    sortie::link::verify::compare(&sent, &back_items, autopilot)
        .unwrap_or_else(|e| panic!("{label}: {e}"));

    let clear = run(&["clear", "--connect", &url, "--sysid", &sys]);
    assert_eq!(clear.code, 0, "{label}\n{}", clear.stderr);
    // A clear, then an upload, right after a read-back: the vehicle is not left busy.
    let again = run(&["upload", p, "--fleet", f]);
    assert_eq!(again.code, 0, "{label}\n{}\n{}", again.stdout, again.stderr);

    // Stop the vehicle (and relay) so that the record is final.
    for proc in procs.iter_mut().rev() {
        proc.stop();
    }
    assert_holds(side, items, &dump);
}

const LOSSY: [&str; 8] = [
    "--drop",
    "0.2",
    "--duplicate",
    "0.1",
    "--reorder",
    "0.1",
    "--seed",
    "SEED",
];

fn lossy(seed: &str) -> Vec<&str> {
    LOSSY
        .iter()
        .map(|a| if *a == "SEED" { seed } else { *a })
        .collect()
}

#[test]
fn mavsdk_vehicle_side_lossless_and_lossy() {
    round_trip(Side::Mavsdk, 61, &[]);
    for seed in ["1", "2"] {
        round_trip(Side::Mavsdk, 62, &lossy(seed));
    }
}

#[test]
fn px4_vehicle_side_lossless_and_lossy() {
    round_trip(Side::Px4, 63, &[]);
    for seed in ["1", "2"] {
        round_trip(Side::Px4, 64, &lossy(seed));
    }
}

#[test]
fn ardupilot_vehicle_side_lossless_and_lossy() {
    round_trip(Side::ArduPilot, 65, &[]);
    for seed in ["1", "2"] {
        round_trip(Side::ArduPilot, 66, &lossy(seed));
    }
}
