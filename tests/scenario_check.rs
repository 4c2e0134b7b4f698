//! `sortie check`: the bundled scenario passes, and every kind of bad input a person writes by
//! hand gets exit code 2 and a message that names the file, the item, the field and the line.

use std::path::PathBuf;
use std::process::{Command, Output};

const SMALL: &str = r#"
name = "small"

[origin]
lat_deg = -35.363262
lon_deg = 149.165237
alt_m = 584.0

[[airframes]]
name = "FY-1"
role = "recon"
speed_kmh = 200.0
endurance_h = 10.0
altitude_m = 1500.0
turn_radius_m = 70.0

[[airframes]]
name = "FY-2"
role = "relay"
speed_kmh = 300.0
endurance_h = 8.0
altitude_m = 5000.0
turn_radius_m = 70.0
relay_range_km = 50.0

[[sensors]]
name = "S-1"
kind = "side-looking"
side = "right"
swath_km = 2.0

[[sensors]]
name = "S-2"
kind = "optical"
range_km = 7.5

[requirements]
observe_with = ["S-1", "S-2"]

[[bases]]
name = "P01"
x_km = 10.0
y_km = 0.0
fleet = { FY-1 = 2, FY-2 = 1 }

[[bases]]
name = "P02"
lat_deg = -35.0
lon_deg = 149.5
fleet = { FY-1 = 1 }

[[groups]]
name = "A01"
radar = { x_km = 100.0, y_km = 200.0, radius_km = 70.0 }
targets = [
  { name = "T1", x_km = 101.0, y_km = 203.0 },
  { name = "T2", lat_deg = -33.5, lon_deg = 150.2 },
]

[[groups]]
name = "A02"
radar = { x_km = 50.0, y_km = 250.0, radius_km = 70.0 }
targets = [ { name = "T3", x_km = 52.0, y_km = 249.0 } ]
"#;

fn sortie() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sortie"))
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

struct Checked {
    code: i32,
    stdout: String,
    stderr: String,
}

fn run(args: &[&str]) -> Checked {
    let Output {
        status,
        stdout,
        stderr,
    } = sortie().args(args).current_dir(repo()).output().unwrap();
    Checked {
        code: status.code().expect("sortie was killed by a signal"),
        stdout: String::from_utf8_lossy(&stdout).into_owned(),
        stderr: String::from_utf8_lossy(&stderr).into_owned(),
    }
}

/// Check `text` (written to a file named `name`) and expect it refused.
fn refused(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = run(&["check", path.to_str().unwrap()]);
    assert_eq!(
        out.code, 2,
        "expected exit 2, got {}; stderr: {}",
        out.code, out.stderr
    );
    assert!(
        out.stdout.is_empty(),
        "a refused scenario printed a summary: {}",
        out.stdout
    );
    assert!(!out.stderr.contains("panicked"), "{}", out.stderr);
    assert!(
        out.stderr.contains("bad.toml"),
        "the error does not name the file: {}",
        out.stderr
    );
    out.stderr
}

fn edit(from: &str, to: &str) -> String {
    assert!(SMALL.contains(from), "test edit `{from}` does not apply");
    SMALL.replacen(from, to, 1)
}

/// The line (1-based) of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).unwrap()].matches('\n').count() + 1
}

fn has(stderr: &str, parts: &[&str]) {
    for p in parts {
        assert!(stderr.contains(p), "expected `{p}` in:\n{stderr}");
    }
}

