//! End-to-end: `sortie upload/download/clear` against the Python mock autopilot (sitl/) on
//! loopback. Each test starts its own mocks on free ports and checks what the mock ends up
//! holding (its JSON dump), not just the exit code.

mod link_common;

use link_common::{LIMIT, Proc, Run, free_port, planned, root, setup, sortie};
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMissionType};
use serde_json::Value;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

struct Mock {
    proc: Proc,
    dump: PathBuf,
    _dir: tempfile::TempDir,
}

impl Mock {
    /// A mock with system id `sysid`; `gcs_listens` picks the SITL layout (we listen on
    /// udpin, the mock sends) or the other one. Returns the mock and our connection string.
    fn start(sysid: u8, gcs_listens: bool, extra: &[&str]) -> (Mock, String) {
        setup();
        let port = free_port();
        let (ours, theirs) = if gcs_listens {
            (
                format!("udpin:127.0.0.1:{port}"),
                format!("udpout:127.0.0.1:{port}"),
            )
        } else {
            (
                format!("udpout:127.0.0.1:{port}"),
                format!("udpin:127.0.0.1:{port}"),
            )
        };
        let dir = tempfile::tempdir().expect("tempdir");
        let dump = dir.path().join("dump.json");
        let ready = dir.path().join("ready.json");
        let mut args: Vec<OsString> = vec![root().join("sitl/mock_autopilot.py").into()];
        args.extend(
            ["--sysid", &sysid.to_string(), "--link", &theirs, "--dump"].map(OsString::from),
        );
        args.push(dump.clone().into());
        args.push("--ready-file".into());
        args.push(ready.clone().into());
        args.extend(extra.iter().map(OsString::from));
        let proc = Proc::start(&args, &ready);
        (
            Mock {
                proc,
                dump,
                _dir: dir,
            },
            ours,
        )
    }

    /// Stop the mock (SIGTERM, so it writes its final dump) and read the dump.
    fn finish(mut self) -> Value {
        self.proc.stop();
        let text = std::fs::read_to_string(&self.dump).expect("dump");
        serde_json::from_str(&text).expect("dump json")
    }
}

/// A mission of `n` items whose coordinates depend on `salt`, so two vehicles' missions differ.
fn mission(n: usize, salt: i32) -> Vec<MISSION_ITEM_INT_DATA> {
    (0..n)
        .map(|i| {
            let (command, frame) = match i {
                0 => (MavCmd::MAV_CMD_NAV_WAYPOINT, MavFrame::MAV_FRAME_GLOBAL),
                1 => (
                    MavCmd::MAV_CMD_NAV_TAKEOFF,
                    MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                ),
                _ if i == n - 1 => (
                    MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
                    MavFrame::MAV_FRAME_MISSION,
                ),
                _ if i % 7 == 3 => (MavCmd::MAV_CMD_DO_CHANGE_SPEED, MavFrame::MAV_FRAME_MISSION),
                _ if i % 5 == 4 => (
                    MavCmd::MAV_CMD_NAV_LOITER_TURNS,
                    MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                ),
                _ => (
                    MavCmd::MAV_CMD_NAV_WAYPOINT,
                    MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                ),
            };
            let positional = frame != MavFrame::MAV_FRAME_MISSION && i != 1;
            MISSION_ITEM_INT_DATA {
                seq: i as u16,
                command,
                frame,
                param1: if command == MavCmd::MAV_CMD_DO_CHANGE_SPEED {
                    0.0
                } else {
                    (i % 3) as f32
                },
                param2: if command == MavCmd::MAV_CMD_DO_CHANGE_SPEED {
                    20.0
                } else {
                    0.0
                },
                // ArduPilot takes a NaN (no yaw) only in a waypoint's param4
                // (AP_Mission::sanity_check_params).
                param4: if i % 2 == 0 && command == MavCmd::MAV_CMD_NAV_WAYPOINT {
                    f32::NAN
                } else {
                    0.0
                },
                x: if positional {
                    -353_632_620 + salt * 10_000 + i as i32 * 900
                } else {
                    0
                },
                y: if positional {
                    1_491_652_370 + salt * 10_000 - i as i32 * 700
                } else {
                    0
                },
                z: if i == 0 {
                    584.09
                } else if positional || i == 1 {
                    100.0 + i as f32 * 0.5
                } else {
                    0.0
                },
                autocontinue: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                ..Default::default()
            }
        })
        .collect()
}

fn write_mission(dir: &Path, id: &str, items: &[MISSION_ITEM_INT_DATA]) {
    std::fs::write(
        dir.join(format!("{id}.waypoints")),
        sortie::formats::wpl::write(items),
    )
    .expect("write mission");
}

