//! Flight files of a plan: fly, check, then write every file or none.
//!
//! [`write_flight_files`] is the one way flight files reach a directory: it flies every sortie,
//! runs the pre-takeoff checks and writes nothing unless every mission passes; then it writes
//! each file under a temporary name and renames them into place only once all are written, so
//! a failure leaves no half-written set behind.

use super::{geojson, qgc_plan, svg, wpl};
use crate::flight::endurance::{self, Report};
use crate::flight::{self, FlightError, FlightOptions, FlownSortie};
use crate::plan::{PLAN_SCHEMA, Plan};
use std::fs;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum FormatsError {
    #[error(transparent)]
    Flight(#[from] FlightError),
    #[error("missions fail the pre-takeoff checks; nothing was written:\n{}", .0.table(false))]
    Refused(Box<Report>),
    /// Not a `#[source]`: the message says it whole, and a chain would repeat it.
    #[error("{}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{}: byte {offset}: invalid UTF-8 (line {line})", path.display())]
    NotUtf8 {
        path: PathBuf,
        offset: usize,
        line: usize,
    },
    #[error("sortie ids `{a}` and `{b}` give the same file name `{file}`")]
    NameClash { a: String, b: String, file: String },
    #[error("{}: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    /// Not a `#[source]`: the message says it whole, and a chain would repeat it.
    #[error("{}: {error}", path.display())]
    OutOfRange {
        path: PathBuf,
        error: crate::plan::ranges::RangeError,
    },
}

/// Read a `plan.json`, refusing one of another schema before reading any further, and one
/// whose numbers are out of range ([`crate::plan::ranges`]).
pub fn read_plan(path: &Path) -> Result<Plan, FormatsError> {
    parse_plan(&read_text(path)?, path)
}

/// [`read_plan`] of text already read; `path` names it in messages.
pub fn parse_plan(text: &str, path: &Path) -> Result<Plan, FormatsError> {
    let parse = |message: String| FormatsError::Parse {
        path: path.to_path_buf(),
        message,
    };
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| parse(format!("not JSON: {e}")))?;
    match value.get("schema").and_then(|s| s.as_str()) {
        Some(PLAN_SCHEMA) => {}
        Some(other) => {
            // Clipped: whatever the file holds there is echoed, a megabyte or a terminal escape.
            let shown: String = other
                .chars()
                .take(40)
                .collect::<String>()
                .escape_debug()
                .to_string();
            let more = if other.chars().count() > 40 {
                "..."
            } else {
                ""
            };
            return Err(parse(format!(
                "schema `{shown}{more}` is not `{PLAN_SCHEMA}`, the plan format this sortie reads"
            )));
        }
        None => {
            return Err(parse(format!(
                "no `schema` field: not a sortie plan (expected `{PLAN_SCHEMA}`)"
            )));
        }
    }
    // From the text, not from `value`: a value has lost the line and column an error names.
    let plan: Plan =
        serde_json::from_str(text).map_err(|e| parse(format!("not a valid plan: {e}")))?;
    // Before anything is flown from it: the missions, waits and files computed from these
    // numbers trust them.
    crate::plan::ranges::check(&plan).map_err(|error| FormatsError::OutOfRange {
        path: path.to_path_buf(),
        error,
    })?;
    Ok(plan)
}

