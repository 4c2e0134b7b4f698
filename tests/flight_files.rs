//! Flight files read back by third-party readers (pymavlink's MAVWPLoader), the .plan files
//! against what QGroundControl requires, and the `export` / `validate` commands end to end.

#[path = "flight_common/mod.rs"]
mod common;

use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavFrame};
use num_traits::ToPrimitive;
use serde_json::Value;
use sortie::flight::{FlightOptions, fly_plan};
use sortie::formats::{self, wpl};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The pymavlink interpreter, provisioned by sitl/setup.sh when the project has it.
fn python() -> PathBuf {
    static SETUP: OnceLock<Result<(), String>> = OnceLock::new();
    let setup = SETUP.get_or_init(|| {
        let script = root().join("sitl/setup.sh");
        if !script.exists() {
            return Ok(());
        }
        let out = Command::new("bash")
            .arg(&script)
            .output()
            .map_err(|e| e.to_string())?;
        if out.status.success() {
            Ok(())
        } else {
            Err(String::from_utf8_lossy(&out.stderr).into_owned())
        }
    });
    if let Err(e) = setup {
        panic!("sitl/setup.sh failed: {e}");
    }
    let py = root().join("sitl/.venv/bin/python");
    assert!(
        py.exists(),
        "{} is missing: run sitl/setup.sh (or `python3 -m venv sitl/.venv && \
         sitl/.venv/bin/pip install pymavlink`) to provision pymavlink for this test",
        py.display()
    );
    py
}

fn written_plan(dir: &Path) -> sortie::plan::Plan {
    let plan = common::plan();
    formats::write_flight_files(&plan, &FlightOptions::default(), dir).unwrap();
    plan
}

#[test]
fn pymavlink_reads_every_waypoints_file_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let plan = written_plan(dir.path());
    let flown = fly_plan(&plan, &FlightOptions::default()).unwrap();
    let files: Vec<PathBuf> = flown
        .iter()
        .map(|f| dir.path().join(format!("{}.waypoints", f.sortie_id)))
        .collect();
    let out = Command::new(python())
        .arg(root().join("tests/py/read_waypoints.py"))
        .args(&files)
        .env("MAVLINK20", "1")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let seen: Value = serde_json::from_slice(&out.stdout).unwrap();
    for (f, file) in flown.iter().zip(&files) {
        let got = &seen[file.to_string_lossy().as_ref()];
        assert_eq!(
            got["count"].as_u64(),
            Some(f.items.len() as u64),
            "{}",
            file.display()
        );
        let items = got["items"].as_array().unwrap();
        assert_eq!(items.len(), f.items.len());
        for (it, g) in f.items.iter().zip(items) {
            assert_eq!(g["seq"].as_u64(), Some(it.seq as u64));
            assert_eq!(g["command"].as_u64(), it.command.to_u64());
            assert_eq!(g["frame"].as_u64(), it.frame.to_u64());
            let (x, y) = (g["x"].as_f64().unwrap(), g["y"].as_f64().unwrap());
            if wpl::is_global(it.frame) {
                assert!(
                    (x - it.x as f64 / 1e7).abs() < 1e-7 / 2.0,
                    "seq {}: lat {x} vs {}",
                    it.seq,
                    it.x
                );
                assert!(
                    (y - it.y as f64 / 1e7).abs() < 1e-7 / 2.0,
                    "seq {}: lon {y} vs {}",
                    it.seq,
                    it.y
                );
            } else {
                assert_eq!((x, y), (it.x as f64, it.y as f64));
            }
            assert_eq!(g["z"].as_f64().unwrap() as f32, it.z);
            assert_eq!(g["params"][0].as_f64().unwrap() as f32, it.param1);
            assert_eq!(g["params"][1].as_f64().unwrap() as f32, it.param2);
        }
        // And our own reader gives back the very items.
        let text = std::fs::read_to_string(file).unwrap();
        assert_eq!(wpl::parse(&text).unwrap(), f.items);
        assert!(!text.contains('\r'));
        for row in text.lines().skip(1) {
            assert_eq!(row.split('\t').count(), 12, "{row}");
        }
    }
}