/// `sortie upload DIR/ID.waypoints --vehicle ID=URL --no-checks EXTRA...`: one synthetic
/// mission to one vehicle. These missions are not plans an airframe could fly (they are shaped
/// to exercise the link), so the pre-takeoff checks would refuse them; the checks have tests of
/// their own (tests/upload_checks.rs).
fn upload_one(dir: &Path, id: &str, url: &str, extra: &[&str]) -> Run {
    let vehicle = format!("{id}={url}");
    let file = dir.join(format!("{id}.waypoints"));
    let mut args = vec![
        "upload",
        file.to_str().unwrap(),
        "--vehicle",
        &vehicle,
        "--no-checks",
    ];
    args.extend_from_slice(extra);
    sortie(&args, LIMIT)
}

fn write_fleet(dir: &Path, vehicles: &[(&str, &str, u8)]) -> PathBuf {
    let mut text = String::new();
    for (id, url, sysid) in vehicles {
        text.push_str(&format!(
            "[[vehicle]]\nid = \"{id}\"\nconnect = \"{url}\"\nsysid = {sysid}\n\n"
        ));
    }
    let path = dir.join("fleet.toml");
    std::fs::write(&path, text).expect("write fleet");
    path
}

/// The mission the mock holds matches what we sent: command and x/y of every item but home.
fn assert_holds(dump: &Value, sent: &[MISSION_ITEM_INT_DATA]) {
    assert_holds_from(dump, sent, 1);
}

/// As [`assert_holds`], comparing from item `first` (0 for a vehicle that keeps no home).
fn assert_holds_from(dump: &Value, sent: &[MISSION_ITEM_INT_DATA], first: usize) {
    let held = dump["mission"].as_array().expect("mission array");
    assert_eq!(
        held.len(),
        sent.len(),
        "mock {} holds {} items",
        dump["sysid"],
        held.len()
    );
    for (h, s) in held.iter().zip(sent).skip(first) {
        assert_eq!(
            h["command"].as_u64(),
            Some(s.command as u64),
            "seq {}",
            s.seq
        );
        assert_eq!(h["x"].as_i64(), Some(i64::from(s.x)), "seq {}", s.seq);
        assert_eq!(h["y"].as_i64(), Some(i64::from(s.y)), "seq {}", s.seq);
    }
}

