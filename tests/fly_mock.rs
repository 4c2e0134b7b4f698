//! End-to-end: `sortie fly` against the Python mock autopilots flying the paper plan over
//! loopback UDP at a high time scale. What is checked comes from the mocks' own records (when
//! each flight started, what it held, what it was asked) and from `--json`'s lines, against
//! the plan: starts on the planned hour within a tolerance of one wall-clock second (so K plan
//! seconds at K times), every item reported in order, a relay held back flagged out of range,
//! a refused arm named with the autopilot's reason while the others fly, nothing armed
//! without --yes, and the summary's flown exposure of each reconnaissance sortie its planned one
//! within what the mission's arcs allow.

mod link_common;

use link_common::{Proc, free_port, planned, root, setup, sortie};
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd};
use serde_json::Value;
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Starts may miss their planned wall-clock instant by this much (read-back, arm and start
/// round trips on a loaded machine); the tolerance in plan time is K times that.
const WALL_TOLERANCE_S: f64 = 1.0;

struct Vehicle {
    id: String,
    proc: Proc,
    dump: PathBuf,
    /// The lossy relay between sortie and the mock, and where it writes its counters.
    relay: Option<(Proc, PathBuf)>,
}

fn haversine_m(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (la, lb) = (a.0.to_radians(), b.0.to_radians());
    let h = ((lb - la) / 2.0).sin().powi(2)
        + la.cos() * lb.cos() * ((b.1 - a.1).to_radians() / 2.0).sin().powi(2);
    2.0 * 6_371_008.8 * h.sqrt().asin()
}

/// A mock for sortie `id` of the plan in `dir`, standing at its home with the airframe's
/// limits, flying at `scale` times; its climb rate puts it at altitude at the plan's climb-out
/// point (the first waypoint). Returns the vehicle and its fleet-file entry.
fn start_vehicle(
    dir: &Path,
    plan: &Value,
    id: &str,
    sysid: u8,
    scale: f64,
    tmp: &Path,
    extra: &[&str],
) -> (Vehicle, String) {
    start_vehicle_via(dir, plan, id, sysid, scale, tmp, extra, None)
}

/// [`start_vehicle`], reached through sitl/lossy_relay.py with `faults` when given.
#[allow(clippy::too_many_arguments)]
fn start_vehicle_via(
    dir: &Path,
    plan: &Value,
    id: &str,
    sysid: u8,
    scale: f64,
    tmp: &Path,
    extra: &[&str],
    faults: Option<&[&str]>,
) -> (Vehicle, String) {
    let s = plan["sorties"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == id)
        .unwrap();
    let af = plan["scenario"]["airframes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == s["airframe_type"])
        .unwrap();
    let v = af["speed"].as_f64().unwrap() / 3.6;
    let text = std::fs::read_to_string(dir.join(format!("{id}.waypoints"))).unwrap();
    let items: Vec<MISSION_ITEM_INT_DATA> = sortie::formats::wpl::parse(&text).unwrap();
    let ll = |i: &MISSION_ITEM_INT_DATA| (f64::from(i.x) / 1e7, f64::from(i.y) / 1e7);
    let home = &items[0];
    let first = items[2..]
        .iter()
        .find(|i| i.command == MavCmd::MAV_CMD_NAV_WAYPOINT)
        .unwrap();
    let alt = f64::from(items[1].z);
    let d = haversine_m(ll(home), ll(first));
    let climb = v * alt / d.hypot(alt);
    // The airframe's limits under the autopilot's own parameter names.
    let px4 = extra.windows(2).any(|w| w == ["--autopilot", "px4"]);
    let [cruise, max, roll] = if px4 {
        ["FW_AIRSPD_TRIM", "FW_AIRSPD_MAX", "FW_R_LIM"]
    } else {
        ["AIRSPEED_CRUISE", "AIRSPEED_MAX", "ROLL_LIMIT_DEG"]
    };
    let port = free_port();
    let dump = tmp.join(format!("{id}.json"));
    let ready = tmp.join(format!("{id}.ready"));
    // With a relay the mock sends to the relay's vehicle end, which passes on to sortie's port.
    let (vehicle_port, relay) = match faults {
        None => (port, None),
        Some(faults) => {
            let vport = free_port();
            let (rready, stats) = (
                tmp.join(format!("{id}.relay.ready")),
                tmp.join(format!("{id}.relay.json")),
            );
            let mut args: Vec<String> = vec![
                root().join("sitl/lossy_relay.py").display().to_string(),
                "--vehicle".into(),
                format!("udpin:127.0.0.1:{vport}"),
                "--gcs".into(),
                format!("udpout:127.0.0.1:{port}"),
                "--ready-file".into(),
                rready.display().to_string(),
                "--stats".into(),
                stats.display().to_string(),
            ];
            args.extend(faults.iter().map(|f| f.to_string()));
            (vport, Some((Proc::start(&args, &rready), stats)))
        }
    };
    let mut args: Vec<OsString> = vec![root().join("sitl/mock_autopilot.py").into()];
    let own = [
        "--sysid".to_owned(),
        sysid.to_string(),
        "--link".into(),
        format!("udpout:127.0.0.1:{vehicle_port}"),
        format!("--home={:.7},{:.7},{}", ll(home).0, ll(home).1, home.z),
        "--fly".into(),
        "--time-scale".into(),
        scale.to_string(),
        "--position-hz".into(),
        "0.05".into(),
        "--max-flight-s".into(),
        "86400".into(),
        "--climb-rate-ms".into(),
        format!("{climb:.2}"),
        "--turn-radius-m".into(),
        af["turn_radius"].as_f64().unwrap().to_string(),
        "--param".into(),
        format!("{cruise}={}", v.ceil()),
        "--param".into(),
        format!("{max}={}", (v * 1.1).ceil()),
        "--param".into(),
        format!("{roll}=85"),
        "--dump".into(),
        dump.display().to_string(),
        "--ready-file".into(),
        ready.display().to_string(),
    ];
    args.extend(own.iter().map(OsString::from));
    args.extend(extra.iter().map(OsString::from));
    let proc = Proc::start(&args, &ready);
    let entry = format!(
        "[[vehicle]]\nid = \"{id}\"\nconnect = \"udpin:127.0.0.1:{port}\"\nsysid = {sysid}\n\n"
    );
    (
        Vehicle {
            id: id.to_owned(),
            proc,
            dump,
            relay,
        },
        entry,
    )
}

fn stop(v: &mut Vehicle) -> Value {
    v.proc.stop();
    serde_json::from_str(&std::fs::read_to_string(&v.dump).expect("dump")).expect("dump json")
}

/// `sortie ARGS` with its output in files (a pipe would fill with the JSON lines and stall it),
/// killed after `limit`: exit code, stdout, stderr.
fn sortie_to_files(args: &[&str], limit: Duration, tmp: &Path) -> (i32, String, String) {
    let (out, err) = (tmp.join("fly.stdout"), tmp.join("fly.stderr"));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(args)
        .stdin(std::process::Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .expect("run sortie");
    let t0 = std::time::Instant::now();
    let code = loop {
        if let Ok(Some(status)) = child.try_wait() {
            break status.code().unwrap_or(-1);
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "sortie {args:?} ran longer than {limit:?}: {}",
                std::fs::read_to_string(&err).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();
    (code, read(&out), read(&err))
}

/// `sortie fly DIR --fleet F --time-scale K --start-at START --yes --json`, then `extra`.
fn fly_args<'a>(
    d: &'a str,
    f: &'a str,
    scale: &'a str,
    start_at: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut args = vec![
        "fly",
        d,
        "--fleet",
        f,
        "--time-scale",
        scale,
        "--start-at",
        start_at,
        "--yes",
        "--json",
    ];
    args.extend_from_slice(extra);
    args
}

fn plan_json(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap()
}

fn json_lines(stdout: &str) -> Vec<Value> {
    stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not a JSON line ({e}): {l}")))
        .collect()
}

/// Plan hour 0 in Unix seconds, from the lines' own clock.
fn plan_start(lines: &[Value], scale: f64) -> f64 {
    let l = &lines[0];
    l["unix"].as_f64().unwrap() - l["t_h"].as_f64().unwrap() * 3600.0 / scale
}

#[test]
fn the_paper_plan_flies_on_time_and_a_late_relay_is_flagged() {
    setup();
    const K: f64 = 800.0;
    let (tmp, _) = planned("paper.toml");
    let dir = tmp.path().join("plan");
    let plan = plan_json(&dir);
    let ids = [
        "P01-FY-1-2-S2",
        "P06-FY-2-1-R1",
        "P01-FY-1-1-S1",
        "P01-FY-2-1-R1",
    ];
    let mut fleet = String::new();
    let mut vehicles = Vec::new();
    for (i, id) in ids.iter().enumerate() {
        let (v, entry) = start_vehicle(&dir, &plan, id, 21 + i as u8, K, tmp.path(), &[]);
        fleet.push_str(&entry);
        vehicles.push(v);
    }
    let fleet_path = tmp.path().join("fleet.toml");
    std::fs::write(&fleet_path, &fleet).unwrap();
    let (d, f) = (dir.to_str().unwrap(), fleet_path.to_str().unwrap());
    let up = sortie(
        &["upload", d, "--fleet", f, "--verify"],
        Duration::from_secs(60),
    );
    assert_eq!(up.code, 0, "{}{}", up.stdout, up.stderr);

    // The relay of P01-FY-1-1-S1 held back 90 plan minutes: its cover starts at 5.01 h and it
    // takes off at 5.84 h, standing at its base while S1 is far out.
    const LATE: &str = "P01-FY-2-1-R1";
    let (code, stdout, stderr) = sortie_to_files(
        &fly_args(d, f, "800", "now+4", &["--delay", "P01-FY-2-1-R1=90"]),
        Duration::from_secs(240),
        tmp.path(),
    );
    assert_eq!(code, 0, "{stderr}");
    let lines = json_lines(&stdout);
    let start = plan_start(&lines, K);
    let dumps: BTreeMap<String, Value> = vehicles
        .iter_mut()
        .map(|v| (v.id.clone(), stop(v)))
        .collect();

    for id in ids {
        let s = plan["sorties"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == id)
            .unwrap();
        let delay_h = if id == LATE { 1.5 } else { 0.0 };
        let planned_unix = start + (s["takeoff_h"].as_f64().unwrap() + delay_h) * 3600.0 / K;
        let started = dumps[id]["flight_starts_unix"].as_array().unwrap();
        assert_eq!(started.len(), 1, "{id}: {started:?}");
        let off = started[0].as_f64().unwrap() - planned_unix;
        assert!(
            off.abs() <= WALL_TOLERANCE_S,
            "{id} started {:.1} plan minutes off its take-off (tolerance {:.1})",
            off * K / 60.0,
            WALL_TOLERANCE_S * K / 60.0
        );
        // Every item, in order, as the watch saw them started: what the vehicle flew.
        let seen: Vec<u64> = lines
            .iter()
            .filter(|l| l["vehicle"] == id)
            .flat_map(|l| {
                l["started"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap())
            })
            .collect();
        let n = dumps[id]["mission"].as_array().unwrap().len() as u64;
        assert_eq!(seen, (1..n).collect::<Vec<_>>(), "{id}");
        let flight = &dumps[id]["flight"];
        assert_eq!(flight["finished"], true, "{id}: {flight}");
        // The mock coalesced MISSION_ITEM_REACHED, as ArduPlane does: the watch did not rely on it.
        let reported = flight["reported_reached"].as_array().unwrap().len();
        let reached = flight["reached"].as_array().unwrap().len();
        assert!(reported < reached, "{id}: {reported} of {reached} reported");
        assert!(dir.join("flown").join(format!("{id}.csv")).is_file());
    }

    exposure_as_planned(&dir, &plan, &ids);

    let alerts = |id: &str, what: &str| -> Vec<f64> {
        lines
            .iter()
            .filter(|l| {
                l["vehicle"] == id
                    && l["alerts"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .any(|a| a.as_str().unwrap().starts_with(what))
            })
            .map(|l| l["t_h"].as_f64().unwrap())
            .collect()
    };
    let late = alerts(LATE, "relay out of range");
    assert!(
        late.iter().any(|t| (5.01..5.8).contains(t)),
        "the late relay was never flagged while it stood at its base: {late:?}"
    );
    let on_time = alerts("P06-FY-2-1-R1", "relay out of range");
    assert!(
        on_time.is_empty(),
        "the relay on time was flagged at {on_time:?}"
    );
}

/// The summary's flown exposure (time inside radar range) of each reconnaissance sortie is its
/// planned one, within what the mission's geometry allows: the mock flies the mission at the
/// planned speed v, and the plan measures `path_km`, while the mission flies Dubins arcs of the
/// turn radius R through its points (plan.json's `flown.length_km` is longer by ΔL). So the
/// flown time inside may differ by that extra length, ΔL / v, plus, at each crossing of a disc's
/// edge, a shift of the crossing point by up to 2R along the track (the arcs stand up to R to
/// either side of the planned line): 2R / v per crossing. Sampling adds nothing measurable: the
/// positions are exact points of the flight, joined by straight lines, and the legs are straight
/// where they cross an edge. Relays carry no exposure requirement; theirs is printed.
fn exposure_as_planned(dir: &Path, plan: &Value, ids: &[&str]) {
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("flown/summary.json")).unwrap())
            .unwrap();
    let radars: Vec<(f64, f64, f64)> = plan["scenario"]["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| {
            let r = &g["radar"];
            let at = |i: usize| r["position"][i].as_f64().unwrap();
            (at(0), at(1), r["radius"].as_f64().unwrap())
        })
        .collect();
    let mut recon = 0;
    for id in ids {
        let row = summary
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["vehicle"] == *id)
            .unwrap();
        let planned = row["exposure_h"]["planned"].as_f64().unwrap();
        let flown = row["exposure_h"]["flown"]
            .as_f64()
            .unwrap_or_else(|| panic!("{id}: no flown exposure: {row}"));
        if row["role"] != "recon" {
            eprintln!(
                "{id} (relay): exposure planned {:.1} min, flown {:.1} min",
                planned * 60.0,
                flown * 60.0
            );
            continue;
        }
        recon += 1;
        let s = plan["sorties"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == *id)
            .unwrap();
        let af = plan["scenario"]["airframes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["name"] == s["airframe_type"])
            .unwrap();
        let v_kmh = af["speed"].as_f64().unwrap();
        let r_km = af["turn_radius"].as_f64().unwrap() / 1000.0;
        let extra_km = s["flown"]["length_km"].as_f64().unwrap() - s["length_km"].as_f64().unwrap();
        let path: Vec<(f64, f64)> = s["path_km"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect();
        let crossings: usize = path
            .windows(2)
            .map(|w| {
                radars
                    .iter()
                    .map(|&r| edge_crossings(w[0], w[1], r))
                    .sum::<usize>()
            })
            .sum();
        let tolerance_h = (extra_km.max(0.0) + crossings as f64 * 2.0 * r_km) / v_kmh;
        eprintln!(
            "{id}: exposure planned {:.2} min, flown {:.2} min, tolerance {:.2} min \
             (ΔL {extra_km:.2} km, {crossings} edge crossings)",
            planned * 60.0,
            flown * 60.0,
            tolerance_h * 60.0
        );
        assert!(planned > 0.0, "{id} is planned inside radar range");
        assert!(
            (flown - planned).abs() <= tolerance_h,
            "{id}: flown exposure {:.2} min against {:.2} min planned (tolerance {:.2} min)",
            flown * 60.0,
            planned * 60.0,
            tolerance_h * 60.0
        );
    }
    assert!(recon > 0, "the fleet flies reconnaissance sorties");
}

/// How often segment a→b crosses the edge of the disc (x, y, r): the roots of |a + t(b − a) −
/// c| = r within the segment.
fn edge_crossings(a: (f64, f64), b: (f64, f64), (x, y, r): (f64, f64, f64)) -> usize {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (fx, fy) = (a.0 - x, a.1 - y);
    let qa = dx * dx + dy * dy;
    let qb = 2.0 * (fx * dx + fy * dy);
    let qc = fx * fx + fy * fy - r * r;
    let disc = qb * qb - 4.0 * qa * qc;
    if qa == 0.0 || disc <= 0.0 {
        return 0;
    }
    [-1.0, 1.0]
        .iter()
        .filter(|sgn| (0.0..=1.0).contains(&((-qb + *sgn * disc.sqrt()) / (2.0 * qa))))
        .count()
}

#[test]
fn a_refused_arm_is_named_and_the_others_fly_and_nothing_arms_without_yes() {
    setup();
    const K: f64 = 2000.0;
    let (tmp, _) = planned("paper.toml");
    let dir = tmp.path().join("plan");
    let plan = plan_json(&dir);
    let (mut s2, e1) = start_vehicle(&dir, &plan, "P01-FY-1-2-S2", 31, K, tmp.path(), &[]);
    let (mut r1, e2) = start_vehicle(
        &dir,
        &plan,
        "P06-FY-2-1-R1",
        32,
        K,
        tmp.path(),
        &["--refuse-arm", "Throttle below failsafe"],
    );
    let fleet_path = tmp.path().join("fleet.toml");
    std::fs::write(&fleet_path, format!("{e1}{e2}")).unwrap();
    let (d, f) = (dir.to_str().unwrap(), fleet_path.to_str().unwrap());
    let up = sortie(
        &["upload", d, "--fleet", f, "--verify"],
        Duration::from_secs(60),
    );
    assert_eq!(up.code, 0, "{}{}", up.stdout, up.stderr);

    // Without --yes, and no terminal to ask on: nothing is armed.
    let no = sortie(
        &["fly", d, "--fleet", f, "--time-scale", "2000"],
        Duration::from_secs(30),
    );
    assert_eq!(no.code, 2, "{}", no.stderr);
    assert!(no.stderr.contains("nothing was armed"), "{}", no.stderr);
    for v in [&s2, &r1] {
        v.proc.signal("USR1");
    }
    std::thread::sleep(Duration::from_millis(500));
    for v in [&s2, &r1] {
        let dump: Value = serde_json::from_str(&std::fs::read_to_string(&v.dump).unwrap()).unwrap();
        assert_eq!(dump["arm_requests"], 0, "{}", v.id);
    }

    let (code, stdout, stderr) = sortie_to_files(
        &fly_args(d, f, "2000", "now+3", &[]),
        Duration::from_secs(120),
        tmp.path(),
    );
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("P06-FY-2-1-R1") && stderr.contains("PreArm: Throttle below failsafe"),
        "{stderr}"
    );
    let lines = json_lines(&stdout);
    let refused = lines
        .iter()
        .find(|l| l["vehicle"] == "P06-FY-2-1-R1" && l["phase"] == "REFUSED")
        .expect("a REFUSED line");
    assert!(
        refused["reason"]
            .as_str()
            .unwrap()
            .contains("PreArm: Throttle below failsafe")
    );
    let s2_dump = stop(&mut s2);
    let r1_dump = stop(&mut r1);
    assert_eq!(s2_dump["flight"]["finished"], true, "{}", s2_dump["flight"]);
    assert_eq!(r1_dump["armed"], false);
    assert!(r1_dump["arm_requests"].as_u64().unwrap() >= 1);
    assert!(r1_dump["flight_starts_unix"].as_array().unwrap().is_empty());
}

/// Through a relay losing 30 % of the packets each way, and with each vehicle keeping back its
/// first COMMAND_ACK to the arm and to the start (as if lost: the command done, the answer
/// never home), every vehicle is armed and started once: sortie resends each command with the
/// confirmation counted up, and a MISSION_START repeated to a plane already in AUTO leaves its
/// mission running, as ArduPlane's Plane::set_mode does, instead of starting it again.
#[test]
fn commands_resent_over_a_lossy_link_start_each_vehicle_once() {
    setup();
    const K: f64 = 2500.0;
    let (tmp, _) = planned("paper.toml");
    let dir = tmp.path().join("plan");
    let plan = plan_json(&dir);
    let ids = ["P01-FY-1-2-S2", "P06-FY-2-1-R1"];
    let loss = ["--drop", "0.3", "--seed", "23"];
    let lose = [
        "--lose-ack",
        "component_arm_disarm",
        "--lose-ack",
        "mission_start",
    ];
    let mut fleet = String::new();
    let mut vehicles = Vec::new();
    for (i, id) in ids.iter().enumerate() {
        let (v, entry) = start_vehicle_via(
            &dir,
            &plan,
            id,
            51 + i as u8,
            K,
            tmp.path(),
            &lose,
            Some(&loss),
        );
        fleet.push_str(&entry);
        vehicles.push(v);
    }
    let fleet_path = tmp.path().join("fleet.toml");
    std::fs::write(&fleet_path, &fleet).unwrap();
    let (d, f) = (dir.to_str().unwrap(), fleet_path.to_str().unwrap());
    // Short timeouts and more retries: a request and its answer both pass with probability
    // 0.49, so 21 tries all fail once in 1.4 million. With 10 (once in 1600 per request, and the
    // uploads, read-backs and checks make hundreds) one run in 25 did not land a vehicle; which
    // step gave up was not seen.
    let timing = ["--timeout-ms", "300", "--retries", "20"];
    let mut args = vec!["upload", d, "--fleet", f, "--verify"];
    args.extend(timing);
    let up = sortie(&args, Duration::from_secs(60));
    assert_eq!(up.code, 0, "{}{}", up.stdout, up.stderr);
    let scale = K.to_string();
    let args = fly_args(d, f, &scale, "now+5", &timing);
    let (code, _, stderr) = sortie_to_files(&args, Duration::from_secs(90), tmp.path());
    assert_eq!(code, 0, "{stderr}");
    const ARM: u64 = 400;
    const START: u64 = 300;
    for v in &mut vehicles {
        let dump = stop(v);
        let id = &v.id;
        let (mut relay, stats) = v.relay.take().unwrap();
        relay.stop();
        let stats: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        for way in ["in", "out"] {
            assert!(
                stats[way]["dropped"].as_u64().unwrap() > 0,
                "{id}: the relay lost nothing {way}: {stats}"
            );
        }
        let starts = dump["flight_starts_unix"].as_array().unwrap();
        assert_eq!(starts.len(), 1, "{id} started {} times", starts.len());
        assert_eq!(dump["flight"]["finished"], true, "{id}: {}", dump["flight"]);
        let commands = dump["commands"].as_array().unwrap();
        for (cmd, name) in [(ARM, "arm"), (START, "mission start")] {
            let got: Vec<&Value> = commands.iter().filter(|c| c["command"] == cmd).collect();
            let conf: Vec<u64> = got
                .iter()
                .map(|c| c["confirmation"].as_u64().unwrap())
                .collect();
            // The first one taken had its ACK kept back: sortie sent it again, counting up.
            assert!(got.len() >= 2, "{id}: {name} taken {} times", got.len());
            assert!(
                conf.windows(2).all(|w| w[0] < w[1]),
                "{id}: {name} confirmations {conf:?}"
            );
            assert_eq!(got[0]["ack_lost"], true, "{id}: {got:?}");
            assert!(
                got.iter()
                    .all(|c| c["result"] == 0 && c["param1"].as_f64() == got[0]["param1"].as_f64()),
                "{id}: every {name} accepted: {got:?}"
            );
            eprintln!("{id}: {name} taken with confirmations {conf:?}");
        }
    }
}

/// A sortie flown on a mock answering as PX4 does (Commander's arm and start, no "Mission: N"
/// texts, MISSION_CURRENT over every item numbered without the home, its heartbeat modes), with
/// its first COMMAND_ACK to the start kept back: it starts at its planned time, once, its items
/// are reported in the file's order, the resent start asks for item -1 so that PX4's navigator
/// does not set the flying mission back to its first item, and the summary row is that flight.
#[test]
fn a_px4_vehicle_flies_its_sortie_on_time() {
    setup();
    const K: f64 = 2500.0;
    let (tmp, _) = planned("paper.toml");
    let dir = tmp.path().join("plan");
    let plan = plan_json(&dir);
    let id = "P01-FY-1-2-S2";
    let (mut v, entry) = start_vehicle(
        &dir,
        &plan,
        id,
        61,
        K,
        tmp.path(),
        &["--autopilot", "px4", "--lose-ack", "mission_start"],
    );
    let fleet_path = tmp.path().join("fleet.toml");
    std::fs::write(&fleet_path, &entry).unwrap();
    let (d, f) = (dir.to_str().unwrap(), fleet_path.to_str().unwrap());
    let up = sortie(
        &["upload", d, "--fleet", f, "--verify"],
        Duration::from_secs(60),
    );
    assert_eq!(up.code, 0, "{}{}", up.stdout, up.stderr);
    let scale = K.to_string();
    let (code, stdout, stderr) = sortie_to_files(
        &fly_args(d, f, &scale, "now+4", &["--timeout-ms", "300"]),
        Duration::from_secs(60),
        tmp.path(),
    );
    assert_eq!(code, 0, "{stderr}");
    let lines = json_lines(&stdout);
    let start = plan_start(&lines, K);
    let dump = stop(&mut v);
    assert_eq!(dump["autopilot"], "px4");

    let s = plan["sorties"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == id)
        .unwrap();
    let takeoff_h = s["takeoff_h"].as_f64().unwrap();
    let started = dump["flight_starts_unix"].as_array().unwrap();
    assert_eq!(started.len(), 1, "{started:?}");
    let off = started[0].as_f64().unwrap() - (start + takeoff_h * 3600.0 / K);
    assert!(off.abs() <= WALL_TOLERANCE_S, "started {off:.2} s off");
    assert_eq!(
        dump["mission_rewinds"].as_array().unwrap().len(),
        0,
        "a resent start set the mission back: {}",
        dump["mission_rewinds"]
    );
    let starts: Vec<&Value> = dump["commands"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["command"] == 300)
        .collect();
    assert!(starts.len() >= 2, "{starts:?}");
    assert!(
        starts[1..]
            .iter()
            .all(|c| c["param1"] == -1.0 && c["result"] == 0),
        "{starts:?}"
    );

    // PX4 holds the mission without the home: the file's items 1..=n.
    let n = dump["mission"].as_array().unwrap().len() as u64;
    let seen: Vec<u64> = lines
        .iter()
        .flat_map(|l| {
            l["started"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap())
        })
        .collect();
    assert_eq!(seen, (1..=n).collect::<Vec<_>>());
    assert_eq!(dump["flight"]["finished"], true, "{}", dump["flight"]);
    assert!(
        lines
            .iter()
            .any(|l| l["mode"] == "MISSION" && l["armed"] == true)
    );

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("flown/summary.json")).unwrap())
            .unwrap();
    let row = &summary[0];
    assert_eq!(row["vehicle"], id);
    assert_eq!(row["result"], "landed", "{row}");
    assert_eq!(row["items"]["flown"], row["items"]["planned"], "{row}");
    let tol_h = WALL_TOLERANCE_S * K / 3600.0;
    let flown_takeoff = row["takeoff_h"]["flown"].as_f64().unwrap();
    assert!((flown_takeoff - takeoff_h).abs() <= tol_h, "{row}");
    // The landing is seen on the next heartbeat (1 s of wall time, K s of plan time) after it.
    let landing = s["landing_h"].as_f64().unwrap();
    let flown_landing = row["landing_h"]["flown"].as_f64().unwrap();
    assert!(
        (-tol_h..=2.0 * tol_h).contains(&(flown_landing - landing)),
        "{row}"
    );
    // Positions every 20 s of flight (--position-hz 0.05) cut the 70 m turns short: a little.
    let (want, got) = (
        row["length_km"]["planned"].as_f64().unwrap(),
        row["length_km"]["flown"].as_f64().unwrap(),
    );
    assert!((got - want).abs() <= 0.02 * want, "{row}");
    eprintln!("{row}");
    exposure_as_planned(&dir, &plan, &[id]);
}