#[test]
fn paper_scenario_summary() {
    let out = run(&["check", "missions/paper.toml"]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    has(
        &out.stdout,
        &[
            "bases     7",
            "subgroups 10 (target subgroups: one radar each)",
            "targets   68",
            "8 × FY-1, 7 × FY-2",
        ],
    );
    let json = run(&["check", "missions/paper.toml", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json.stdout).unwrap();
    assert_eq!(v["bases"], 7);
    assert_eq!(v["groups"], 10);
    assert_eq!(v["targets"], 68);
    assert_eq!(v["fleet"]["FY-1"], 8);
    assert_eq!(v["fleet"]["FY-2"], 7);
    // Extent: bases from x = 256 to 392 km, targets up to y ≈ 726 km, radar A07 at x = 10 km.
    assert!(v["extent_km"]["max_x"].as_f64().unwrap() == 392.0);
    assert!(v["extent_km"]["min_x"].as_f64().unwrap() < 10.0);
}

#[test]
fn small_scenario_is_valid_and_lat_lon_positions_land_in_the_plane() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("small.toml");
    std::fs::write(&path, SMALL).unwrap();
    let s = sortie::scenario::load(&path).unwrap();
    assert_eq!(s.bases[1].name, "P02");
    // -35.0, 149.5 is about 30.6 km east and 40.3 km north of the origin (pymap3d: 30562.5 m,
    // 40253.5 m; see tests/geo_reference.rs).
    let p = s.bases[1].position;
    assert!(
        (p.x - 30.5625).abs() < 1e-3 && (p.y - 40.2535).abs() < 1e-3,
        "{p:?}"
    );
    assert_eq!(s.target_count(), 3);
    assert_eq!(s.required_sensors, ["S-1", "S-2"]);
}

#[test]
fn missing_file() {
    let out = run(&["check", "missions/does-not-exist.toml"]);
    assert_eq!(out.code, 2);
    has(
        &out.stderr,
        &["missions/does-not-exist.toml", "No such file"],
    );
}

#[test]
fn toml_syntax_error_has_line_and_column() {
    let text = edit("[[sensors]]\nname = \"S-1\"", "[[sensors]\nname = \"S-1\"");
    let line = line_of(&text, "[[sensors]\n");
    let err = refused(&text);
    has(&err, &[&format!("bad.toml:{line}:"), "TOML syntax"]);
}

#[test]
fn unknown_key_suggests_the_right_one() {
    let text = edit("speed_kmh = 200.0", "spede_kmh = 200.0");
    let err = refused(&text);
    let line = line_of(&text, "spede_kmh");
    has(
        &err,
        &[
            &format!("bad.toml:{line}:"),
            "airframes[0] \"FY-1\"",
            "spede_kmh",
            "did you mean `speed_kmh`",
        ],
    );
    let err = refused(&edit(
        "name = \"small\"",
        "name = \"small\"\ncolour = \"red\"",
    ));
    has(&err, &["top level", "colour", "unknown key"]);
}

#[test]
fn missing_required_field() {
    let err = refused(&edit("endurance_h = 8.0\n", ""));
    has(&err, &["airframes[1] \"FY-2\"", "endurance_h", "required"]);
}

#[test]
fn wrong_type() {
    let text = edit("swath_km = 2.0", "swath_km = \"wide\"");
    let err = refused(&text);
    has(
        &err,
        &[
            &format!(":{}:", line_of(&text, "swath_km")),
            "sensors[0] \"S-1\"",
            "swath_km",
            "expected a number",
        ],
    );
}

#[test]
fn negative_or_zero_speed_endurance_radius_range() {
    for (from, to, item, field) in [
        (
            "speed_kmh = 200.0",
            "speed_kmh = -200.0",
            "airframes[0] \"FY-1\"",
            "speed_kmh",
        ),
        (
            "endurance_h = 10.0",
            "endurance_h = 0",
            "airframes[0] \"FY-1\"",
            "endurance_h",
        ),
        (
            "turn_radius_m = 70.0\n\n[[airframes]]",
            "turn_radius_m = -70.0\n\n[[airframes]]",
            "airframes[0] \"FY-1\"",
            "turn_radius_m",
        ),
        (
            "relay_range_km = 50.0",
            "relay_range_km = 0.0",
            "airframes[1] \"FY-2\"",
            "relay_range_km",
        ),
        (
            "range_km = 7.5",
            "range_km = -7.5",
            "sensors[1] \"S-2\"",
            "range_km",
        ),
        (
            "radius_km = 70.0 }\ntargets = [\n",
            "radius_km = 0 }\ntargets = [\n",
            "groups[0] \"A01\" radar",
            "radius_km",
        ),
    ] {
        let err = refused(&edit(from, to));
        has(&err, &[item, field, "must be greater than 0"]);
    }
}

#[test]
fn nan_and_infinite_numbers() {
    let err = refused(&edit("speed_kmh = 300.0", "speed_kmh = nan"));
    has(&err, &["airframes[1] \"FY-2\"", "speed_kmh", "finite"]);
    let err = refused(&edit("x_km = 101.0", "x_km = inf"));
    has(&err, &["targets[0] \"T1\"", "x_km", "finite"]);
}

#[test]
fn duplicate_names() {
    let err = refused(&edit("name = \"P02\"", "name = \"P01\""));
    has(&err, &["bases[1] \"P01\"", "duplicate base name \"P01\""]);
    let err = refused(&edit("name = \"A02\"", "name = \"A01\""));
    has(&err, &["duplicate group name \"A01\""]);
    let err = refused(&edit("name = \"T3\"", "name = \"T1\""));
    has(
        &err,
        &[
            "groups[1] \"A02\" targets[0] \"T1\"",
            "duplicate target name \"T1\"",
        ],
    );
    let err = refused(&edit("name = \"FY-2\"", "name = \"FY-1\""));
    has(&err, &["duplicate airframe type name \"FY-1\""]);
}

#[test]
fn base_owning_an_undefined_airframe_type() {
    let text = edit("fleet = { FY-1 = 1 }", "fleet = { FY-1 = 1, FY-9 = 2 }");
    let err = refused(&text);
    has(
        &err,
        &[
            &format!(":{}:", line_of(&text, "FY-9")),
            "bases[1] \"P02\"",
            "fleet.FY-9",
            "not defined",
            "FY-1, FY-2",
        ],
    );
}

#[test]
fn group_without_targets() {
    let err = refused(&edit(
        "targets = [ { name = \"T3\", x_km = 52.0, y_km = 249.0 } ]",
        "targets = []",
    ));
    has(&err, &["groups[1] \"A02\"", "targets", "no targets"]);
    let err = refused(&edit(
        "targets = [ { name = \"T3\", x_km = 52.0, y_km = 249.0 } ]",
        "",
    ));
    has(&err, &["groups[1] \"A02\"", "no targets"]);
}

#[test]
fn required_sensor_not_defined() {
    let err = refused(&edit(
        "observe_with = [\"S-1\", \"S-2\"]",
        "observe_with = [\"S-1\", \"S-3\"]",
    ));
    has(
        &err,
        &[
            "requirements",
            "observe_with",
            "\"S-3\" is not defined",
            "S-1, S-2",
        ],
    );
}

#[test]
fn lat_lon_out_of_range() {
    let err = refused(&edit("lat_deg = -35.0", "lat_deg = -95.0"));
    has(&err, &["bases[1] \"P02\"", "lat_deg", "-90..90"]);
    let err = refused(&edit("lon_deg = 150.2", "lon_deg = 190.2"));
    has(&err, &["targets[1] \"T2\"", "lon_deg", "-180..180"]);
    let err = refused(&edit("lat_deg = -35.363262", "lat_deg = 135.363262"));
    has(&err, &["origin", "lat_deg"]);
}

#[test]
fn all_problems_in_one_pass() {
    let text = SMALL
        .replacen("speed_kmh = 200.0", "speed_kmh = 0", 1)
        .replacen("range_km = 7.5", "range_km = \"far\"", 1)
        .replacen("name = \"P02\"", "name = \"P01\"", 1)
        .replacen("lon_deg = 150.2", "lon_deg = 250.2", 1);
    let err = refused(&text);
    has(
        &err,
        &[
            "4 problems",
            "speed_kmh",
            "range_km",
            "duplicate base",
            "lon_deg",
        ],
    );
    // In file order, each on its own line.
    let lines: Vec<&str> = err.lines().skip(1).collect();
    assert_eq!(lines.len(), 4, "{err}");
    let numbers: Vec<usize> = lines
        .iter()
        .map(|l| l.split(':').nth(1).unwrap().parse().unwrap())
        .collect();
    assert!(numbers.windows(2).all(|w| w[0] <= w[1]), "{err}");
}

#[test]
fn mixed_position_frames_are_refused() {
    let err = refused(&edit(
        "x_km = 52.0, y_km = 249.0",
        "x_km = 52.0, lat_deg = -33.0",
    ));
    has(&err, &["targets[0] \"T3\"", "either x_km and y_km"]);
}

/// Check `text` and expect it accepted; returns stderr (where warnings go).
fn accepted(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("doubt.toml");
    std::fs::write(&path, text).unwrap();
    let out = run(&["check", path.to_str().unwrap()]);
    assert_eq!(out.code, 0, "expected exit 0; stderr: {}", out.stderr);
    assert!(out.stdout.contains(": ok"), "{}", out.stdout);
    out.stderr
}

fn without(text: &str, from: &str) -> String {
    assert!(text.contains(from), "test edit `{from}` does not apply");
    text.replacen(from, "", 1)
}

#[test]
fn a_scenario_without_sensors_is_refused() {
    let text = without(
        &without(
            SMALL,
            "[[sensors]]\nname = \"S-1\"\nkind = \"side-looking\"\nside = \"right\"\nswath_km = 2.0\n",
        ),
        "[[sensors]]\nname = \"S-2\"\nkind = \"optical\"\nrange_km = 7.5\n",
    );
    let text = without(&text, "[requirements]\nobserve_with = [\"S-1\", \"S-2\"]\n");
    let err = refused(&text);
    has(
        &err,
        &[
            "bad.toml: no [[sensors]] table",
            "no target can be observed",
        ],
    );
}

#[test]
fn an_empty_sensor_requirement_is_refused_at_its_line() {
    let text = edit("observe_with = [\"S-1\", \"S-2\"]", "observe_with = []");
    let err = refused(&text);
    has(
        &err,
        &[
            &format!("bad.toml:{}:", line_of(&text, "observe_with")),
            "requirements: observe_with: is empty",
        ],
    );
}

#[test]
fn a_scenario_without_a_reconnaissance_airframe_type_is_refused() {
    let text = edit(
        "role = \"recon\"",
        "role = \"relay\"\nrelay_range_km = 50.0",
    );
    let err = refused(&text);
    has(
        &err,
        &[
            &format!("bad.toml:{}:", line_of(&text, "role = \"relay\"")),
            "airframes[0] \"FY-1\": role: no airframe type has role = \"recon\"",
        ],
    );
}

#[test]
fn bases_that_own_no_reconnaissance_airframe_are_refused() {
    // Every fleet empty, then only relays owned: neither can observe anything.
    for (p01, p02) in [("{}", "{}"), ("{ FY-2 = 1 }", "{ FY-1 = 0 }")] {
        let text = edit("fleet = { FY-1 = 2, FY-2 = 1 }", &format!("fleet = {p01}")).replacen(
            "fleet = { FY-1 = 1 }",
            &format!("fleet = {p02}"),
            1,
        );
        let err = refused(&text);
        has(
            &err,
            &[
                &format!("bad.toml:{}:", line_of(&text, "fleet = ")),
                "bases[0] \"P01\": fleet: no base owns a reconnaissance airframe (FY-1)",
            ],
        );
    }
}

#[test]
fn values_beyond_physical_sense_are_refused_with_their_line() {
    for (from, to, item, message) in [
        (
            "endurance_h = 10.0",
            "endurance_h = 1e308",
            "airframes[0] \"FY-1\": endurance_h",
            "must be at most 1000 h (longer than any airframe stays aloft), found 1e308",
        ),
        (
            "speed_kmh = 200.0",
            "speed_kmh = 20000.0",
            "airframes[0] \"FY-1\": speed_kmh",
            "must be at most 3000 km/h",
        ),
        (
            "altitude_m = 1500.0",
            "altitude_m = 150000.0",
            "airframes[0] \"FY-1\": altitude_m",
            "must be at most 30000 m",
        ),
        (
            "turn_radius_m = 70.0\n\n[[airframes]]",
            "turn_radius_m = 0.07\n\n[[airframes]]",
            "airframes[0] \"FY-1\": turn_radius_m",
            "must be within 1..20000 m (a fixed wing's turn), found 0.07",
        ),
        (
            "turn_radius_m = 70.0\n\n[[airframes]]",
            "turn_radius_m = 70000.0\n\n[[airframes]]",
            "airframes[0] \"FY-1\": turn_radius_m",
            "must be within 1..20000 m",
        ),
        (
            "turn_radius_m = 70.0\n\n[[airframes]]",
            "turn_radius_m = 70.0\nmax_bank_deg = 90.0\n\n[[airframes]]",
            "airframes[0] \"FY-1\": max_bank_deg",
            "must be at most 85 degrees",
        ),
        (
            "turn_radius_m = 70.0\n\n[[airframes]]",
            "turn_radius_m = 70.0\nmax_bank_deg = 0.0\n\n[[airframes]]",
            "airframes[0] \"FY-1\": max_bank_deg",
            "must be greater than 0",
        ),
        (
            "relay_range_km = 50.0",
            "relay_range_km = 50000.0",
            "airframes[1] \"FY-2\": relay_range_km",
            "must be at most 1000 km",
        ),
        (
            "radius_km = 70.0 }\ntargets = [\n",
            "radius_km = 7000.0 }\ntargets = [\n",
            "groups[0] \"A01\" radar: radius_km",
            "must be at most 1000 km",
        ),
        (
            "fleet = { FY-1 = 1 }",
            "fleet = { FY-1 = 2000000 }",
            "bases[1] \"P02\": fleet.FY-1",
            "the bases own 2000003 airframes in all; at most 10000",
        ),
        (
            "alt_m = 584.0",
            "alt_m = 58400.0",
            "origin: alt_m",
            "must be within -500..9000 m",
        ),
        (
            "x_km = 101.0, y_km = 203.0",
            "x_km = 7101.0, y_km = 203.0",
            "targets[0] \"T1\"",
            "is 7103.9 km from the origin; positions must lie within 5000 km",
        ),
    ] {
        let text = edit(from, to);
        let changed = to.lines().find(|l| !from.contains(l)).unwrap_or(to);
        let err = refused(&text);
        has(
            &err,
            &[
                &format!("bad.toml:{}:", line_of(&text, changed)),
                item,
                message,
            ],
        );
        assert!(err.len() < 2000, "a number printed in full? {err}");
    }
}

#[test]
fn a_target_beyond_its_radars_range_is_a_warning_with_the_distance() {
    let text = edit(
        "{ name = \"T1\", x_km = 101.0, y_km = 203.0 }",
        "{ name = \"T1\", x_km = 900.0, y_km = 200.0 }",
    );
    let err = accepted(&text);
    has(
        &err,
        &[
            "warning: ",
            &format!("doubt.toml:{}:", line_of(&text, "x_km = 900.0")),
            "groups[0] \"A01\" targets[0] \"T1\"",
            "target \"T1\" is 800.0 km from the radar of group \"A01\", beyond its 70 km range",
        ],
    );
    // --json carries the same warnings.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("doubt.toml");
    std::fs::write(&path, &text).unwrap();
    let json = run(&["check", path.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json.stdout).unwrap();
    let warnings = v["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("\"T1\" is 800.0 km")),
        "{v}"
    );
    // Only that target is doubtful (the bank warnings are about the airframes).
    let about_targets = err.lines().filter(|l| l.contains("targets[")).count();
    assert_eq!(about_targets, 1, "{err}");
}