/// The mock flags that put a vehicle where `mission` takes off, with limits its airframe
/// flies within (the paper's 70 m turns at 200 and 300 km/h need 77° and 84° of bank).
fn at_takeoff(mission: &[MISSION_ITEM_INT_DATA]) -> Vec<String> {
    let home = &mission[0];
    vec![
        format!(
            "--home={:.7},{:.7},{}",
            f64::from(home.x) / 1e7,
            f64::from(home.y) / 1e7,
            home.z
        ),
        "--param".into(),
        "AIRSPEED_MAX=92".into(),
        "--param".into(),
        "ROLL_LIMIT_DEG=85".into(),
        "--param".into(),
        "FW_AIRSPD_MAX=92".into(),
        "--param".into(),
        "FW_R_LIM=85".into(),
    ]
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn a_fleet_uploads_at_once_verifies_and_keeps_missions_apart() {
    // The paper plan: four of its sorties to four vehicles at their bases, both link layouts.
    let (dir, sorties) = planned("paper.toml");
    let d = dir.path().join("plan");
    let layouts = [(11, true), (12, false), (13, true), (14, false)];
    let mut mocks = Vec::new();
    let mut fleet = Vec::new();
    for ((sysid, listens), (id, items)) in layouts.iter().zip(&sorties) {
        let (mock, url) = Mock::start(*sysid, *listens, &strs(&at_takeoff(items)));
        mocks.push((mock, items.clone()));
        fleet.push((id.clone(), url, *sysid));
    }
    let entries: Vec<(&str, &str, u8)> = fleet
        .iter()
        .map(|(id, url, sysid)| (id.as_str(), url.as_str(), *sysid))
        .collect();
    let fleet_file = write_fleet(dir.path(), &entries);
    let run = sortie(
        &[
            "upload",
            d.to_str().unwrap(),
            "--fleet",
            fleet_file.to_str().unwrap(),
            "--verify",
        ],
        LIMIT,
    );
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    for (id, _, _) in &fleet {
        let row = run
            .stdout
            .lines()
            .find(|l| l.starts_with(id.as_str()))
            .expect("table row");
        assert!(row.contains("verified") && row.contains("pass"), "{row}");
    }
    // The plan's fifth sortie has no vehicle: named, not sent.
    assert!(
        run.stderr.contains(&format!(
            "sortie `{}` of the plan has no vehicle",
            sorties[4].0
        )),
        "{}",
        run.stderr
    );
    for (mock, items) in mocks {
        let dump = mock.finish();
        assert_eq!(dump["uploads_completed"], 1);
        assert_holds(&dump, &items);
    }

    // Read one back into a file and clear it.
    let (mock, url) = Mock::start(21, true, &[]);
    let items = mission(12, 5);
    write_mission(dir.path(), "solo", &items);
    let run = upload_one(dir.path(), "solo", &url, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let back = dir.path().join("back.waypoints");
    let run = sortie(
        &[
            "download",
            "--connect",
            &url,
            "--out",
            back.to_str().unwrap(),
        ],
        LIMIT,
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let got = sortie::formats::wpl::parse(&std::fs::read_to_string(&back).unwrap()).unwrap();
    sortie::link::verify::compare(&items, &got, sortie::link::Autopilot::ArduPilot).unwrap();
    let run = sortie(&["clear", "--connect", &url], LIMIT);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(mock.finish()["mission"].as_array().map(Vec::len), Some(0));
}

#[test]
fn twenty_percent_loss_with_duplicates_and_reordering_still_verifies() {
    // Three sorties of the paper plan: to an ArduPilot that asks with MISSION_REQUEST and sends
    // to us, to one that listens and also asks for the item it wants with each rejection, and
    // to one that answers as PX4 does (spec pace, a strict download, its own rewrites).
    let (dir, mut sorties) = planned("paper.toml");
    let d = dir.path().join("plan");
    sorties.sort_by_key(|(_, items)| items.len());
    let vehicles = [
        (31u8, true, vec!["--old-requests"]),
        (32, false, vec!["--wrong-seq", "rerequest"]),
        (33, true, vec!["--autopilot", "px4"]),
    ];
    let mut mocks = Vec::new();
    let mut entries = Vec::new();
    for ((sysid, listens, own), (id, items)) in vehicles.into_iter().zip(&sorties) {
        let seed = sysid.to_string();
        let mut args = vec![
            "--drop",
            "0.2",
            "--duplicate",
            "0.1",
            "--reorder",
            "0.1",
            "--seed",
            &seed,
        ];
        args.extend(own);
        let place = at_takeoff(items);
        args.extend(strs(&place));
        let (mock, url) = Mock::start(sysid, listens, &args);
        mocks.push((mock, items.clone(), sysid == 33));
        entries.push((id.clone(), url, sysid));
    }
    let e: Vec<(&str, &str, u8)> = entries
        .iter()
        .map(|(a, b, c)| (a.as_str(), b.as_str(), *c))
        .collect();
    let fleet = write_fleet(dir.path(), &e);
    let run = sortie(
        &[
            "upload",
            d.to_str().unwrap(),
            "--fleet",
            fleet.to_str().unwrap(),
            "--verify",
        ],
        LIMIT,
    );
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout.contains("PX4") && run.stdout.contains(" spec "),
        "{}",
        run.stdout
    );
    for (mock, items, px4) in mocks {
        // PX4 keeps no home item: it holds the mission from item 1 on.
        let sent = if px4 { &items[1..] } else { &items[..] };
        assert_holds_from(&mock.finish(), sent, usize::from(!px4));
    }
}

#[test]
fn a_lost_final_ack_is_settled_by_reading_the_mission_back_not_by_uploading_again() {
    // The mock stores the upload but its ACCEPTED never leaves. Uploading again would cost the
    // whole mission (and the same odds of a lost ACK at its end); the upload reads back what
    // the vehicle holds instead, and says so. `--verify` is not asked for: the read-back is
    // what proves the upload.
    let dir = tempfile::tempdir().unwrap();
    let (mock, url) = Mock::start(42, true, &["--drop-accepted", "1"]);
    let items = mission(60, 0);
    write_mission(dir.path(), "V42", &items);
    let run = upload_one(dir.path(), "V42", &url, &[]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout
            .contains("final ACK lost, the read-back shows the vehicle holds the mission"),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("verified"), "{}", run.stdout);
    let dump = mock.finish();
    assert_eq!(dump["uploads_completed"], 1, "uploaded again: {dump}");
    let counts = dump["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e.as_str().is_some_and(|e| e.starts_with("count ")))
        .count();
    assert_eq!(counts, 1, "{:?}", dump["events"]);
    assert_holds(&dump, &items);
}

/// Upload one mission to one mock with `mock_args` and short timeouts; the run must fail.
fn failing_upload(mock_args: &[&str], n: usize) -> (Run, Value) {
    let dir = tempfile::tempdir().unwrap();
    let (mock, url) = Mock::start(41, true, mock_args);
    write_mission(dir.path(), "V41", &mission(n, 0));
    let run = upload_one(
        dir.path(),
        "V41",
        &url,
        &["--timeout-ms", "300", "--retries", "2"],
    );
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stderr.contains("V41:"),
        "the failed vehicle is named: {}",
        run.stderr
    );
    (run, mock.finish())
}

// The give-up bound with --timeout-ms 300 --retries 2: 0.9 s without progress, plus start-up.
const FAIL_BOUND_S: f64 = 0.9 + 3.0;

#[test]
fn hopeless_loss_fails_explicitly_never_a_silent_partial_mission() {
    // 90 % each way: one round trip in a hundred. 80 % is no longer hopeless: a clean-clone
    // run uploaded these 60 items through it in 1.2 s, and a manual run 300 items in 5.8 s.
    let (run, dump) = failing_upload(&["--drop", "0.9", "--seed", "7"], 60);
    assert!(
        run.stderr.contains("gave up") || run.stderr.contains("heartbeat"),
        "{}",
        run.stderr
    );
    assert!(run.stdout.contains("FAILED"));
    // The vehicle holds either its old (empty) mission or, if it took every item and only
    // its ACCEPTED was lost, the whole new one (reported as failed all the same: success
    // needs the ACK). Never a part of it.
    match dump["uploads_completed"].as_u64() {
        Some(0) => assert_eq!(dump["mission"].as_array().map(Vec::len), Some(0)),
        _ => assert_holds(&dump, &mission(60, 0)),
    }
}

#[test]
fn nack_no_space_silence_and_reboot_are_clear_errors_within_the_bound() {
    let (run, _) = failing_upload(&["--nack", "5:3"], 20);
    assert!(
        run.stderr.contains("item 5 of 20") && run.stderr.contains("MAV_MISSION_UNSUPPORTED"),
        "{}",
        run.stderr
    );
    assert!(run.seconds < FAIL_BOUND_S, "{}", run.seconds);

    let (run, _) = failing_upload(&["--max-items", "10"], 20);
    assert!(
        run.stderr.contains("no space for 20 items"),
        "{}",
        run.stderr
    );
    assert!(run.seconds < FAIL_BOUND_S, "{}", run.seconds);

    let (run, dump) = failing_upload(&["--silent-after", "7"], 20);
    assert!(
        run.stderr
            .contains("item 8 of 20 was never requested; nothing heard from the vehicle"),
        "{}",
        run.stderr
    );
    assert!(run.seconds < FAIL_BOUND_S, "{}", run.seconds);
    assert_eq!(dump["uploads_completed"], 0);

    let (run, dump) = failing_upload(&["--reboot-at", "9"], 20);
    assert!(run.stderr.contains("was never requested"), "{}", run.stderr);
    assert!(run.seconds < FAIL_BOUND_S, "{}", run.seconds);
    assert_eq!(dump["uploads_completed"], 0);
}

#[test]
fn a_reboot_mid_upload_is_recognised_and_the_upload_restarted() {
    let dir = tempfile::tempdir().unwrap();
    // Silent for 1.5 s at item 25, then back with its state (and MAVLink sequence numbers)
    // lost and NO_SPACE for a second, as ArduPilot after a reboot; the default timeouts
    // (1.5 s x 6 without progress) outlast that.
    let (mock, url) = Mock::start(46, true, &["--reboot-at", "25"]);
    let items = mission(60, 4);
    write_mission(dir.path(), "R", &items);
    let run = upload_one(dir.path(), "R", &url, &["--verify"]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout
            .contains("vehicle rebooted at item 25; upload restarted"),
        "{}",
        run.stdout
    );
    let dump = mock.finish();
    assert_eq!(dump["reboots"], 1, "{dump}");
    assert_eq!(dump["uploads_completed"], 1, "{dump}");
    assert_holds(&dump, &items);
}

#[test]
fn a_vehicle_busy_after_boot_gets_the_mission_on_the_retry() {
    let dir = tempfile::tempdir().unwrap();
    // Answers NO_SPACE for 2 s after start, longer than ArduPilot does just after boot (about a
    // second), so that the upload, after waiting up to a second for a heartbeat and probing the
    // vehicle, still meets the busy vehicle; the count goes again after the spec's 1.5 s.
    let (mock, url) = Mock::start(45, true, &["--boot-busy-ms", "2000"]);
    let items = mission(30, 0);
    write_mission(dir.path(), "Z", &items);
    let run = upload_one(dir.path(), "Z", &url, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let dump = mock.finish();
    let refused = dump["events"].as_array().is_some_and(|e| {
        e.iter()
            .any(|x| x.as_str().is_some_and(|s| s.contains("storage not ready")))
    });
    assert!(refused, "the upload never met the busy vehicle: {dump}");
    assert_holds(&dump, &items);
}

#[test]
fn a_miswired_fleet_names_the_system_it_heard() {
    let dir = tempfile::tempdir().unwrap();
    let (mock, url) = Mock::start(43, true, &[]);
    write_mission(dir.path(), "W", &mission(5, 0));
    let fleet = write_fleet(dir.path(), &[("W", &url, 44)]);
    let file = dir.path().join("W.waypoints");
    let run = sortie(
        &[
            "upload",
            file.to_str().unwrap(),
            "--fleet",
            fleet.to_str().unwrap(),
            "--no-checks",
            "--heartbeat-s",
            "2.5",
        ],
        LIMIT,
    );
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(
        run.stderr.contains("no heartbeat from system 44") && run.stderr.contains("heard [43]"),
        "{}",
        run.stderr
    );
    assert_eq!(mock.finish()["uploads_completed"], 0);
}

#[test]
fn signed_uploads_pass_and_unsigned_or_wrong_key_ones_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("key.hex");
    let wrong = dir.path().join("wrong.hex");
    std::fs::write(&key, "0123456789abcdef".repeat(4)).unwrap();
    std::fs::write(&wrong, "fedcba9876543210".repeat(4)).unwrap();
    let items = mission(15, 2);
    write_mission(dir.path(), "S", &items);
    let k = key.to_str().unwrap();
    let quick = [
        "--timeout-ms",
        "300",
        "--retries",
        "2",
        "--heartbeat-s",
        "3",
    ];

    let (mock, url) = Mock::start(51, true, &["--signing-key", k]);
    let run = upload_one(
        dir.path(),
        "S",
        &url,
        &[&["--verify", "--signing-key", k], &quick[..]].concat(),
    );
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert_holds(&mock.finish(), &items);

    let (mock, url) = Mock::start(52, true, &["--signing-key", k]);
    let run = upload_one(dir.path(), "S", &url, &quick);
    assert_eq!(run.code, 1, "{}", run.stderr);
    let dump = mock.finish();
    assert_eq!(dump["uploads_completed"], 0);
    assert!(
        dump["rejected_unsigned"].as_u64().unwrap_or(0) > 0,
        "{dump}"
    );

    let (mock, url) = Mock::start(53, true, &["--signing-key", k]);
    let wrong_key = ["--signing-key", wrong.to_str().unwrap()];
    let run = upload_one(
        dir.path(),
        "S",
        &url,
        &[&wrong_key[..], &quick[..]].concat(),
    );
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(run.stderr.contains("signing is on"), "{}", run.stderr);
    let dump = mock.finish();
    assert_eq!(dump["uploads_completed"], 0);
    assert!(
        dump["rejected_bad_signature"].as_u64().unwrap_or(0) > 0,
        "{dump}"
    );
}

#[test]
fn bad_input_exits_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let run = sortie(&["upload", d, "--fleet", "/nonexistent/fleet.toml"], LIMIT);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr.contains("/nonexistent/fleet.toml"),
        "{}",
        run.stderr
    );

    // No plan.json: upload sends the sorties of a plan, nothing else.
    let fleet = write_fleet(dir.path(), &[("NOPE", "udpin:127.0.0.1:9", 3)]);
    let run = sortie(&["upload", d, "--fleet", fleet.to_str().unwrap()], LIMIT);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("no plan.json"), "{}", run.stderr);

    // A plan, and a fleet id it does not list.
    let (planned_dir, sorties) = planned("paper.toml");
    let p = planned_dir.path().join("plan");
    let pd = p.to_str().unwrap();
    let run = sortie(&["upload", pd, "--fleet", fleet.to_str().unwrap()], LIMIT);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr.contains("has no sortie `NOPE`") && run.stderr.contains(&sorties[0].0),
        "{}",
        run.stderr
    );

    // A sortie of the plan whose mission file is gone.
    let id = &sorties[0].0;
    std::fs::remove_file(p.join(format!("{id}.waypoints"))).unwrap();
    let one = write_fleet(dir.path(), &[(id, "udpin:127.0.0.1:9", 3)]);
    let run = sortie(&["upload", pd, "--fleet", one.to_str().unwrap()], LIMIT);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr.contains(&format!("{id}.waypoints")),
        "{}",
        run.stderr
    );

    // A malformed lone mission, named with its line.
    let bad = dir.path().join("bad.waypoints");
    std::fs::write(&bad, "QGC WPL 110\n0 0 0 16 0 0 0 0 1 2\n").unwrap();
    let lone = [
        "upload",
        bad.to_str().unwrap(),
        "--vehicle",
        "A=udpin:127.0.0.1:9",
        "--no-checks",
    ];
    let run = sortie(&lone, LIMIT);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr.contains("bad.waypoints: line 2"),
        "{}",
        run.stderr
    );

    write_mission(dir.path(), "good", &mission(5, 0));
    let good = dir.path().join("good.waypoints");
    let key = dir.path().join("key");
    std::fs::write(&key, "12ab").unwrap();
    let run = sortie(
        &[
            "upload",
            good.to_str().unwrap(),
            "--vehicle",
            "A=udpin:127.0.0.1:9",
            "--no-checks",
            "--signing-key",
            key.to_str().unwrap(),
        ],
        LIMIT,
    );
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("64 hex digits"), "{}", run.stderr);

    std::fs::write(&fleet, "[[vehicle]]\nid = \"A\"\n").unwrap();
    let run = sortie(&["upload", pd, "--fleet", fleet.to_str().unwrap()], LIMIT);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("fleet.toml"), "{}", run.stderr);
}