/// The README's fly commands as written, from the repository: plan the bundled scenario, start
/// the simulated fleet flying at 600x, upload, fly, stop it. Only `cargo run --release --`
/// becomes the built binary and `out/paper` a scratch directory.
#[test]
fn the_readme_fly_commands_work_as_written() {
    setup();
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let commands = link_common::readme_commands(&readme);
    let plan = commands
        .iter()
        .find(|c| c.contains("plan missions/paper.toml"))
        .expect("the README plans the paper scenario");
    let at = commands
        .iter()
        .position(|c| c.contains(" fly "))
        .expect("the README flies the fleet");
    // The block of the fly command: from its `sitl up` to its `sitl down`.
    let first = commands[..at]
        .iter()
        .rposition(|c| c.contains("sitl up"))
        .unwrap();
    let last = at
        + commands[at..]
            .iter()
            .position(|c| c.contains("sitl down"))
            .unwrap();
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("paper");
    let run = |command: &str, limit: Duration| -> (i32, String, String) {
        let args = link_common::readme_args(command, &out);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            sortie_in_root(&args, limit, scratch.path())
        }));
        match r {
            Ok(r) => r,
            Err(e) => {
                sitl_down();
                std::panic::resume_unwind(e)
            }
        }
    };
    let (code, _, err) = run(plan, Duration::from_secs(60));
    assert_eq!(code, 0, "{err}");
    let _down = Down;
    for c in &commands[first..=last] {
        let (code, stdout, stderr) = run(c, Duration::from_secs(240));
        if code != 0 {
            sitl_down();
            panic!("`{c}` failed:\n{stdout}{stderr}");
        }
        if c.contains(" fly ") {
            // Exit 0 says every vehicle landed; the summary, that S1 flew all its items (the
            // file's items but the home, which is not flown).
            let wpl = std::fs::read_to_string(out.join("P01-FY-1-1-S1.waypoints")).unwrap();
            let flown = wpl.lines().skip(2).count();
            let all = format!("{flown}/{flown}");
            assert!(stderr.contains(&all), "{all}: {stderr}");
        }
    }
}