/// Everything QGroundControl's loader requires of a .plan (MissionController /
/// MissionItem::load), and that the items are the mission's.
fn check_qgc_plan(v: &Value, items: &[MISSION_ITEM_INT_DATA]) {
    assert_eq!(v["fileType"], "Plan");
    assert_eq!(v["version"], 1);
    let m = &v["mission"];
    assert_eq!(m["version"], 2);
    assert_eq!(m["firmwareType"], 3);
    assert_eq!(m["vehicleType"], 1);
    assert!(
        m["cruiseSpeed"].is_i64(),
        "integer speeds for Mission Planner"
    );
    assert_eq!(v["geoFence"]["version"], 2);
    assert_eq!(v["rallyPoints"]["version"], 2);
    let home = m["plannedHomePosition"].as_array().unwrap();
    assert_eq!(home.len(), 3);
    assert!((home[0].as_f64().unwrap() - items[0].x as f64 / 1e7).abs() < 1e-12);
    assert!((home[1].as_f64().unwrap() - items[0].y as f64 / 1e7).abs() < 1e-12);
    assert!(
        (home[2].as_f64().unwrap() - items[0].z as f64).abs() < 1e-3,
        "AMSL"
    );
    let simple = m["items"].as_array().unwrap();
    assert_eq!(
        simple.len(),
        items.len() - 1,
        "home is plannedHomePosition, not an item"
    );
    for (i, (s, it)) in simple.iter().zip(&items[1..]).enumerate() {
        assert_eq!(s["type"], "SimpleItem");
        assert_eq!(s["command"].as_u64(), it.command.to_u64());
        assert_eq!(s["frame"].as_u64(), it.frame.to_u64());
        assert!(s["autoContinue"].is_boolean());
        assert_eq!(s["doJumpId"].as_u64(), Some(i as u64 + 1));
        let p = s["params"].as_array().unwrap();
        assert_eq!(p.len(), 7);
        assert!(p.iter().all(|x| x.is_number() || x.is_null()));
        if wpl::is_global(it.frame) {
            assert!(((p[4].as_f64().unwrap() * 1e7).round() as i32 - it.x).abs() == 0);
            assert!(((p[5].as_f64().unwrap() * 1e7).round() as i32 - it.y).abs() == 0);
        }
        if it.frame == MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT {
            assert_eq!(s["AltitudeMode"], 1);
            assert_eq!(s["Altitude"].as_f64().unwrap() as f32, it.z);
            assert!(s.get("AMSLAltAboveTerrain").is_some());
        } else {
            assert!(s.get("AltitudeMode").is_none());
        }
    }
}

#[test]
fn plan_files_have_what_qgroundcontrol_requires() {
    let dir = tempfile::tempdir().unwrap();
    let plan = written_plan(dir.path());
    for f in fly_plan(&plan, &FlightOptions::default()).unwrap() {
        let text =
            std::fs::read_to_string(dir.path().join(format!("{}.plan", f.sortie_id))).unwrap();
        check_qgc_plan(&serde_json::from_str(&text).unwrap(), &f.items);
        // And the reader gives back the very items (validate reads .plan files with it).
        assert_eq!(formats::qgc_plan::parse(&text).unwrap(), f.items);
    }
}

#[test]
fn geojson_holds_bases_targets_radars_and_paths_as_flown() {
    let dir = tempfile::tempdir().unwrap();
    let plan = written_plan(dir.path());
    let flown = fly_plan(&plan, &FlightOptions::default()).unwrap();
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("plan.geojson")).unwrap())
            .unwrap();
    assert_eq!(v["type"], "FeatureCollection");
    let feats = v["features"].as_array().unwrap();
    let kind = |k: &str| {
        feats
            .iter()
            .filter(|f| f["properties"]["kind"] == k)
            .collect::<Vec<_>>()
    };
    assert_eq!(kind("base").len(), 1);
    assert_eq!(kind("target").len(), 2);
    assert_eq!(kind("radar").len(), 1);
    let paths = kind("path");
    assert_eq!(paths.len(), 2);
    for (p, f) in paths.iter().zip(&flown) {
        let c = p["geometry"]["coordinates"].as_array().unwrap();
        assert_eq!(c.len(), f.points.len(), "every flown point, arcs included");
        // [lon, lat] order.
        assert!((c[1][0].as_f64().unwrap() - f.points[1].latlon.lon_deg).abs() < 1e-12);
        assert!((c[1][1].as_f64().unwrap() - f.points[1].latlon.lat_deg).abs() < 1e-12);
    }
    // The radar ring is closed and its points lie at the radius from the centre.
    let ring = kind("radar")[0]["geometry"]["coordinates"][0]
        .as_array()
        .unwrap();
    assert_eq!(ring.first(), ring.last());
    let frame = plan.scenario.frame();
    for p in ring {
        let ll = sortie::units::LatLon::new(p[1].as_f64().unwrap(), p[0].as_f64().unwrap());
        let d = frame
            .to_local(ll)
            .distance(plan.scenario.groups[0].radar.position)
            .0;
        assert!((d - 2.0).abs() < 1e-6, "{d}");
    }
    let svg = std::fs::read_to_string(dir.path().join("map.svg")).unwrap();
    assert!(svg.starts_with("<?xml") && svg.trim_end().ends_with("</svg>"));
    assert_eq!(svg.matches("<polyline").count(), 2);
    // One colour per airframe, a legend line per sortie, a scale bar.
    let colours: std::collections::BTreeSet<&str> = svg
        .split("<polyline")
        .skip(1)
        .filter_map(|p| p.split("stroke=\"").nth(1)?.split('"').next())
        .collect();
    assert_eq!(colours.len(), 2, "{colours:?}");
    for f in &flown {
        assert!(
            svg.contains(&format!(">{} · {} · ", f.sortie_id, f.airframe_id)),
            "legend for {}",
            f.sortie_id
        );
    }
    assert!(svg.contains(" km</text>") && svg.contains("north up"));
    assert!(svg.contains("radar detection circle"));
}