#[test]
fn a_flying_mock_reaches_every_item_of_the_uploaded_mission() {
    let dir = tempfile::tempdir().unwrap();
    let (mock, url) = Mock::start(
        61,
        true,
        &["--fly", "--fly-on-upload", "--time-scale", "100"],
    );
    let (lat0, lon0) = (-353_632_620, 1_491_652_370);
    // A box of 450 m legs, wide enough for the 80 m turn radius.
    let corners = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (0, 0)];
    let mut items = mission(2, 0);
    for (k, (dn, de)) in corners.iter().enumerate() {
        items.push(MISSION_ITEM_INT_DATA {
            seq: (k + 2) as u16,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            x: lat0 + dn * 40_000,
            y: lon0 + de * 50_000,
            z: 100.0,
            autocontinue: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            ..Default::default()
        });
    }
    write_mission(dir.path(), "F", &items);
    let run = upload_one(dir.path(), "F", &url, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    // The flight takes a few simulated minutes: about two wall seconds at 100×.
    std::thread::sleep(Duration::from_secs(6));
    let dump = mock.finish();
    let flight = &dump["flight"];
    let reached: Vec<u64> = flight["reached"]
        .as_array()
        .expect("reached")
        .iter()
        .filter_map(Value::as_u64)
        .collect();
    let nav: Vec<u64> = flight["nav_items"]
        .as_array()
        .expect("nav items")
        .iter()
        .filter_map(Value::as_u64)
        .collect();
    assert_eq!(nav, (1..8).collect::<Vec<u64>>(), "{flight}");
    assert_eq!(reached, nav, "{flight}");
}