#[test]
fn a_turn_the_airframe_cannot_bank_for_is_a_warning_at_its_line() {
    let err = accepted(SMALL);
    has(
        &err,
        &[
            &format!("doubt.toml:{}:", line_of(SMALL, "turn_radius_m = 70.0")),
            "airframes[0] \"FY-1\": turn_radius_m: at cruise speed: 70 m at 55.6 m/s needs a 77.5° bank (4.6 g); max_bank_deg is 45: the airframe turns no tighter than 315 m",
        ],
    );
    // A turn radius the bank allows (FY-1), or a bank the turn allows (FY-2 at 84.4°), says
    // nothing.
    let wider = edit(
        "turn_radius_m = 70.0\n\n[[airframes]]",
        "turn_radius_m = 320.0\n\n[[airframes]]",
    );
    let err = accepted(&wider);
    assert!(!err.contains("FY-1") && err.contains("FY-2"), "{err}");
    let steeper = wider.replace(
        "turn_radius_m = 70.0\nrelay_range_km",
        "turn_radius_m = 70.0\nmax_bank_deg = 85.0\nrelay_range_km",
    );
    assert!(!accepted(&steeper).contains("warning"));
}

#[test]
fn no_relay_airframe_is_a_warning_naming_no_relays() {
    let text = edit("fleet = { FY-1 = 2, FY-2 = 1 }", "fleet = { FY-1 = 2 }");
    let err = accepted(&text);
    has(
        &err,
        &[
            &format!("doubt.toml:{}:", line_of(&text, "fleet = { FY-1 = 2 }")),
            "no base owns a relay airframe (FY-2)",
            "--no-relays",
        ],
    );
}