fn sortie_cmd(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn export_then_validate_and_refusals_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let plan = common::plan();
    let plan_path = dir.path().join("saved.json");
    std::fs::write(&plan_path, serde_json::to_string(&plan).unwrap()).unwrap();
    let out = dir.path().join("out");
    let o = sortie_cmd(&[
        "export",
        plan_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "FY1-01.plan",
        "FY1-01.waypoints",
        "FY1-02.plan",
        "FY1-02.waypoints",
        "plan.geojson",
        "map.svg",
        "plan.json",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert!(
        std::fs::read_dir(&out).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains("tmp"))
    );

    let o = sortie_cmd(&["validate", out.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = sortie_cmd(&["validate", out.join("FY1-02.waypoints").to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );

    // The airframe's endurance cut in plan.json: validate fails with the figures.
    let mut short = plan.clone();
    short.scenario.airframes[0].endurance = sortie::units::Hours(0.05);
    std::fs::write(
        out.join("plan.json"),
        serde_json::to_string(&short).unwrap(),
    )
    .unwrap();
    let o = sortie_cmd(&["validate", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("FY1-01") && err.contains("needs") && err.contains("0.045"),
        "{err}"
    );

    // A kink edited into a waypoints file: validate names the item.
    std::fs::write(out.join("plan.json"), serde_json::to_string(&plan).unwrap()).unwrap();
    let wp = out.join("FY1-01.waypoints");
    let mut items = wpl::parse(&std::fs::read_to_string(&wp).unwrap()).unwrap();
    items[6].x += 4000;
    std::fs::write(&wp, wpl::write(&items)).unwrap();
    let o = sortie_cmd(&["validate", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("item 6"), "{err}");

    // export refuses a plan whose missions fail, and writes nothing.
    std::fs::write(&plan_path, serde_json::to_string(&short).unwrap()).unwrap();
    let fresh = dir.path().join("fresh");
    let o = sortie_cmd(&[
        "export",
        plan_path.to_str().unwrap(),
        "--out",
        fresh.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(!fresh.exists() || std::fs::read_dir(&fresh).unwrap().next().is_none());

    // A plan of another schema is refused as bad input.
    let mut v: Value = serde_json::to_value(&plan).unwrap();
    v["schema"] = "sortie-plan/99".into();
    std::fs::write(&plan_path, v.to_string()).unwrap();
    let o = sortie_cmd(&[
        "export",
        plan_path.to_str().unwrap(),
        "--out",
        fresh.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("sortie-plan/99"));
    // A missing waypoints file is bad input too, named.
    std::fs::remove_file(out.join("FY1-02.waypoints")).unwrap();
    let o = sortie_cmd(&["validate", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("FY1-02.waypoints"));
}

/// Writes the test plan's files to $SORTIE_LOOK_DIR for a person to look at (skipped unset).
#[test]
fn write_files_for_a_look() {
    let Ok(dir) = std::env::var("SORTIE_LOOK_DIR") else {
        return;
    };
    written_plan(Path::new(&dir));
}

#[test]
fn sortie_ids_become_safe_file_names_and_clashes_are_refused() {
    use sortie::formats::flight_files::file_stem;
    assert_eq!(file_stem("P01-FY-1-1-S1"), "P01-FY-1-1-S1");
    assert_eq!(file_stem("a/b c"), "a_b c");
    assert_eq!(file_stem("../x"), "___x");
    let mut plan = common::plan();
    plan.sorties[1].id = "FY1/01".into();
    plan.sorties[0].id = "FY1_01".into();
    let dir = tempfile::tempdir().unwrap();
    let e = formats::write_flight_files(&plan, &FlightOptions::default(), dir.path()).unwrap_err();
    assert!(e.to_string().contains("same file name `FY1_01`"), "{e}");
    assert!(
        std::fs::read_dir(dir.path()).unwrap().next().is_none(),
        "nothing written"
    );
}

/// A saved plan edited by hand: times that would make a relay loiter for 1e308 s (whose
/// mission once took all memory and aborted), or lie long before the plan's start, are refused as
/// input, with the sortie, the field and the range named, and nothing is written.
#[test]
fn export_refuses_times_out_of_range_naming_the_sortie_and_writing_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let planned = dir.path().join("p");
    let o = sortie_cmd(&[
        "plan",
        root().join("missions/paper.toml").to_str().unwrap(),
        "--out",
        planned.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(planned.join("plan.json")).unwrap();
    let plan: Value = serde_json::from_str(&text).unwrap();
    let (i, relay) = plan["sorties"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .find(|(_, s)| s["times_h"].is_array())
        .expect("the paper's plan has a relay with a timetable");
    let id = relay["id"].as_str().unwrap().to_owned();
    let last = relay["times_h"].as_array().unwrap().len() - 1;
    for (k, t, shown) in [
        (0, -1e308, "-1e308 h"),
        (0, -1e9, "-1e9 h"),
        (last, 9.2e18, "9.2e18 h"),
    ] {
        let mut edited = plan.clone();
        edited["sorties"][i]["times_h"][k] = serde_json::json!(t);
        let q = dir.path().join("q");
        std::fs::create_dir_all(&q).unwrap();
        std::fs::write(q.join("plan.json"), edited.to_string()).unwrap();
        let out = dir.path().join("qo");
        let o = sortie_cmd(&[
            "export",
            q.join("plan.json").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "times_h[{k}] = {t}: {err}");
        let named = format!("q/plan.json: sorties[{i}] \"{id}\" times_h[{k}]: {shown}; ");
        assert!(err.contains(&named), "`{named}` in {err}");
        assert!(
            err.contains("within -1000..=10000 h of the plan's start"),
            "{err}"
        );
        assert!(!out.exists(), "export wrote {}", out.display());
    }
}

/// Every `[lon, lat]` list of a GeoJSON geometry: a line's, each ring's, each part's.
fn lines_of(geometry: &Value) -> Vec<Vec<[f64; 2]>> {
    let pairs = |v: &Value| -> Vec<[f64; 2]> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|c| [c[0].as_f64().unwrap(), c[1].as_f64().unwrap()])
            .collect()
    };
    let c = &geometry["coordinates"];
    match geometry["type"].as_str().unwrap() {
        "LineString" => vec![pairs(c)],
        "MultiLineString" | "Polygon" => c.as_array().unwrap().iter().map(pairs).collect(),
        "MultiPolygon" => c
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|p| p.as_array().unwrap().iter().map(pairs))
            .collect(),
        _ => vec![],
    }
}

#[test]
fn geojson_paths_and_radars_are_cut_at_the_antimeridian() {
    // The paper's theatre moved to 179.8° E: its routes cross to the west and back.
    let text = std::fs::read_to_string(root().join("missions/paper.toml")).unwrap();
    let moved: String = text
        .lines()
        .map(|l| {
            if l.starts_with("lon_deg") {
                "lon_deg = 179.8".to_owned()
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_ne!(moved, text, "the test edit does not apply");
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("antimeridian.toml");
    std::fs::write(&scenario, moved).unwrap();
    let out = dir.path().join("out");
    let o = sortie_cmd(&[
        "plan",
        scenario.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.geojson")).unwrap()).unwrap();
    let mut cut = 0;
    for f in v["features"].as_array().unwrap() {
        let g = &f["geometry"];
        cut += usize::from(g["type"].as_str().unwrap().starts_with("Multi"));
        for line in lines_of(g) {
            for w in line.windows(2) {
                assert!(
                    (w[1][0] - w[0][0]).abs() <= 180.0,
                    "{} jumps from {:?} to {:?}",
                    f["properties"],
                    w[0],
                    w[1]
                );
            }
            assert!(line.iter().all(|c| (-180.0..=180.0).contains(&c[0])));
        }
    }
    assert!(
        cut > 0,
        "nothing crossed the antimeridian: the test proves nothing"
    );
}