/// The README's flow on the paper plan: `sitl up --plan DIR --fleet F --detach` places each
/// simulated vehicle at its sortie's base with the limits its airframe needs, `upload DIR
/// --fleet F --verify` checks and flies every mission onto them, `sitl down` stops them.
#[test]
fn the_paper_plan_flies_onto_simulated_vehicles_at_their_bases() {
    setup();
    let (dir, sorties) = planned("paper.toml");
    let d = dir.path().join("plan");
    let mut entries = Vec::new();
    for (k, (id, _)) in sorties.iter().take(4).enumerate() {
        let port = free_port();
        let url = if k % 2 == 0 {
            format!("udpin:127.0.0.1:{port}")
        } else {
            format!("udpout:127.0.0.1:{port}")
        };
        entries.push((id.clone(), url, 71 + k as u8));
    }
    let e: Vec<(&str, &str, u8)> = entries
        .iter()
        .map(|(a, b, c)| (a.as_str(), b.as_str(), *c))
        .collect();
    let fleet = write_fleet(dir.path(), &e);
    let f = fleet.to_str().unwrap();
    let sitl = root().join("sitl");
    let up = sortie(
        &[
            "sitl",
            "up",
            "--plan",
            d.to_str().unwrap(),
            "--fleet",
            f,
            "--detach",
            "--sitl-dir",
            sitl.to_str().unwrap(),
        ],
        Duration::from_secs(120),
    );
    assert_eq!(up.code, 0, "{}\n{}", up.stdout, up.stderr);
    assert!(
        up.stdout.contains("4 simulated vehicles ready"),
        "{}",
        up.stdout
    );
    let run = sortie(
        &["upload", d.to_str().unwrap(), "--fleet", f, "--verify"],
        LIMIT,
    );
    // The launcher killed outright (its SIGTERM handler never runs): `sitl down` still stops
    // its mocks, which would otherwise go on answering on the fleet's ports.
    // `sitl up` keeps its pids beside the log it names.
    let log = up
        .stdout
        .split("(log ")
        .nth(1)
        .and_then(|rest| rest.split(')').next())
        .expect("sitl up names its log");
    let pid_file = std::path::Path::new(log).with_extension("pid");
    let pids = std::fs::read_to_string(&pid_file).expect("sitl up's pid file");
    let launcher = pids.lines().next().unwrap_or_default();
    let killed = std::process::Command::new("kill")
        .args(["-KILL", launcher])
        .status()
        .unwrap();
    assert!(killed.success(), "no launcher {launcher}");
    std::thread::sleep(Duration::from_millis(300));
    let down = sortie(&["sitl", "down", "--fleet", f], LIMIT);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert_eq!(run.stdout.matches("verified").count(), 4, "{}", run.stdout);
    // ArduPilot flies its own loiter radius: the relays' loiters are noted, not failed.
    assert!(
        run.stdout.contains("NAV_LOITER_TIME param3"),
        "{}",
        run.stdout
    );
    assert_eq!(down.code, 0, "{}", down.stderr);
    // Stopped: nothing answers any more.
    let again = sortie(
        &[
            "upload",
            d.to_str().unwrap(),
            "--fleet",
            f,
            "--heartbeat-s",
            "1.5",
        ],
        LIMIT,
    );
    assert_eq!(again.code, 1, "{}", again.stdout);
}