#[test]
fn plan_loads_through_the_same_validation() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, edit("endurance_h = 10.0", "endurance_h = 1e308")).unwrap();
    let out = dir.path().join("out");
    let run = run(&[
        "plan",
        path.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    has(&run.stderr, &["bad.toml:", "endurance_h", "at most 1000 h"]);
    assert!(!out.exists());
}

/// The README's "A taste" scenario, as README.md shows it.
fn readme_taste() -> String {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let from = readme.find("A taste").expect("README has \"A taste\"");
    let rest = &readme[from..];
    let start = rest
        .find("```toml\n")
        .expect("a toml block after \"A taste\"")
        + 8;
    let end = rest[start..].find("```").unwrap();
    rest[start..start + end].to_owned()
}

#[test]
fn the_readmes_taste_is_a_complete_scenario_that_checks_and_plans() {
    let taste = readme_taste();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("taste.toml");
    std::fs::write(&path, &taste).unwrap();
    let check = run(&["check", path.to_str().unwrap()]);
    assert_eq!(check.code, 0, "{}", check.stderr);
    assert!(!check.stderr.contains("warning"), "{}", check.stderr);
    let out = dir.path().join("out");
    let plan = run(&[
        "plan",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(plan.code, 0, "{}", plan.stderr);
    assert!(!plan.stderr.contains("warning"), "{}", plan.stderr);
    let summary: serde_json::Value = serde_json::from_str(&plan.stdout).unwrap();
    assert!(summary["sorties"].as_u64().unwrap() >= 2, "{summary}");
    assert!(summary["totals"]["distance_km"].as_f64().unwrap() > 0.0);
}

/// `sortie plan` of `text` (written to `bad.toml`) into a fresh directory: the outcome, and
/// whether the output directory exists afterwards.
fn plan_of(text: &str, extra: &[&str]) -> (Checked, bool) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.path().join("out");
    let mut args = vec![
        "plan",
        path.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let run = run(&args);
    let written = out.exists() || dir.path().join("out.rejected").exists();
    (run, written)
}

/// No line of `stderr` may start with what a name tried to forge.
fn nothing_forged(stderr: &str, forged: &str) {
    for line in stderr.lines() {
        assert!(
            !line.trim_start().starts_with(forged),
            "a name forged the line `{line}` in:\n{stderr}"
        );
    }
}

#[test]
fn names_with_control_characters_are_refused_at_their_line_and_echoed_escaped() {
    let forged = "manual/esc.toml:1:1: ok";
    let bad = [
        ("\\n  ", "a line feed (U+000A)"),
        ("\\r", "a carriage return (U+000D)"),
        ("\\t", "a tab (U+0009)"),
        ("\\u001b[2K", "an escape character (U+001B)"),
        ("\\u007f", "a delete character (U+007F)"),
        ("\\u202e", "a bidirectional text control (U+202E)"),
        ("\\u2066", "a bidirectional text control (U+2066)"),
    ];
    let places = [
        ("name = \"P01\"", "name = \"P0{}\"", "bases[0]", "base name"),
        (
            "name = \"FY-2\"",
            "name = \"FY-2{}\"",
            "airframes[1]",
            "airframe type name",
        ),
        (
            "name = \"S-2\"",
            "name = \"S-2{}\"",
            "sensors[1]",
            "sensor name",
        ),
        (
            "name = \"A02\"",
            "name = \"A0{}\"",
            "groups[1]",
            "group name",
        ),
        (
            "name = \"T3\"",
            "name = \"T{}\"",
            "targets[0]",
            "target name",
        ),
        (
            "name = \"small\"",
            "name = \"sm{}\"",
            "top level",
            "scenario name",
        ),
    ];
    for (from, to, item, kind) in places {
        for (esc, what) in bad {
            let value = to.replace("{}", &format!("{esc}{forged}"));
            let text = edit(from, &value);
            let line = line_of(&text, &value);
            let err = refused(&text);
            has(
                &err,
                &[&format!("bad.toml:{line}:"), item, kind, what, "printable"],
            );
            nothing_forged(&err, forged);
            nothing_forged(&err, "[2K");
            assert!(
                !err.contains('\u{1b}') && !err.contains('\u{202e}'),
                "{err:?}"
            );
        }
    }
    // A description runs over lines, but restyles no terminal.
    accepted(&edit(
        "name = \"small\"",
        "name = \"small\"\ndescription = \"\"\"two\nlines\"\"\"",
    ));
    let err = refused(&edit(
        "name = \"small\"",
        "name = \"small\"\ndescription = \"red \\u001b[31m\"",
    ));
    has(&err, &["bad.toml:3:", "description", "escape character"]);
}

/// `sortie plan` of a scenario text into `out/` of a new folder, which it returns with
/// plan.json's text.
fn planned_json(text: &str) -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.path().join("out");
    let plan = run(&[
        "plan",
        path.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(plan.code, 0, "{}", plan.stderr);
    let json = std::fs::read_to_string(out.join("plan.json")).unwrap();
    (dir, json)
}

#[test]
fn unicode_names_keep_their_letters_in_the_files_and_ids_match_file_names() {
    let text =
        edit("name = \"P01\"", "name = \"基地一\"").replace("name = \"P02\"", "name = \"Базa-Ω\"");
    accepted(&text);
    let (dir, json) = planned_json(&text);
    let out = dir.path().join("out");
    let plan: sortie::plan::Plan = serde_json::from_str(&json).unwrap();
    let bases: Vec<&str> = plan.sorties.iter().map(|s| s.base.as_str()).collect();
    assert!(
        bases.contains(&"基地一") && bases.contains(&"Базa-Ω"),
        "{bases:?}"
    );
    for s in &plan.sorties {
        for ext in ["plan", "waypoints"] {
            let file = out.join(format!("{}.{ext}", s.id));
            assert!(file.exists(), "no {} for sortie {}", file.display(), s.id);
        }
    }
}

#[test]
fn file_name_rule_keeps_letters_and_replaces_what_file_systems_refuse() {
    use sortie::formats::flight_files::file_stem;
    assert_eq!(file_stem("基地一-FY-1-1-S1"), "基地一-FY-1-1-S1");
    assert_eq!(file_stem("Базa-Ω-FY-1-1-S1"), "Базa-Ω-FY-1-1-S1");
    assert_eq!(file_stem("a/b\\c:d*e?f\"g<h>i|j"), "a_b_c_d_e_f_g_h_i_j");
    assert_eq!(file_stem("x\u{1b}y\u{202e}z\n"), "x_y_z_");
    assert_eq!(file_stem("..hidden. "), "__hidden__");
    assert_eq!(file_stem("CON"), "_CON");
    assert_eq!(file_stem("com1.x"), "_com1.x");
    assert_eq!(file_stem("CONSOLE"), "CONSOLE");
    assert_eq!(file_stem(""), "_");
}

#[test]
fn names_are_one_name_however_their_letters_are_composed() {
    // "é" as one code point (NFC, what most keyboards type) and as e + U+0301 (what macOS file
    // names and some editors give): one name to a reader, two byte strings to a program.
    let (composed, decomposed) = ("Base-\u{e9}", "Base-e\u{301}");
    let text = edit("name = \"P01\"", &format!("name = \"{composed}\""))
        .replace("name = \"P02\"", &format!("name = \"{decomposed}\""));
    let err = refused(&text);
    has(
        &err,
        &[
            &format!("bad.toml:{}:", line_of(&text, decomposed)),
            "NFC",
            "\\u{301}",
        ],
    );
    // Alone, a decomposed name is kept composed: in plan.json and in the sortie ids (one file
    // name on every file system).
    let text = edit("name = \"P01\"", &format!("name = \"{decomposed}\""));
    accepted(&text);
    let (dir, json) = planned_json(&text);
    let out = dir.path().join("out");
    assert!(!json.contains('\u{301}'), "a decomposed name in plan.json");
    let plan: sortie::plan::Plan = serde_json::from_str(&json).unwrap();
    let ids: Vec<&str> = plan
        .sorties
        .iter()
        .filter(|s| s.base.starts_with("Base"))
        .map(|s| s.id.as_str())
        .collect();
    assert!(!ids.is_empty(), "no sortie flies from {composed}");
    for id in ids {
        assert!(id.starts_with(composed), "{id}");
        assert!(out.join(format!("{id}.plan")).exists(), "no {id}.plan");
    }
}

#[test]
fn names_that_would_share_a_file_name_are_refused_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    for (a, b, why) in [
        ("Alpha", "alpha", "differ only in case"),
        ("A/B", "A:B", "become _"),
        ("Ω", "ω", "differ only in case"),
    ] {
        let text = edit("name = \"P01\"", &format!("name = \"{a}\""))
            .replace("name = \"P02\"", &format!("name = \"{b}\""));
        let (la, lb) = (
            line_of(&text, &format!("name = \"{a}\"")),
            line_of(&text, &format!("name = \"{b}\"")),
        );
        let err = refused(&text);
        has(
            &err,
            &[
                &format!("bad.toml:{lb}:"),
                &format!("bases[1] \"{b}\""),
                &format!("bases[0] \"{a}\" (line {la})"),
                "same files",
                why,
            ],
        );
        let (plan, written) = plan_of(&text, &[]);
        assert_eq!(plan.code, 2, "{}", plan.stderr);
        assert!(!written, "a refused scenario wrote files");
        let _ = &dir;
    }
    // Sortie ids leave the dashes out of sensor names.
    let text =
        edit("name = \"S-2\"", "name = \"S1\"").replace("\"S-1\", \"S-2\"", "\"S-1\", \"S1\"");
    let err = refused(&text);
    has(
        &err,
        &[
            &format!("bad.toml:{}:", line_of(&text, "name = \"S1\"")),
            "sensors[1] \"S1\"",
            &format!(
                "sensors[0] \"S-1\" (line {})",
                line_of(&text, "name = \"S-1\"")
            ),
            "same files",
        ],
    );
    // Too long for a file name on any file system.
    let long = "基".repeat(90);
    let err = refused(&edit("name = \"P01\"", &format!("name = \"{long}\"")));
    has(&err, &["bases[0]", "fleet.FY-1", "bytes", "at most 255"]);
}

#[test]
fn invalid_utf8_names_its_byte_and_line() {
    let text = SMALL.replacen("name = \"T3\"", "name = \"T\u{1}3\"", 1);
    let offset = text.find('\u{1}').unwrap();
    let line = line_of(&text, "\u{1}");
    let mut bytes = text.into_bytes();
    bytes[offset] = 0xff;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, &bytes).unwrap();
    let out = run(&["check", path.to_str().unwrap()]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    has(
        &out.stderr,
        &[&format!(
            "bad.toml: byte {offset}: invalid UTF-8 (line {line})"
        )],
    );
}

#[test]
fn a_missing_table_is_said_to_have_no_line() {
    let text = without(
        SMALL,
        "[origin]\nlat_deg = -35.363262\nlon_deg = 149.165237\nalt_m = 584.0\n",
    );
    let err = refused(&text);
    has(&err, &["bad.toml: no [origin] table (it is required)"]);
    assert!(!err.contains("bad.toml:origin"), "{err}");
    let err = refused("name = \"empty\"\n");
    has(
        &err,
        &[
            "bad.toml: no [[airframes]] table",
            "bad.toml: no [[bases]] table",
            "bad.toml: no [[groups]] table",
            "bad.toml: no [[sensors]] table",
        ],
    );
}

#[test]
fn one_missing_brace_is_one_syntax_problem_at_its_line() {
    let text = edit(
        "fleet = { FY-1 = 2, FY-2 = 1 }",
        "fleet = { FY-1 = 2, FY-2 = 1",
    );
    let err = refused(&text);
    // The parser notices at the next key, two lines on; the message names both places.
    let line = line_of(&text, "fleet = { FY-1 = 2, FY-2 = 1\n");
    has(
        &err,
        &[
            "has 1 problem:",
            &format!("bad.toml:{}:1: TOML syntax", line + 2),
            &format!("the inline table opened at {line}:9 is not closed"),
        ],
    );
    assert_eq!(err.matches("TOML syntax").count(), 1, "{err}");
}

#[test]
fn a_file_larger_than_any_scenario_is_refused_unread() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(sortie::scenario::limits::FILE_BYTES + 1).unwrap();
    let out = run(&["check", path.to_str().unwrap()]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    has(&out.stderr, &["bad.toml: more than", "refused unread"]);
}

/// SMALL with its group A02 holding `n` targets 100 m apart on a grid.
fn with_group_of(n: usize) -> String {
    let targets: Vec<String> = (0..n)
        .map(|i| {
            format!(
                "  {{ name = \"G{i}\", x_km = {:.1}, y_km = {:.1} }},",
                20.0 + (i % 100) as f64 * 0.1,
                230.0 + (i / 100) as f64 * 0.1
            )
        })
        .collect();
    edit(
        "targets = [ { name = \"T3\", x_km = 52.0, y_km = 249.0 } ]",
        &format!("targets = [\n{}\n]", targets.join("\n")),
    )
}

#[test]
fn plan_refuses_a_group_larger_than_it_takes_unless_forced() {
    let n = sortie::scenario::limits::GROUP_TARGETS + 1;
    let text = with_group_of(n);
    let line = line_of(&text, "targets = [\n  { name = \"G0\"");
    let started = std::time::Instant::now();
    let (plan, written) = plan_of(&text, &[]);
    assert_eq!(plan.code, 2, "{}", plan.stderr);
    assert!(!written, "a refused plan wrote files");
    has(
        &plan.stderr,
        &[
            &format!("bad.toml:{line}:"),
            "groups[1] \"A02\"",
            &format!("{n} targets in one target subgroup"),
            "--force",
            "MB",
        ],
    );
    assert!(
        started.elapsed().as_secs() < 20,
        "refusing took {:?}",
        started.elapsed()
    );
    // check only warns: the scenario is valid, just large.
    let warned = accepted(&text);
    has(
        &warned,
        &["warning:", &format!("{n} targets in one target subgroup")],
    );
}

#[test]
fn plan_refuses_more_targets_in_all_than_it_takes_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.toml");
    let n = sortie::scenario::limits::PLAN_TARGETS + 1;
    let generated = run(&[
        "scenario",
        "generate",
        "--targets",
        &n.to_string(),
        "--groups",
        "400",
        "--force",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert_eq!(generated.code, 0, "{}", generated.stderr);
    let out = dir.path().join("out");
    let plan = run(&[
        "plan",
        path.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(plan.code, 2, "{}", plan.stderr);
    has(
        &plan.stderr,
        &[
            "big.toml: ",
            &format!("{n} targets in all"),
            "--force",
            "min",
        ],
    );
    assert!(!out.exists());
}

#[test]
fn generate_refuses_more_targets_than_plan_takes_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.toml");
    let started = std::time::Instant::now();
    let generated = run(&[
        "scenario",
        "generate",
        "--targets",
        "100000000",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert_eq!(generated.code, 2, "{}", generated.stderr);
    has(
        &generated.stderr,
        &["--targets 100000000", "--force", "days and", "GB"],
    );
    assert!(!path.exists());
    assert!(started.elapsed().as_secs() < 10);
    // Within the limit, the default layout is one check accepts: the front stops widening.
    let path = dir.path().join("wide.toml");
    let generated = run(&[
        "scenario",
        "generate",
        "--targets",
        "12000",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert_eq!(generated.code, 0, "{}", generated.stderr);
    let check = run(&["check", path.to_str().unwrap()]);
    assert_eq!(check.code, 0, "{}", check.stderr);
}