/// Stops the README's vehicles when dropped: a failed assertion must not leave them up for the
/// next run's `sitl up` to refuse.
struct Down;

impl Drop for Down {
    fn drop(&mut self) {
        sitl_down();
    }
}

fn sitl_down() {
    let _ = std::process::Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(["sitl", "down", "--fleet", "missions/paper-fleet.toml"])
        .current_dir(root())
        .output();
}

/// [`sortie_to_files`] run from the repository's root (the README's relative paths).
fn sortie_in_root(args: &[&str], limit: Duration, tmp: &Path) -> (i32, String, String) {
    let cwd = std::env::current_dir().unwrap();
    assert_eq!(
        cwd,
        root(),
        "cargo runs integration tests from the package root"
    );
    sortie_to_files(args, limit, tmp)
}

/// The schedule alone, and bad input refused before any socket opens (exit 2, the flag named).
#[test]
fn dry_run_prints_the_schedule_and_bad_flags_are_refused() {
    let (tmp, _) = planned("paper.toml");
    let dir = tmp.path().join("plan");
    let fleet = root().join("missions/paper-fleet.toml");
    let (d, f) = (dir.to_str().unwrap(), fleet.to_str().unwrap());
    let t = Duration::from_secs(30);
    let run = sortie(
        &[
            "fly",
            d,
            "--fleet",
            f,
            "--start-at",
            "2026-12-22T06:00:00Z",
            "--time-scale",
            "2",
            "--dry-run",
        ],
        t,
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    // P01-FY-1-1-S1 waits for its relay: at 2x its plan hour is half as many wall-clock hours
    // after 06:00.
    let plan = plan_json(&dir);
    let takeoff_h = plan["sorties"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == "P01-FY-1-1-S1")
        .and_then(|s| s["takeoff_h"].as_f64())
        .unwrap();
    assert!(takeoff_h > 0.0, "the paper plan delays S1 for its relay");
    let wall_s = (takeoff_h / 2.0 * 3600.0).round() as u64;
    let at = format!(
        "2026-12-22 {:02}:{:02}:{:02}",
        6 + wall_s / 3600,
        wall_s / 60 % 60,
        wall_s % 60
    );
    let s1 = run
        .stdout
        .lines()
        .find(|l| l.starts_with("P01-FY-1-1-S1"))
        .unwrap();
    assert!(
        s1.contains(&format!("{takeoff_h:.2} h")) && s1.contains(&at),
        "{s1} (expected {takeoff_h:.2} h at {at})"
    );
    let held = format!("holds P01-FY-1-1-S1 back by {takeoff_h:.1} h");
    assert!(run.stdout.contains(&held), "{held}: {}", run.stdout);
    assert!(
        run.stdout.contains("P06-FY-2-1-R2 has no vehicle"),
        "{}",
        run.stdout
    );
    for (flags, named) in [
        (&["--time-scale", "0"][..], "--time-scale"),
        (&["--start-at", "tomorrow"][..], "--start-at"),
        (&["--delay", "NOPE=5"][..], "--delay"),
        (&["--delay", "P01-FY-1-1-S1=-5"][..], "--delay"),
    ] {
        let mut args = vec!["fly", d, "--fleet", f, "--dry-run"];
        args.extend_from_slice(flags);
        let run = sortie(&args, t);
        assert_eq!(run.code, 2, "{flags:?}: {}", run.stderr);
        assert!(run.stderr.contains(named), "{flags:?}: {}", run.stderr);
    }
}

/// `watch` on a vehicle something else started (the mock takes off by itself once uploaded):
/// it follows the flight to the landing, the items it reports in order, and writes the log.
#[test]
fn watch_follows_a_flight_it_did_not_start() {
    setup();
    const K: f64 = 4000.0;
    let (tmp, _) = planned("paper.toml");
    let dir = tmp.path().join("plan");
    let plan = plan_json(&dir);
    let (mut v, entry) = start_vehicle(
        &dir,
        &plan,
        "P01-FY-1-2-S2",
        41,
        K,
        tmp.path(),
        &["--fly-on-upload"],
    );
    let fleet_path = tmp.path().join("fleet.toml");
    std::fs::write(&fleet_path, entry).unwrap();
    let (d, f) = (dir.to_str().unwrap(), fleet_path.to_str().unwrap());
    let up = sortie(&["upload", d, "--fleet", f], Duration::from_secs(60));
    assert_eq!(up.code, 0, "{}{}", up.stdout, up.stderr);
    let (code, stdout, stderr) = sortie_to_files(
        &["watch", d, "--fleet", f, "--time-scale", "4000", "--json"],
        Duration::from_secs(60),
        tmp.path(),
    );
    assert_eq!(code, 0, "{stderr}");
    let lines = json_lines(&stdout);
    assert_eq!(lines.last().unwrap()["phase"], "landed", "{stderr}");
    let seen: Vec<u64> = lines
        .iter()
        .flat_map(|l| {
            l["started"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap())
        })
        .collect();
    let dump = stop(&mut v);
    let n = dump["mission"].as_array().unwrap().len() as u64;
    // Joined in flight: the items from then on, in order, to the last.
    assert!(seen.windows(2).all(|w| w[1] == w[0] + 1), "{seen:?}");
    assert_eq!(seen.last(), Some(&(n - 1)));
    assert!(
        seen.len() as u64 > (n - 1) / 2,
        "{} of {} items seen",
        seen.len(),
        n - 1
    );
    assert_eq!(dump["arm_requests"], 0, "watch commands nothing");
    let log = std::fs::read_to_string(dir.join("flown/P01-FY-1-2-S2.csv")).unwrap();
    assert_eq!(log.lines().count() as usize, seen.len() + 1, "{log}");
}