/// The paper plan's shortest sortie, its directory and a mock placed by `place` (flags).
fn one_planned_vehicle(
    sysid: u8,
    place: impl Fn(&[MISSION_ITEM_INT_DATA]) -> Vec<String>,
) -> (
    tempfile::TempDir,
    String,
    Vec<MISSION_ITEM_INT_DATA>,
    Mock,
    PathBuf,
) {
    let (dir, mut sorties) = planned("paper.toml");
    sorties.sort_by_key(|(_, items)| items.len());
    let (id, items) = sorties.swap_remove(0);
    let (mock, url) = Mock::start(sysid, true, &strs(&place(&items)));
    let fleet = write_fleet(dir.path(), &[(&id, &url, sysid)]);
    (dir, id, items, mock, fleet)
}

fn upload_plan(dir: &tempfile::TempDir, fleet: &Path, extra: &[&str]) -> Run {
    let d = dir.path().join("plan");
    let mut args = vec![
        "upload",
        d.to_str().unwrap(),
        "--fleet",
        fleet.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    sortie(&args, LIMIT)
}

#[test]
fn an_edited_mission_that_fails_its_checks_is_not_sent_unless_the_operator_insists() {
    let (dir, id, items, mock, fleet) = one_planned_vehicle(91, at_takeoff);
    // One waypoint dragged 1 700 km away in a ground station.
    let mut edited = items.clone();
    let k = edited
        .iter()
        .position(|i| i.command == MavCmd::MAV_CMD_NAV_WAYPOINT && i.seq > 2)
        .unwrap();
    edited[k].x = -200_000_000;
    edited[k].y = 1_400_000_000;
    write_mission(&dir.path().join("plan"), &id, &edited);
    let run = upload_plan(&dir, &fleet, &[]);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stderr
            .contains("fail their pre-takeoff checks; nothing was sent")
            && run.stderr.contains("needs"),
        "{}",
        run.stderr
    );
    // --no-checks sends it, loudly, and the table says so.
    let run = upload_plan(&dir, &fleet, &["--no-checks"]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stderr
            .contains("--no-checks: sending missions that fail"),
        "{}",
        run.stderr
    );
    let row = run
        .stdout
        .lines()
        .find(|l| l.starts_with(id.as_str()))
        .unwrap();
    assert!(row.contains("FAILED") && row.contains("uploaded"), "{row}");
    let dump = mock.finish();
    assert_eq!(
        dump["uploads_completed"], 1,
        "only the insisted upload went"
    );
    assert_holds(&dump, &edited);
}