/// A text file's contents; invalid UTF-8 is refused at its byte and line.
pub fn read_text(path: &Path) -> Result<String, FormatsError> {
    let bytes = fs::read(path).map_err(|error| FormatsError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    crate::utf8::decode(bytes).map_err(|e| FormatsError::NotUtf8 {
        path: path.to_path_buf(),
        offset: e.offset,
        line: e.line,
    })
}

/// A sortie id as a file name that means the same file on Linux, macOS and Windows. Letters
/// and digits of every script stay as written, so a file is found by the id the report shows;
/// what a file system refuses or reads otherwise becomes `_`: `/ \ : * ? " < > |`, control and
/// bidirectional-control characters, and dots and spaces at either end (a leading dot hides
/// the file, Windows drops trailing ones). A Windows device name (`CON`, `NUL`, `COM1`, ...)
/// gets a leading `_`. Nothing is shortened, so distinct ids stay distinct unless they differ
/// only where `_` replaced something, or in case (which macOS and Windows ignore); the
/// scenario loader refuses names that would make two such ids.
pub fn file_stem(sortie_id: &str) -> String {
    let unsafe_char = |c: char| {
        matches!(c, '/' | '\\' | ':' | '*' | '?' | '"' | '<' | '>' | '|')
            || crate::scenario::error::unprintable(c)
    };
    let mut chars: Vec<char> = sortie_id
        .chars()
        .map(|c| if unsafe_char(c) { '_' } else { c })
        .collect();
    let at_end = |c: &&mut char| matches!(**c, '.' | ' ');
    for c in chars.iter_mut().take_while(at_end) {
        *c = '_';
    }
    for c in chars.iter_mut().rev().take_while(at_end) {
        *c = '_';
    }
    let s: String = chars.into_iter().collect();
    // Windows takes `CON.plan` and `con .waypoints` for the console, whatever follows the dot.
    let head = s.split('.').next().unwrap_or("").trim_end().to_uppercase();
    let device = matches!(head.as_str(), "CON" | "PRN" | "AUX" | "NUL")
        || ((head.starts_with("COM") || head.starts_with("LPT"))
            && head.chars().count() == 4
            && head
                .chars()
                .nth(3)
                .is_some_and(|d| d.is_ascii_digit() || matches!(d, '¹' | '²' | '³')));
    if s.is_empty() || device {
        format!("_{s}")
    } else {
        s
    }
}

/// Fly the plan and check every mission; `Err(Refused)` when any fails.
pub fn fly_and_check(
    plan: &Plan,
    opts: &FlightOptions,
) -> Result<(Vec<FlownSortie>, Report), FormatsError> {
    let (flown, report) = fly_and_report(plan, opts)?;
    if !report.passes() {
        return Err(FormatsError::Refused(Box::new(report)));
    }
    Ok((flown, report))
}

/// Fly the plan and check every mission, passing or not.
fn fly_and_report(
    plan: &Plan,
    opts: &FlightOptions,
) -> Result<(Vec<FlownSortie>, Report), FormatsError> {
    let flown = flight::fly_plan(plan, opts)?;
    let missions: Vec<_> = flown
        .iter()
        .map(|f| (f.sortie_id.clone(), f.items.clone()))
        .collect();
    let report = endurance::check_plan(plan, &missions, opts);
    Ok((flown, report))
}

/// Fly and check a plan, write each mission's figures into it ([`endurance::record_flown`]) for
/// the plan.json the caller writes, and render its flight files whether or not its missions
/// pass, so that a rejected plan can be looked at; the caller reads the verdict off the report.
pub fn flight_files_and_checks(
    plan: &mut Plan,
    opts: &FlightOptions,
) -> Result<(Vec<(String, String)>, Report), FormatsError> {
    let (flown, report) = fly_and_report(plan, opts)?;
    endurance::record_flown(plan, &report);
    Ok((render(plan, &flown)?, report))
}

/// The files of a flown plan, as (file name, contents): per sortie `<id>.plan` and
/// `<id>.waypoints`, then `plan.geojson` and `map.svg`.
pub fn render(plan: &Plan, flown: &[FlownSortie]) -> Result<Vec<(String, String)>, FormatsError> {
    let mut files = Vec::new();
    let mut seen: std::collections::BTreeMap<String, String> = Default::default();
    for f in flown {
        let stem = file_stem(&f.sortie_id);
        if let Some(a) = seen.insert(stem.clone(), f.sortie_id.clone()) {
            return Err(FormatsError::NameClash {
                a,
                b: f.sortie_id.clone(),
                file: stem,
            });
        }
        let speed = plan
            .scenario
            .airframe(&f.airframe_type)
            .map_or(0.0, |a| a.speed.to_metres_per_second());
        files.push((format!("{stem}.plan"), qgc_plan::write(&f.items, speed)));
        files.push((format!("{stem}.waypoints"), wpl::write(&f.items)));
    }
    files.push(("plan.geojson".into(), geojson::write(plan, flown)));
    files.push(("map.svg".into(), svg::write(plan, flown)));
    Ok(files)
}

/// Fly and check a plan and render its flight files (not `plan.json`), for a caller that
/// writes them together with its own files (`sortie plan`). `Err(Refused)` when any mission
/// fails its checks.
pub fn flight_files(
    plan: &Plan,
    opts: &FlightOptions,
) -> Result<(Vec<(String, String)>, Report), FormatsError> {
    let (flown, report) = fly_and_check(plan, opts)?;
    Ok((render(&with_flown(plan, &report), &flown)?, report))
}

/// `plan` with the checked missions' figures in it, for the files that print them.
fn with_flown(plan: &Plan, report: &Report) -> Plan {
    let mut plan = plan.clone();
    endurance::record_flown(&mut plan, report);
    plan
}

/// Write `files` into `dir` all or nothing (temporary names, then renames).
pub fn write_all(dir: &Path, files: &[(String, String)]) -> Result<Vec<PathBuf>, FormatsError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |error| FormatsError::Io { path, error }
    };
    fs::create_dir_all(dir).map_err(io(dir))?;
    let mut temps = Vec::new();
    let cleanup = |temps: &[PathBuf]| {
        for t in temps {
            let _ = fs::remove_file(t);
        }
    };
    for (name, text) in files {
        let tmp = dir.join(format!(".{name}.sortie-tmp"));
        if let Err(e) = fs::write(&tmp, text) {
            cleanup(&temps);
            let _ = fs::remove_file(&tmp);
            return Err(io(&tmp)(e));
        }
        temps.push(tmp);
    }
    let mut out = Vec::new();
    for ((name, _), tmp) in files.iter().zip(&temps) {
        let dest = dir.join(name);
        if let Err(e) = fs::rename(tmp, &dest) {
            cleanup(&temps);
            return Err(io(&dest)(e));
        }
        out.push(dest);
    }
    Ok(out)
}

/// Fly, check and write every flight file of `plan` into `dir`: per sortie `<id>.plan` and
/// `<id>.waypoints`, then `plan.geojson`, `map.svg` and `plan.json` (so that `sortie validate
/// DIR` can check the directory on its own). Nothing is written when a mission fails its
/// checks ([`FormatsError::Refused`] carries the report).
pub fn write_flight_files(
    plan: &Plan,
    opts: &FlightOptions,
    dir: &Path,
) -> Result<(Vec<PathBuf>, Report), FormatsError> {
    let (mut files, report) = flight_files(plan, opts)?;
    let mut json = serde_json::to_string_pretty(plan).map_err(|e| FormatsError::Io {
        path: dir.join("plan.json"),
        error: e.into(),
    })?;
    json.push('\n');
    files.push(("plan.json".into(), json));
    Ok((write_all(dir, &files)?, report))
}