#[test]
fn a_vehicle_away_from_its_base_is_refused_and_one_at_it_is_not() {
    // 2 km north of the take-off.
    let (dir, id, _, mock, fleet) = one_planned_vehicle(92, |items| {
        let mut moved = items.to_vec();
        moved[0].x += 179_900; // 0.01799° of latitude: 2.0 km
        at_takeoff(&moved)
    });
    let run = upload_plan(&dir, &fleet, &[]);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout.contains("pre-takeoff check failed")
            && run.stdout.contains("from the mission's take-off")
            && run.stdout.contains("(tolerance 500 m)"),
        "{}",
        run.stdout
    );
    assert_eq!(mock.finish()["uploads_completed"], 0);
    // At the base: sent and verified.
    let (dir, _, _, mock, fleet) = one_planned_vehicle(93, at_takeoff);
    let run = upload_plan(&dir, &fleet, &["--verify"]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout.contains(&id) && run.stdout.contains("verified"),
        "{}",
        run.stdout
    );
    assert_eq!(mock.finish()["uploads_completed"], 1);
}

#[test]
fn a_vehicle_that_cannot_fly_the_missions_speed_or_turns_is_refused_naming_its_parameters() {
    // ArduPlane's own defaults: AIRSPEED_MAX 22 m/s, ROLL_LIMIT_DEG 45°.
    let (dir, _, _, mock, fleet) =
        one_planned_vehicle(94, |items| at_takeoff(items).into_iter().take(1).collect());
    let run = upload_plan(&dir, &fleet, &[]);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout
            .contains("above the vehicle's AIRSPEED_MAX = 22.0 m/s")
            && run
                .stdout
                .contains("above the vehicle's ROLL_LIMIT_DEG = 45°"),
        "{}",
        run.stdout
    );
    assert_eq!(mock.finish()["uploads_completed"], 0);
}

#[test]
fn only_the_plans_sorties_are_sent_and_a_read_back_mission_validates() {
    let (dir, id, items, mock, fleet) = one_planned_vehicle(95, at_takeoff);
    let d = dir.path().join("plan");
    // A stray mission in the directory: a fleet entry for it is refused, exit 2.
    write_mission(&d, "STRAY", &items);
    let stray_fleet = dir.path().join("stray-fleet.toml");
    std::fs::write(
        &stray_fleet,
        "[[vehicle]]\nid = \"STRAY\"\nconnect = \"udpin:127.0.0.1:9\"\nsysid = 9\n",
    )
    .unwrap();
    let run = upload_plan(&dir, &stray_fleet, &[]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr.contains("has no sortie `STRAY`"),
        "{}",
        run.stderr
    );
    // The plan's own sortie goes; read back from the vehicle, it validates as planned.
    let run = upload_plan(&dir, &fleet, &[]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    let url = std::fs::read_to_string(&fleet).unwrap();
    let url = url.split('"').nth(3).unwrap().to_owned();
    let back = dir.path().join("back.waypoints");
    let run = sortie(
        &[
            "download",
            "--connect",
            &url,
            "--out",
            back.to_str().unwrap(),
        ],
        LIMIT,
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let scenario = root().join("missions/paper.toml");
    let airframe = if id.contains("FY-2") { "FY-2" } else { "FY-1" };
    let run = sortie(
        &[
            "validate",
            back.to_str().unwrap(),
            "--scenario",
            scenario.to_str().unwrap(),
            "--airframe",
            airframe,
        ],
        LIMIT,
    );
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    drop(mock);
}

/// The README's commands as written, from the repository: plan the bundled scenario, start the
/// simulated fleet of missions/paper-fleet.toml at its bases, upload and verify, stop it. Only
/// `cargo run --release --` becomes the built binary, and `out/paper` a scratch directory.
#[test]
fn the_readme_fly_commands_work_as_written() {
    setup();
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("paper");
    // The commands' TMPDIR: `sitl up` keeps its state there and `sitl down` must leave it empty.
    let tmp = tempfile::tempdir().unwrap();
    let mut commands: Vec<String> = Vec::new();
    for line in link_common::readme_commands(&readme) {
        // The first upload block (the fly block after it is tests/fly_mock.rs's).
        if commands.len() == 4 {
            break;
        }
        let wanted = ["plan missions/paper.toml", "sitl up", "upload", "sitl down"];
        if wanted.iter().any(|w| line.contains(w)) {
            commands.push(line);
        }
    }
    assert_eq!(
        commands.len(),
        4,
        "the README's plan and fly commands: {commands:?}"
    );
    for command in commands {
        let args = link_common::readme_args(&command, &out);
        let out = Command::new(env!("CARGO_BIN_EXE_sortie"))
            .args(&args)
            .env("TMPDIR", tmp.path())
            .current_dir(root())
            .output()
            .expect("run");
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        if !out.status.success() {
            // Leave no simulated vehicles behind.
            let _ = Command::new(env!("CARGO_BIN_EXE_sortie"))
                .args(["sitl", "down", "--fleet", "missions/paper-fleet.toml"])
                .env("TMPDIR", tmp.path())
                .current_dir(root())
                .output();
            panic!("`{command}` failed:\n{text}");
        }
        if args[0] == "upload" {
            let table = String::from_utf8_lossy(&out.stdout);
            assert_eq!(table.matches("uploaded, verified").count(), 4, "{text}");
        }
    }
    let left: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "sitl up and down left {left:?} in TMPDIR");
}
