//! Reading a scenario file: TOML syntax, then each item on its own (so that one pass reports
//! every item's problems, not just the first), then the meaning (ranges, names, references).
//!
//! Every problem carries the line and column of the offending value, the item (`bases[2]
//! "P03"`) and the key. The document is parsed once into toml's spanned tree; each item is
//! deserialised from its own subtree, which keeps the spans of the original text.

use super::error::{Problem, ScenarioError, Warning, WarningKind, unprintable};
use super::ids;
use super::model::*;
use super::raw::*;
use crate::flight::bank;
use crate::formats::flight_files::file_stem;
use crate::geo::LocalFrame;
use crate::units::{Degrees, Hours, Km, KmPerHour, LatLon, Metres, Point2};
use serde::de::DeserializeOwned;
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

/// Physical limits: a value beyond these is a typing error or a unit mix-up, not an airframe.
/// Every check of the loader that refuses a number names its limit and why.
pub mod limits {
    /// km/h: faster than any UAV flies (the fastest jets fly about 3 500 km/h).
    pub const SPEED_KMH: f64 = 3000.0;
    /// Hours aloft on one sortie: solar and high-altitude airframes fly weeks, not months.
    pub const ENDURANCE_H: f64 = 1000.0;
    /// Cruise altitude above home, metres: above 30 km no wing finds air to fly on.
    pub const ALTITUDE_M: f64 = 30_000.0;
    /// Turn radius, metres: under a metre is no fixed wing; over 20 km is no manoeuvre.
    pub const TURN_RADIUS_M: (f64, f64) = (1.0, 20_000.0);
    /// Radar detection radius, km: the longest-range air-defence radars see about 600 km.
    pub const RADAR_RADIUS_KM: f64 = 1000.0;
    /// Relay range, km: line of sight between two airframes at 10 km is about 700 km.
    pub const RELAY_RANGE_KM: f64 = 1000.0;
    /// Sensor swath and range, km.
    pub const SENSOR_KM: f64 = 500.0;
    /// Airframes owned by all bases together.
    pub const FLEET: u64 = 10_000;
    /// Ground altitude of the origin, metres above mean sea level (Dead Sea shore to Everest).
    pub const ORIGIN_ALT_M: (f64, f64) = (-500.0, 9000.0);
    /// Distance of any position from the origin in the local plane, km: the plane is an
    /// orthographic projection, which ends at the Earth's radius and under-states surface
    /// distances by 15 % at 5 000 km.
    pub const PLANE_KM: f64 = 5000.0;
    /// Ground time between sorties, hours.
    pub const TURNAROUND_H: f64 = 1000.0;
    /// Targets in one target subgroup, for `plan` without `--force`. A subgroup is one route
    /// per sensor, whose route engine keeps an n × n table of 8-byte distances (20 000
    /// targets: 3.2 GB, as measured), and one sortie flies it, at about 15 mission items a
    /// target where MAVLink numbers 65 535 at most: beyond some 4 000 targets no mission can
    /// hold the subgroup.
    pub const GROUP_TARGETS: usize = 2000;
    /// Targets in all, for `plan` without `--force`: about 3 min and 650 MB on a 2-core
    /// machine ([`super::plan_estimate`]); the time grows faster than the count.
    pub const PLAN_TARGETS: usize = 20_000;
    /// Size of a scenario file, bytes: a target takes about 70, so this is some 900 000
    /// targets, far more than the planner takes; `check` still reads and judges such a file.
    pub const FILE_BYTES: u64 = 64 << 20;
}

/// A scenario and the doubtful things found in it.
#[derive(Clone, Debug)]
pub struct Loaded {
    pub scenario: Scenario,
    /// In file order; each names the line, the item and what is doubtful.
    pub warnings: Vec<Warning>,
}

/// Load and validate the scenario at `path`; its warnings are dropped (commands show them
/// through [`load_with_warnings`]).
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    load_with_warnings(path).map(|l| l.scenario)
}

/// Load and validate the scenario at `path`, with its warnings.
pub fn load_with_warnings(path: &Path) -> Result<Loaded, ScenarioError> {
    let read = |source| ScenarioError::Read {
        path: path.to_owned(),
        source,
    };
    // Bounded, so that a device or an enormous file is refused instead of filling memory.
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(limits::FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(read)?;
    if bytes.len() as u64 > limits::FILE_BYTES {
        return Err(ScenarioError::TooLarge {
            path: path.to_owned(),
            limit: limits::FILE_BYTES,
        });
    }
    let text = crate::utf8::decode(bytes).map_err(|e| ScenarioError::NotUtf8 {
        path: path.to_owned(),
        offset: e.offset,
        line: e.line,
    })?;
    parse_with_warnings(&text, path)
}

/// Validate scenario `text`; `path` names it in messages and gives the default name.
pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
    parse_with_warnings(text, path).map(|l| l.scenario)
}

/// [`parse`], with the scenario's warnings.
pub fn parse_with_warnings(text: &str, path: &Path) -> Result<Loaded, ScenarioError> {
    let mut cx = Cx {
        text,
        problems: Vec::new(),
        warnings: Vec::new(),
    };
    let scenario = match DeTable::parse_recoverable(text) {
        (_, errors) if !errors.is_empty() => {
            // The parser recovers after an error by guessing, and one missing `}` or `]` sets
            // off a guess per line after it: only the first error is certainly the file's.
            if let Some(e) = errors
                .iter()
                .min_by_key(|e| e.span().map_or(usize::MAX, |s| s.start))
            {
                let opened = e
                    .span()
                    .and_then(|s| unclosed_brace(text, s.start))
                    .map(|at| {
                        let (l, c) = cx.line_col(at);
                        format!("; the inline table opened at {l}:{c} is not closed")
                    })
                    .unwrap_or_default();
                cx.push(
                    e.span(),
                    "TOML syntax".into(),
                    None,
                    format!(
                        "{}{opened} (the file is read no further than its first syntax error)",
                        e.message().trim()
                    ),
                );
            }
            None
        }
        (doc, _) => build(&mut cx, doc.get_ref(), path),
    };
    match scenario {
        Some(s) if cx.problems.is_empty() => {
            let mut warnings = cx.warnings;
            warnings.sort_by_key(|w| (w.at.line.unwrap_or(usize::MAX), w.at.column.unwrap_or(0)));
            Ok(Loaded {
                scenario: s,
                warnings,
            })
        }
        _ => {
            let mut problems = cx.problems;
            problems.sort_by_key(|p| (p.line.unwrap_or(usize::MAX), p.column.unwrap_or(0)));
            Err(ScenarioError::Invalid {
                path: path.to_owned(),
                problems,
            })
        }
    }
}

/// The offset of the `{` still open at `end`, when it opened on an earlier line: an inline
/// table must close on its own line, and the parser only notices on the next one.
fn unclosed_brace(text: &str, end: usize) -> Option<usize> {
    let before = text.get(..end)?;
    let mut open: Vec<usize> = Vec::new();
    let mut chars = before.char_indices();
    while let Some((i, c)) = chars.next() {
        match c {
            '{' => open.push(i),
            '}' => {
                open.pop();
            }
            '#' => {
                chars.by_ref().find(|(_, c)| *c == '\n');
            }
            '"' | '\'' => {
                let mut escaped = false;
                for (_, d) in chars.by_ref() {
                    match d {
                        '\\' if c == '"' && !escaped => escaped = true,
                        d if d == c && !escaped => break,
                        '\n' => break,
                        _ => escaped = false,
                    }
                }
            }
            _ => {}
        }
    }
    let at = *open.last()?;
    before[at..].contains('\n').then_some(at)
}

type Value<'i> = Spanned<DeValue<'i>>;

struct Cx<'t> {
    text: &'t str,
    problems: Vec<Problem>,
    warnings: Vec<Warning>,
}

/// An item of the file being checked: its label for messages and its subtree for spans.
struct Item<'a, 'i> {
    label: String,
    value: &'a Value<'i>,
}

impl<'a, 'i> Item<'a, 'i> {
    fn new(label: String, value: &'a Value<'i>) -> Self {
        Item { label, value }
    }

    /// The span of the value at `path` inside this item, else the item's own span.
    fn span_of(&self, path: &[&str]) -> Range<usize> {
        let mut v = self.value;
        for key in path {
            match v.get_ref().get(*key) {
                Some(next) => v = next,
                None => break,
            }
        }
        v.span()
    }
}

impl Cx<'_> {
    fn line_col(&self, offset: usize) -> (usize, usize) {
        let before = &self.text[..offset.min(self.text.len())];
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, col)
    }

    fn problem(
        &self,
        span: Option<Range<usize>>,
        item: String,
        field: Option<String>,
        message: String,
    ) -> Problem {
        let (line, column) = match span {
            Some(s) => {
                let (l, c) = self.line_col(s.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        Problem {
            line,
            column,
            item,
            field,
            message,
        }
    }

    fn push(
        &mut self,
        span: Option<Range<usize>>,
        item: String,
        field: Option<String>,
        message: String,
    ) {
        let p = self.problem(span, item, field, message);
        self.problems.push(p);
    }

    /// A warning about `field` of `item`: doubtful, not wrong.
    fn warn(
        &mut self,
        kind: WarningKind,
        item: &Item<'_, '_>,
        field: &[&str],
        message: impl Into<String>,
    ) {
        let span = item.span_of(field);
        let field = (!field.is_empty()).then(|| field.join("."));
        let at = self.problem(Some(span), item.label.clone(), field, message.into());
        self.warnings.push(Warning { kind, at });
    }

    /// A problem with `field` (a key path inside `item`).
    fn bad(&mut self, item: &Item<'_, '_>, field: &[&str], message: impl Into<String>) {
        let span = item.span_of(field);
        let field = if field.is_empty() {
            None
        } else {
            Some(field.join("."))
        };
        self.push(Some(span), item.label.clone(), field, message.into());
    }

    /// Deserialise one item from its own subtree, reporting a failure against the item.
    fn de<T: DeserializeOwned>(&mut self, item: &Item<'_, '_>, allowed: &[&str]) -> Option<T> {
        match T::deserialize(ValueDeserializer::from(item.value.clone())) {
            Ok(v) => Some(v),
            Err(e) => {
                let (field, message) = explain(e.message(), allowed);
                let field = field.or_else(|| key_at(item.value, e.span()));
                let span = e.span().or(Some(item.value.span()));
                self.push(span, item.label.clone(), field, message);
                None
            }
        }
    }

    /// A name the scenario gives something (`kind`: "base", ...), at `field` of `item`: not
    /// blank, and printable text on one line, since it is echoed in messages, reports and
    /// sortie ids and becomes part of file names.
    fn name(&mut self, item: &Item<'_, '_>, field: &[&str], kind: &str, name: &str) -> bool {
        if name.trim().is_empty() {
            self.bad(item, field, format!("{kind} name must not be empty"));
            return false;
        }
        match name.chars().enumerate().find(|(_, c)| unprintable(*c)) {
            Some((i, c)) => {
                self.bad(
                    item,
                    field,
                    format!(
                        "{kind} name holds {} at character {}: a name must be printable text on one line (it is echoed in messages and reports and becomes part of file names)",
                        describe(c),
                        i + 1
                    ),
                );
                false
            }
            None => true,
        }
    }

    fn finite(&mut self, item: &Item<'_, '_>, field: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.bad(
                item,
                &[field],
                format!("must be a finite number, found {v}"),
            );
            false
        }
    }

    /// A strictly positive finite number.
    fn positive(&mut self, item: &Item<'_, '_>, field: &str, v: f64) -> f64 {
        if self.finite(item, field, v) && v <= 0.0 {
            self.bad(
                item,
                &[field],
                format!("must be greater than 0, found {}", show(v)),
            );
        }
        v
    }

    /// A number greater than 0 and at most `max` (`unit` and `why` explain the limit).
    fn positive_to(
        &mut self,
        item: &Item<'_, '_>,
        field: &str,
        v: f64,
        max: f64,
        unit: &str,
        why: &str,
    ) -> f64 {
        if v.is_finite() && v > max {
            self.bad(
                item,
                &[field],
                format!(
                    "must be at most {} {unit} ({why}), found {}",
                    show(max),
                    show(v)
                ),
            );
            return v;
        }
        self.positive(item, field, v)
    }

    /// A finite number within `lo..=hi`.
    fn within(
        &mut self,
        item: &Item<'_, '_>,
        field: &str,
        v: f64,
        (lo, hi): (f64, f64),
        unit: &str,
        why: &str,
    ) -> f64 {
        if self.finite(item, field, v) && !(lo..=hi).contains(&v) {
            self.bad(
                item,
                &[field],
                format!(
                    "must be within {}..{} {unit} ({why}), found {}",
                    show(lo),
                    show(hi),
                    show(v)
                ),
            );
        }
        v
    }

    /// Resolve a position given in either frame; `frame` is None when the origin is unusable.
    fn position(
        &mut self,
        item: &Item<'_, '_>,
        p: RawPosition,
        frame: Option<&LocalFrame>,
    ) -> Option<Point2> {
        let at = self.resolve(item, p, frame)?;
        let r = at.distance(Point2::new(0.0, 0.0)).0;
        if r > limits::PLANE_KM {
            self.bad(
                item,
                &[],
                format!(
                    "is {} km from the origin; positions must lie within {} km of it (the local plane, an orthographic projection, ends at the Earth's radius and distorts distances long before)",
                    show_km(r),
                    show(limits::PLANE_KM)
                ),
            );
            return None;
        }
        Some(at)
    }

    fn resolve(
        &mut self,
        item: &Item<'_, '_>,
        p: RawPosition,
        frame: Option<&LocalFrame>,
    ) -> Option<Point2> {
        match (p.x_km, p.y_km, p.lat_deg, p.lon_deg) {
            (Some(x), Some(y), None, None) => {
                let ok = self.finite(item, "x_km", x) & self.finite(item, "y_km", y);
                ok.then_some(Point2::new(x, y))
            }
            (None, None, Some(lat), Some(lon)) => {
                let ok = self.latitude(item, "lat_deg", lat) & self.longitude(item, "lon_deg", lon);
                match (ok, frame) {
                    (true, Some(f)) => Some(f.to_local(LatLon::new(lat, lon))),
                    _ => None,
                }
            }
            (None, None, None, None) => {
                self.bad(
                    item,
                    &[],
                    "has no position: give x_km and y_km, or lat_deg and lon_deg",
                );
                None
            }
            _ => {
                self.bad(
                    item,
                    &[],
                    "position must be either x_km and y_km (local plane) or lat_deg and lon_deg, not a mix or one of a pair",
                );
                None
            }
        }
    }

    fn latitude(&mut self, item: &Item<'_, '_>, field: &str, v: f64) -> bool {
        if !self.finite(item, field, v) {
            return false;
        }
        if !(-90.0..=90.0).contains(&v) {
            self.bad(
                item,
                &[field],
                format!("latitude must be within -90..90 degrees, found {v}"),
            );
            return false;
        }
        true
    }

    fn longitude(&mut self, item: &Item<'_, '_>, field: &str, v: f64) -> bool {
        if !self.finite(item, field, v) {
            return false;
        }
        if !(-180.0..=180.0).contains(&v) {
            self.bad(
                item,
                &[field],
                format!("longitude must be within -180..180 degrees, found {v}"),
            );
            return false;
        }
        true
    }
}

/// A character a name may not hold, for a message.
fn describe(c: char) -> String {
    let what = match c {
        '\n' => "a line feed",
        '\r' => "a carriage return",
        '\t' => "a tab",
        '\u{1b}' => "an escape character",
        '\u{7f}' => "a delete character",
        '\u{2028}' | '\u{2029}' => "a line break",
        c if c.is_control() => "a control character",
        _ => "a bidirectional text control",
    };
    format!("{what} (U+{:04X})", u32::from(c))
}

/// What planning `targets` targets takes: "about 3 min and 650 MB on a 2-core machine".
///
/// Measured with `sortie plan` of generated scenarios (40 targets a group, relays included) on
/// a 2-core machine: 4 000 targets 29 s and 143 MB, 8 000 51 s and 270 MB, 16 000 137 s and
/// 508 MB, 32 000 415 s and 963 MB. Time fits 51 s × (n / 8 000)^1.45, memory 32 kB a target.
pub fn plan_estimate(targets: usize) -> String {
    let n = targets as f64;
    format!(
        "about {} and {} on a 2-core machine",
        duration(51.0 * (n / 8000.0).powf(1.45)),
        bytes(n * 32e3)
    )
}

/// A size in bytes, to two significant figures or so: 3.2 GB.
pub fn bytes(b: f64) -> String {
    let (v, unit) = match b {
        b if b >= 1e12 => (b / 1e12, "TB"),
        b if b >= 1e9 => (b / 1e9, "GB"),
        b if b >= 1e6 => (b / 1e6, "MB"),
        b => (b / 1e3, "kB"),
    };
    if v >= 10.0 {
        format!("{v:.0} {unit}")
    } else {
        format!("{v:.1} {unit}")
    }
}

/// A duration in seconds, as a person says it: 40 s, 12 min, 3.5 h.
fn duration(s: f64) -> String {
    match s {
        s if s >= 3.0 * 86400.0 => format!("{:.0} days", s / 86400.0),
        s if s >= 5400.0 => format!("{:.1} h", s / 3600.0),
        s if s >= 90.0 => format!("{:.0} min", s / 60.0),
        s => format!("{s:.0} s"),
    }
}

/// A number as a person reads it: 1e308, not 309 digits.
fn show(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A distance in km to a tenth, or in exponent form when enormous.
fn show_km(v: f64) -> String {
    if v.abs() < 1e6 {
        format!("{v:.1}")
    } else {
        format!("{v:e}")
    }
}

/// Turn serde's wording into ours; pull out the field when serde names it.
fn explain(message: &str, allowed: &[&str]) -> (Option<String>, String) {
    let quoted = |s: &str| s.split('`').nth(1).map(str::to_owned);
    if let Some(rest) = message.strip_prefix("missing field ") {
        return (quoted(rest), "is required but missing".into());
    }
    if let Some(rest) = message.strip_prefix("unknown field ") {
        let key = quoted(rest);
        let hint = key
            .as_deref()
            .map(|k| suggestion(k, allowed))
            .unwrap_or_default();
        return (key, format!("unknown key{hint}"));
    }
    if let Some(rest) = message.strip_prefix("unknown variant ") {
        return (None, format!("unknown value {rest}"));
    }
    if let Some(m) = out_of_range(message) {
        return (None, m);
    }
    let m = message
        .replace("expected f64", "expected a number")
        .replace("expected u64", "expected a whole number ≥ 0")
        .replace("expected u32", "expected a whole number ≥ 0")
        .replace("expected a string", "expected a string (in quotes)");
    (None, m)
}

/// serde's words for a whole number that does not fit ("invalid type: integer `1e20` as i128,
/// expected u32", "invalid value: integer `-1`, expected u64"), said as what is wrong with it.
fn out_of_range(message: &str) -> Option<String> {
    let rest = message
        .strip_prefix("invalid type: integer `")
        .or_else(|| message.strip_prefix("invalid value: integer `"))?;
    let (number, tail) = rest.split_once('`')?;
    let max = if tail.contains("u8") {
        u64::from(u8::MAX)
    } else if tail.contains("u16") {
        u64::from(u16::MAX)
    } else if tail.contains("u32") {
        u64::from(u32::MAX)
    } else if tail.contains("u64") || tail.contains("as i128") {
        u64::MAX
    } else {
        return None;
    };
    Some(if number.starts_with('-') {
        format!("{number} is negative; expected a whole number ≥ 0")
    } else {
        format!("{number} is too large; expected a whole number from 0 to {max}")
    })
}

fn suggestion(key: &str, allowed: &[&str]) -> String {
    let best = allowed
        .iter()
        .map(|a| (strsim::jaro_winkler(key, a), *a))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    match best {
        Some((score, a)) if score > 0.8 => format!("; did you mean `{a}`?"),
        _ => format!("; expected one of: {}", allowed.join(", ")),
    }
}

/// The key of `table` whose value (or key) contains `span`.
fn key_at(table: &Value<'_>, span: Option<Range<usize>>) -> Option<String> {
    let span = span?;
    let t = table.get_ref().as_table()?;
    t.iter()
        .find(|(k, v)| {
            let (ks, vs) = (k.span(), v.span());
            (vs.start <= span.start && span.end <= vs.end && vs != table.span())
                || (ks.start <= span.start && span.end <= ks.end)
        })
        .map(|(k, _)| k.get_ref().to_string())
}

fn name_of(v: &Value<'_>) -> Option<String> {
    v.get_ref()
        .get("name")?
        .get_ref()
        .as_str()
        .map(str::to_owned)
}

fn label(kind: &str, i: usize, v: &Value<'_>) -> String {
    match name_of(v) {
        Some(n) => format!("{kind}[{i}] \"{n}\""),
        None => format!("{kind}[{i}]"),
    }
}

const AIRFRAME_KEYS: &[&str] = &[
    "name",
    "role",
    "speed_kmh",
    "endurance_h",
    "altitude_m",
    "turn_radius_m",
    "max_bank_deg",
    "relay_range_km",
];
const SENSOR_KEYS: &[&str] = &["name", "kind", "side", "swath_km", "range_km"];
const POS: [&str; 4] = ["x_km", "y_km", "lat_deg", "lon_deg"];
const GROUP_KEYS: &[&str] = &["name", "radar", "targets"];

/// The elements of a top-level array of tables, or a problem if it is something else.
fn array<'a, 'i>(
    cx: &mut Cx<'_>,
    doc: &'a DeTable<'i>,
    key: &str,
    required: bool,
) -> Vec<&'a Value<'i>> {
    match doc.get(key) {
        None if required => {
            // No line of the file is to blame: say so rather than point at one.
            cx.push(
                None,
                String::new(),
                None,
                format!("no [[{key}]] table (at least one is required)"),
            );
            vec![]
        }
        None => vec![],
        Some(v) => match v.get_ref().as_array() {
            Some(a) if a.iter().all(|e| e.get_ref().as_table().is_some()) => a.iter().collect(),
            _ => {
                cx.push(
                    Some(v.span()),
                    key.into(),
                    None,
                    format!("must be an array of tables, written [[{key}]]"),
                );
                vec![]
            }
        },
    }
}

/// A name as the scenario keeps it: Unicode NFC, so that "é" typed as one code point and as
/// e + combining accent is one name, one sortie id and one file name (file systems differ:
/// macOS keeps names decomposed, Linux keeps the bytes as given).
pub fn nfc(name: &str) -> String {
    use unicode_normalization::UnicodeNormalization;
    name.nfc().collect()
}

/// Report names used twice within one kind of item: the same once normalised ([`nfc`]), with
/// the code points when they are written differently.
fn unique(cx: &mut Cx<'_>, kind: &str, names: &[(String, &Item<'_, '_>)]) {
    let mut seen: HashMap<String, (&str, &str)> = HashMap::new();
    for (name, item) in names {
        let key = nfc(name);
        if let Some((raw, first)) = seen.get(&key) {
            let message = if raw == name {
                format!("duplicate {kind} name \"{name}\": already used by {first}")
            } else {
                format!(
                    "{kind} name \"{name}\" ({}) is the name of {first} ({}) written with other code points: \
                     Unicode normalisation (NFC) makes them one name, so one sortie id and one file; rename one",
                    name.escape_unicode(),
                    raw.escape_unicode()
                )
            };
            cx.bad(item, &["name"], message);
        } else {
            seen.insert(key, (name, &item.label));
        }
    }
}

fn build(cx: &mut Cx<'_>, doc: &DeTable<'_>, path: &Path) -> Option<Scenario> {
    for (key, _) in doc.iter() {
        if !TOP_LEVEL_KEYS.contains(&key.get_ref().as_ref()) {
            let hint = suggestion(key.get_ref(), TOP_LEVEL_KEYS);
            cx.push(
                Some(key.span()),
                "top level".into(),
                Some(key.get_ref().to_string()),
                format!("unknown key{hint}"),
            );
        }
    }
    let whole = Spanned::new(0..0, DeValue::Table(doc.clone()));
    let top = Item::new("top level".into(), &whole);

    let text_field = |cx: &mut Cx<'_>, key: &str| -> Option<String> {
        let v = doc.get(key)?;
        match v.get_ref().as_str() {
            Some(s) => Some(s.to_owned()),
            None => {
                cx.bad(&top, &[key], "expected a string (in quotes)");
                None
            }
        }
    };
    let name = text_field(cx, "name");
    if let Some(n) = &name {
        cx.name(&top, &["name"], "scenario", n);
    }
    let name = name.unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scenario".into())
    });
    let description = text_field(cx, "description").unwrap_or_default();
    // Free text over lines is what a description is for; only what restyles a terminal or
    // reorders text is refused.
    if let Some(c) = description
        .chars()
        .find(|c| unprintable(*c) && !matches!(c, '\n' | '\r' | '\t'))
    {
        cx.bad(
            &top,
            &["description"],
            format!("holds {}: a description is printable text", describe(c)),
        );
    }

    // Origin first: lat/lon positions elsewhere need its frame.
    let origin = match doc.get("origin") {
        None => {
            cx.push(
                None,
                String::new(),
                None,
                "no [origin] table (it is required): add one with lat_deg, lon_deg and alt_m"
                    .into(),
            );
            None
        }
        Some(v) => {
            let item = Item::new("origin".into(), v);
            cx.de::<RawOrigin>(&item, &["lat_deg", "lon_deg", "alt_m"])
                .and_then(|o| {
                    let alt = cx.within(
                        &item,
                        "alt_m",
                        o.alt_m,
                        limits::ORIGIN_ALT_M,
                        "m",
                        "ground altitude above mean sea level",
                    );
                    let ok = cx.latitude(&item, "lat_deg", o.lat_deg)
                        & cx.longitude(&item, "lon_deg", o.lon_deg)
                        & (limits::ORIGIN_ALT_M.0..=limits::ORIGIN_ALT_M.1).contains(&alt);
                    ok.then_some(Origin {
                        position: LatLon::new(o.lat_deg, o.lon_deg),
                        alt: Metres(o.alt_m),
                    })
                })
        }
    };
    let frame = origin.map(|o| LocalFrame::new(o.position, o.alt));

    // Names declared by items, even items that fail to parse: a reference to a declared name
    // is not reported again as undefined.
    let declared = |key: &str| -> Vec<String> {
        doc.get(key)
            .and_then(|v| v.get_ref().as_array())
            .map(|a| a.iter().filter_map(name_of).collect())
            .unwrap_or_default()
    };
    let (airframe_names, sensor_names) = (declared("airframes"), declared("sensors"));
    let options = options(cx, doc.get("options"));
    let start = mission_start(cx, doc.get("mission"));
    let strict = options.as_ref().is_some_and(|o| o.strict);
    let airframes = airframes(cx, doc, strict);
    let sensors = sensors(cx, doc);
    let required_sensors = requirements(cx, doc.get("requirements"), &sensors, &sensor_names);
    let bases = bases(cx, doc, frame.as_ref(), &airframe_names);
    let fleet: u64 = bases
        .iter()
        .flat_map(|b| b.fleet.values())
        .map(|&n| u64::from(n))
        .sum();
    // Over the limit, the fleet is refused already and its ids are too many to list.
    if fleet <= limits::FLEET {
        file_names(cx, doc, &bases, &sensors);
    }
    let groups = groups(cx, doc, frame.as_ref());
    plannable(cx, doc, &airframes, &bases);

    Some(Scenario {
        name,
        description,
        origin: origin?,
        airframes,
        sensors,
        required_sensors,
        bases,
        groups,
        options: options?,
        start: start?,
    })
}

/// `[mission] start`: an RFC 3339 instant, kept in UTC.
fn mission_start(cx: &mut Cx<'_>, v: Option<&Value<'_>>) -> Option<Option<time::OffsetDateTime>> {
    let Some(v) = v else { return Some(None) };
    let item = Item::new("mission".into(), v);
    let raw: super::raw::RawMission = cx.de(&item, &["start"])?;
    let Some(text) = raw.start else {
        return Some(None);
    };
    match time::OffsetDateTime::parse(&text, &time::format_description::well_known::Rfc3339) {
        Ok(t) => Some(Some(t.to_offset(time::UtcOffset::UTC))),
        Err(e) => {
            cx.bad(
                &item,
                &["start"],
                format!(
                    "\"{}\" is not an RFC 3339 date and time ({e}); write e.g. \"2026-12-22T06:00:00Z\" (UTC) or \"2026-12-22T08:00:00+02:00\"",
                    text.escape_debug()
                ),
            );
            None
        }
    }
}

/// Sortie ids are made of the base, airframe type and sensor names ([`super::ids`]) and name
/// the mission files ([`file_stem`]). Refused here, before any planning: names that would give
/// the sorties of two airframes, or of two sensors, one file on some file system, where file
/// names are compared as macOS and Windows compare them, ignoring case; and names that make
/// file names longer than file systems take.
fn file_names(cx: &mut Cx<'_>, doc: &DeTable<'_>, bases: &[Base], sensors: &[Sensor]) {
    let key = |id: &str| file_stem(id).to_lowercase();
    let why = |a: &str, b: &str| {
        if a == b {
            "the sortie ids are the same".to_string()
        } else if file_stem(a) == file_stem(b) {
            "/ \\ : * ? \" < > | and control characters become _ in file names".to_string()
        } else {
            "macOS and Windows take file names that differ only in case for one file".to_string()
        }
    };
    let sensor_items = items_of(doc, "sensors");
    let base_items = items_of(doc, "bases");
    // A name used twice is refused as a duplicate already, and says nothing about files.
    let named = |items: &'_ [Item<'_, '_>], name: &str| {
        let mut with = items
            .iter()
            .enumerate()
            .filter(|(_, i)| name_of(i.value).as_deref() == Some(name));
        match (with.next(), with.next()) {
            (Some((i, _)), None) => Some(i),
            _ => None,
        }
    };
    // The first sensor of each file-name key: its name, label and line.
    let mut tags: HashMap<String, (String, String, usize)> = HashMap::new();
    for s in sensors {
        let Some(i) = named(&sensor_items, &s.name) else {
            continue;
        };
        let item = &sensor_items[i];
        let tag = ids::sensor_tag(&s.name);
        match tags.get(&key(&tag)) {
            Some((first, label, line)) if *first != s.name => {
                let (a, b) = (
                    ids::recon("P-T-1", &s.name, 1),
                    ids::recon("P-T-1", first, 1),
                );
                let message = format!(
                    "sensor \"{}\" and {label} (line {line}) would give sorties the same files (sortie ids drop the dashes of sensor names, so both end in \"-{}\"; {}): rename one",
                    s.name,
                    ids::sensor_tag(first),
                    why(&a, &b)
                );
                cx.bad(item, &["name"], message);
            }
            Some(_) => {}
            None => {
                let line = cx.line_col(item.span_of(&["name"]).start).0;
                tags.insert(key(&tag), (s.name.clone(), item.label.clone(), line));
            }
        }
    }
    let longest_sensor = sensors
        .iter()
        .map(|s| s.name.as_str())
        .max_by_key(|n| ids::sensor_tag(n).len())
        .unwrap_or("");
    let first_sensor = sensors.first().map_or("S", |s| s.name.as_str());
    // The first airframe of each file-name key: its base, type, id, base label and line.
    let mut owners: HashMap<String, (usize, String, String, String, usize)> = HashMap::new();
    let mut reported: Vec<(usize, String, usize, String)> = Vec::new();
    for (bi, b) in bases.iter().enumerate() {
        let Some(i) = named(&base_items, &b.name) else {
            continue;
        };
        let item = &base_items[i];
        for (ty, &n) in &b.fleet {
            // Flights are numbered as they are planned; three digits leave room for any plan.
            let longest = format!(
                "{}.waypoints",
                file_stem(&ids::recon(
                    &ids::airframe(&b.name, ty, n),
                    longest_sensor,
                    999
                ))
            );
            if longest.len() > FILE_NAME_BYTES {
                cx.bad(
                    item,
                    &["fleet", ty],
                    format!(
                        "the mission files of this base's {ty} airframes would have names of {} bytes, such as \"{longest}\"; file systems take at most {FILE_NAME_BYTES}: shorten the base, airframe type or sensor names",
                        longest.len()
                    ),
                );
            }
            for k in 1..=n {
                let id = ids::airframe(&b.name, ty, k);
                match owners.get(&key(&id)) {
                    Some((fb, fty, fid, label, line)) if (*fb, fty.as_str()) != (bi, ty) => {
                        let pair = (*fb, fty.clone(), bi, ty.clone());
                        if reported.contains(&pair) {
                            continue;
                        }
                        let (a, b) = (
                            ids::recon(&id, first_sensor, 1),
                            ids::recon(fid, first_sensor, 1),
                        );
                        let message = format!(
                            "airframe {id} of this base and airframe {fid} of {label} (line {line}) would write their sorties to the same files, such as \"{}.plan\" ({}): rename a base or an airframe type",
                            file_stem(&ids::recon(fid, first_sensor, 1)),
                            why(&a, &b)
                        );
                        cx.bad(item, &["name"], message);
                        reported.push(pair);
                    }
                    Some(_) => {}
                    None => {
                        let line = cx.line_col(item.span_of(&["name"]).start).0;
                        owners.insert(key(&id), (bi, ty.clone(), id, item.label.clone(), line));
                    }
                }
            }
        }
    }
}

/// The longest file name, in bytes, that Linux, macOS and Windows file systems all take.
const FILE_NAME_BYTES: usize = 255;

/// What the planner cannot do without: a sensor, a reconnaissance airframe type and a base that
/// owns one; and what it plans only with `--no-relays` when missing: a relay airframe.
fn plannable(cx: &mut Cx<'_>, doc: &DeTable<'_>, airframes: &[AirframeType], bases: &[Base]) {
    let why = "add one (name, kind = \"side-looking\" or \"optical\", ...); without a sensor no target can be observed";
    match doc.get("sensors") {
        None => cx.push(
            None,
            String::new(),
            None,
            format!("no [[sensors]] table (at least one is required): {why}"),
        ),
        Some(v) if v.get_ref().as_array().is_some_and(|a| a.is_empty()) => cx.push(
            Some(v.span()),
            "sensors".into(),
            None,
            format!("is empty (at least one is required): {why}"),
        ),
        Some(_) => {}
    }
    let airframe_items = items_of(doc, "airframes");
    let base_items = items_of(doc, "bases");
    // Only judged once every airframe type and base was read: a type that failed to parse may
    // be the recon type, a base that failed may own it.
    let all_airframes = airframes.len() == airframe_items.len();
    let all_bases = bases.len() == base_items.len();
    let recon: Vec<&str> = airframes
        .iter()
        .filter(|a| a.role == Role::Recon)
        .map(|a| a.name.as_str())
        .collect();
    if all_airframes && recon.is_empty() {
        if let Some(first) = airframe_items.first() {
            cx.bad(
                first,
                &["role"],
                "no airframe type has role = \"recon\": nothing would observe the targets",
            );
        }
        return;
    }
    let owned = |names: &[&str]| -> u32 {
        bases
            .iter()
            .map(|b| names.iter().map(|t| b.owns(t)).sum::<u32>())
            .sum()
    };
    if all_airframes && all_bases && owned(&recon) == 0 {
        if let Some(first) = base_items.first() {
            cx.bad(
                first,
                &["fleet"],
                format!(
                    "no base owns a reconnaissance airframe ({}): nothing would fly; add one to a fleet, e.g. fleet = {{ {} = 2 }}",
                    recon.join(", "),
                    recon[0]
                ),
            );
        }
        return;
    }
    let relay: Vec<&str> = airframes
        .iter()
        .filter(|a| a.role == Role::Relay)
        .map(|a| a.name.as_str())
        .collect();
    if all_airframes && all_bases {
        let why = "reconnaissance sorties inside radar range need one, so plan only succeeds with --no-relays";
        if relay.is_empty() {
            if let Some(first) = airframe_items.first() {
                cx.warn(
                    WarningKind::NoRelay,
                    first,
                    &["role"],
                    format!("no airframe type has role = \"relay\": {why}"),
                );
            }
        } else if owned(&relay) == 0
            && let Some(first) = base_items.first()
        {
            cx.warn(
                WarningKind::NoRelay,
                first,
                &["fleet"],
                format!(
                    "no base owns a relay airframe ({}): {why}",
                    relay.join(", ")
                ),
            );
        }
    }
}

/// The tables of a top-level array, labelled as the loader labels them.
fn items_of<'a, 'i>(doc: &'a DeTable<'i>, key: &str) -> Vec<Item<'a, 'i>> {
    doc.get(key)
        .and_then(|v| v.get_ref().as_array())
        .map(|a| {
            a.iter()
                .enumerate()
                .map(|(i, v)| Item::new(label(key, i, v), v))
                .collect()
        })
        .unwrap_or_default()
}

fn options(cx: &mut Cx<'_>, v: Option<&Value<'_>>) -> Option<Options> {
    let defaults = Options::default();
    let Some(v) = v else { return Some(defaults) };
    let item = Item::new("options".into(), v);
    let raw: RawOptions = cx.de(
        &item,
        &[
            "seed",
            "turnaround_h",
            "reserve_fraction",
            "relay_coverage",
            "strict",
        ],
    )?;
    let turnaround = raw.turnaround_h.unwrap_or(defaults.turnaround.0);
    cx.within(
        &item,
        "turnaround_h",
        turnaround,
        (0.0, limits::TURNAROUND_H),
        "h",
        "ground time between sorties",
    );
    let reserve = raw.reserve_fraction.unwrap_or(defaults.reserve_fraction);
    if cx.finite(&item, "reserve_fraction", reserve) && !(0.0..1.0).contains(&reserve) {
        cx.bad(
            &item,
            &["reserve_fraction"],
            format!("must be at least 0 and below 1 (0.1 = 10 %), found {reserve}"),
        );
    }
    Some(Options {
        seed: raw.seed.unwrap_or(defaults.seed),
        turnaround: Hours(turnaround),
        reserve_fraction: reserve,
        relay_coverage: raw.relay_coverage.unwrap_or(defaults.relay_coverage),
        strict: raw.strict.unwrap_or(defaults.strict),
    })
}

fn airframes(cx: &mut Cx<'_>, doc: &DeTable<'_>, strict: bool) -> Vec<AirframeType> {
    let mut out = Vec::new();
    let mut names = Vec::new();
    let elems = array(cx, doc, "airframes", true);
    let items: Vec<Item<'_, '_>> = elems
        .iter()
        .enumerate()
        .map(|(i, v)| Item::new(label("airframes", i, v), v))
        .collect();
    for item in &items {
        let Some(a) = cx.de::<RawAirframe>(item, AIRFRAME_KEYS) else {
            continue;
        };
        let speed = cx.positive_to(
            item,
            "speed_kmh",
            a.speed_kmh,
            limits::SPEED_KMH,
            "km/h",
            "faster than any UAV flies",
        );
        let endurance = cx.positive_to(
            item,
            "endurance_h",
            a.endurance_h,
            limits::ENDURANCE_H,
            "h",
            "longer than any airframe stays aloft",
        );
        let altitude = cx.positive_to(
            item,
            "altitude_m",
            a.altitude_m,
            limits::ALTITUDE_M,
            "m",
            "above where wings find air",
        );
        let radius = cx.positive(item, "turn_radius_m", a.turn_radius_m);
        if radius > 0.0 {
            cx.within(
                item,
                "turn_radius_m",
                radius,
                limits::TURN_RADIUS_M,
                "m",
                "a fixed wing's turn",
            );
        }
        let max_bank = match a.max_bank_deg {
            Some(b) => cx.positive_to(
                item,
                "max_bank_deg",
                b,
                bank::MAX_BANK_LIMIT.0,
                "degrees",
                "no fixed wing holds a steeper level turn",
            ),
            None => bank::DEFAULT_MAX_BANK.0,
        };
        let flyable = |v: f64, (lo, hi): (f64, f64)| v.is_finite() && lo < v && v <= hi;
        if flyable(speed, (0.0, limits::SPEED_KMH))
            && flyable(
                radius,
                (limits::TURN_RADIUS_M.0 - 1e-9, limits::TURN_RADIUS_M.1),
            )
            && flyable(max_bank, (0.0, bank::MAX_BANK_LIMIT.0))
        {
            let (speed, radius, max_bank) = (KmPerHour(speed), Metres(radius), Degrees(max_bank));
            let need = bank::bank_for_turn(radius, speed);
            if need.angle > max_bank {
                let strictly = if strict {
                    "; strict = true: plan and validate refuse missions that fly it"
                } else {
                    ""
                };
                cx.warn(
                    WarningKind::Bank,
                    item,
                    &["turn_radius_m"],
                    format!(
                        "at cruise speed: {} (raise turn_radius_m, or max_bank_deg if the airframe banks steeper){strictly}",
                        bank::shortfall(radius, speed, need, max_bank)
                    ),
                );
            }
        }
        let range = match (a.role, a.relay_range_km) {
            (Role::Relay, Some(r)) => Some(Km(cx.positive_to(
                item,
                "relay_range_km",
                r,
                limits::RELAY_RANGE_KM,
                "km",
                "beyond line of sight between airframes",
            ))),
            (Role::Relay, None) => {
                cx.bad(
                    item,
                    &[],
                    "a relay airframe needs relay_range_km (its communication range)",
                );
                None
            }
            (Role::Recon, Some(_)) => {
                cx.bad(
                    item,
                    &["relay_range_km"],
                    "only relay airframes have a relay range (role = \"relay\")",
                );
                None
            }
            (Role::Recon, None) => None,
        };
        cx.name(item, &["name"], "airframe type", &a.name);
        names.push((a.name.clone(), item));
        out.push(AirframeType {
            name: nfc(&a.name),
            role: a.role,
            speed: KmPerHour(speed),
            endurance: Hours(endurance),
            altitude: Metres(altitude),
            turn_radius: Metres(radius),
            max_bank: Degrees(max_bank),
            relay_range: range,
        });
    }
    unique(cx, "airframe type", &names);
    out
}

fn sensors(cx: &mut Cx<'_>, doc: &DeTable<'_>) -> Vec<Sensor> {
    let mut out = Vec::new();
    let mut names = Vec::new();
    let elems = array(cx, doc, "sensors", false);
    let items: Vec<Item<'_, '_>> = elems
        .iter()
        .enumerate()
        .map(|(i, v)| Item::new(label("sensors", i, v), v))
        .collect();
    for item in &items {
        let Some(s) = cx.de::<RawSensor>(item, SENSOR_KEYS) else {
            continue;
        };
        cx.name(item, &["name"], "sensor", &s.name);
        let kind = match s.kind {
            RawSensorKind::SideLooking => {
                if s.range_km.is_some() {
                    cx.bad(
                        item,
                        &["range_km"],
                        "a side-looking sensor has swath_km, not range_km",
                    );
                }
                match (s.side, s.swath_km) {
                    (Some(side), Some(w)) => Some(SensorKind::SideLooking {
                        side,
                        swath: Km(cx.positive_to(
                            item,
                            "swath_km",
                            w,
                            limits::SENSOR_KM,
                            "km",
                            "wider than any imaging strip",
                        )),
                    }),
                    _ => {
                        cx.bad(
                            item,
                            &[],
                            "a side-looking sensor needs side (\"left\" or \"right\") and swath_km",
                        );
                        None
                    }
                }
            }
            RawSensorKind::Optical => {
                if s.side.is_some() || s.swath_km.is_some() {
                    cx.bad(item, &[], "an optical sensor has range_km only (side and swath_km are for side-looking sensors)");
                }
                match s.range_km {
                    Some(r) => Some(SensorKind::Optical {
                        range: Km(cx.positive_to(
                            item,
                            "range_km",
                            r,
                            limits::SENSOR_KM,
                            "km",
                            "farther than any camera sees",
                        )),
                    }),
                    None => {
                        cx.bad(item, &[], "an optical sensor needs range_km");
                        None
                    }
                }
            }
        };
        names.push((s.name.clone(), item));
        if let Some(kind) = kind {
            out.push(Sensor {
                name: nfc(&s.name),
                kind,
            });
        }
    }
    unique(cx, "sensor", &names);
    out
}

fn requirements(
    cx: &mut Cx<'_>,
    v: Option<&Value<'_>>,
    sensors: &[Sensor],
    declared: &[String],
) -> Vec<String> {
    let Some(v) = v else {
        return sensors.iter().map(|s| s.name.clone()).collect();
    };
    let item = Item::new("requirements".into(), v);
    let Some(r) = cx.de::<RawRequirements>(&item, &["observe_with"]) else {
        return vec![];
    };
    if r.observe_with.is_empty() {
        cx.bad(
            &item,
            &["observe_with"],
            "is empty: name the sensors every target must be observed with, e.g. observe_with = [\"S-1\", \"S-2\"]",
        );
    }
    let mut out: Vec<String> = Vec::new();
    for name in r.observe_with.iter().map(|n| nfc(n)) {
        if !declared.contains(&name) {
            let defined: Vec<&str> = declared.iter().map(String::as_str).collect();
            cx.bad(
                &item,
                &["observe_with"],
                format!(
                    "sensor \"{name}\" is not defined (defined: {})",
                    list(&defined)
                ),
            );
        } else if out.contains(&name) {
            cx.bad(
                &item,
                &["observe_with"],
                format!("sensor \"{name}\" is listed twice"),
            );
        } else {
            out.push(name);
        }
    }
    out
}

fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

fn bases(
    cx: &mut Cx<'_>,
    doc: &DeTable<'_>,
    frame: Option<&LocalFrame>,
    airframes: &[String],
) -> Vec<Base> {
    let mut out = Vec::new();
    let mut names = Vec::new();
    let elems = array(cx, doc, "bases", true);
    let items: Vec<Item<'_, '_>> = elems
        .iter()
        .enumerate()
        .map(|(i, v)| Item::new(label("bases", i, v), v))
        .collect();
    let keys: Vec<&str> = ["name", "fleet"].into_iter().chain(POS).collect();
    let defined: Vec<&str> = airframes.iter().map(String::as_str).collect();
    // (count, airframe type, base item index) of every fleet entry, for the total's limit.
    let mut owned: Vec<(u64, String, usize)> = Vec::new();
    for (bi, item) in items.iter().enumerate() {
        let Some(b) = cx.de::<RawBase>(item, &keys) else {
            continue;
        };
        cx.name(item, &["name"], "base", &b.name);
        let position = cx.position(item, b.position(), frame);
        // Fleet keys name airframe types: normalised as the types' names are.
        let mut b = b;
        b.fleet = b.fleet.into_iter().map(|(k, n)| (nfc(&k), n)).collect();
        for ty in b.fleet.keys() {
            if !defined.contains(&ty.as_str()) {
                cx.bad(
                    item,
                    &["fleet", ty],
                    format!(
                        "airframe type \"{ty}\" is not defined (defined: {})",
                        list(&defined)
                    ),
                );
            }
        }
        for (ty, n) in &b.fleet {
            owned.push((u64::from(*n), ty.clone(), bi));
        }
        names.push((b.name.clone(), item));
        let fleet: BTreeMap<String, u32> = b.fleet.into_iter().filter(|(_, n)| *n > 0).collect();
        if let Some(position) = position {
            out.push(Base {
                name: nfc(&b.name),
                position,
                fleet,
            });
        }
    }
    unique(cx, "base", &names);
    let total: u64 = owned.iter().map(|o| o.0).sum();
    if total > limits::FLEET
        && let Some((n, ty, i)) = owned.iter().max_by_key(|o| o.0)
    {
        cx.bad(
            &items[*i],
            &["fleet", ty],
            format!(
                "{n} × {ty}: the bases own {total} airframes in all; at most {} are planned for",
                limits::FLEET
            ),
        );
    }
    out
}

fn groups(cx: &mut Cx<'_>, doc: &DeTable<'_>, frame: Option<&LocalFrame>) -> Vec<TargetGroup> {
    let mut out = Vec::new();
    let mut group_names = Vec::new();
    let elems = array(cx, doc, "groups", true);
    let items: Vec<Item<'_, '_>> = elems
        .iter()
        .enumerate()
        .map(|(i, v)| Item::new(label("groups", i, v), v))
        .collect();
    let radar_keys: Vec<&str> = ["radius_km"].into_iter().chain(POS).collect();
    let target_keys: Vec<&str> = ["name"].into_iter().chain(POS).collect();
    // Target items live inside group items; collect them all so names are checked across groups.
    let mut target_items: Vec<(Item<'_, '_>, usize)> = Vec::new();
    let mut heads = Vec::new();
    for (gi, item) in items.iter().enumerate() {
        if let Some(t) = item.value.get_ref().as_table() {
            for (k, _) in t.iter() {
                if !GROUP_KEYS.contains(&k.get_ref().as_ref()) {
                    let hint = suggestion(k.get_ref(), GROUP_KEYS);
                    cx.bad(item, &[k.get_ref()], format!("unknown key{hint}"));
                }
            }
        }
        let name = match item
            .value
            .get_ref()
            .get("name")
            .map(|v| v.get_ref().as_str())
        {
            Some(Some(n)) => Some(n.to_owned()),
            Some(None) => {
                cx.bad(item, &["name"], "expected a string (in quotes)");
                None
            }
            None => {
                cx.bad(item, &["name"], "is required but missing");
                None
            }
        };
        let radar = match item.value.get_ref().get("radar") {
            None => {
                cx.bad(
                    item,
                    &["radar"],
                    "is required but missing: radar = { x_km = ..., y_km = ..., radius_km = ... }",
                );
                None
            }
            Some(rv) => {
                let ritem = Item::new(format!("{} radar", item.label), rv);
                cx.de::<RawRadar>(&ritem, &radar_keys).and_then(|r| {
                    let radius = cx.positive_to(
                        &ritem,
                        "radius_km",
                        r.radius_km,
                        limits::RADAR_RADIUS_KM,
                        "km",
                        "farther than any air-defence radar sees",
                    );
                    cx.position(&ritem, r.position(), frame)
                        .map(|position| Radar {
                            position,
                            radius: Km(radius),
                        })
                })
            }
        };
        match item
            .value
            .get_ref()
            .get("targets")
            .map(|v| (v, v.get_ref().as_array()))
        {
            None => cx.bad(
                item,
                &[],
                "has no targets: add targets = [ { name = ..., x_km = ..., y_km = ... }, ... ]",
            ),
            Some((v, None)) => cx.push(
                Some(v.span()),
                item.label.clone(),
                Some("targets".into()),
                "must be an array of tables".into(),
            ),
            Some((v, Some(a))) if a.is_empty() => {
                cx.push(
                    Some(v.span()),
                    item.label.clone(),
                    Some("targets".into()),
                    "has no targets: a group needs at least one".into(),
                );
            }
            Some((_, Some(a))) => {
                if a.len() > limits::GROUP_TARGETS {
                    let n = a.len() as f64;
                    cx.warn(
                        WarningKind::Size,
                        item,
                        &["targets"],
                        format!(
                            "{} targets in one target subgroup: plan takes at most {} in a subgroup without --force (its route keeps an n × n distance table, {} here, and its sortie would fly some {} mission items, where MAVLink numbers 65 535 at most)",
                            a.len(),
                            limits::GROUP_TARGETS,
                            bytes(8.0 * n * n),
                            15 * a.len()
                        ),
                    );
                }
                for (ti, tv) in a.iter().enumerate() {
                    target_items.push((
                        Item::new(format!("{} {}", item.label, label("targets", ti, tv)), tv),
                        gi,
                    ));
                }
            }
        }
        if let Some(n) = &name {
            cx.name(item, &["name"], "group", n);
            group_names.push((n.clone(), item));
        }
        heads.push((name.map(|n| nfc(&n)), radar));
    }
    unique(cx, "group", &group_names);

    let mut targets: Vec<Vec<Target>> = vec![Vec::new(); items.len()];
    let mut target_names = Vec::new();
    for (titem, gi) in &target_items {
        let Some(t) = cx.de::<RawTarget>(titem, &target_keys) else {
            continue;
        };
        cx.name(titem, &["name"], "target", &t.name);
        let position = cx.position(titem, t.position(), frame);
        if let (Some(at), (Some(group), Some(radar))) = (position, &heads[*gi]) {
            let d = at.distance(radar.position).0;
            if d > radar.radius.0 {
                cx.warn(
                    WarningKind::OutsideRadar,
                    titem,
                    &[],
                    format!(
                        "target \"{}\" is {} km from the radar of group \"{group}\", beyond its {} km range: is it in the right group, or the radar's radius_km right?",
                        t.name,
                        show_km(d),
                        radar.radius.0
                    ),
                );
            }
        }
        target_names.push((t.name.clone(), titem));
        if let Some(position) = position {
            targets[*gi].push(Target {
                name: nfc(&t.name),
                position,
            });
        }
    }
    unique(cx, "target", &target_names);
    let total = target_items.len();
    if total > limits::PLAN_TARGETS {
        let at = cx.problem(
            None,
            String::new(),
            None,
            format!(
                "{total} targets in all: plan takes at most {} without --force (planning them would take {})",
                limits::PLAN_TARGETS,
                plan_estimate(total)
            ),
        );
        cx.warnings.push(Warning {
            kind: WarningKind::Size,
            at,
        });
    }

    for ((name, radar), targets) in heads.into_iter().zip(targets) {
        if let (Some(name), Some(radar)) = (name, radar) {
            out.push(TargetGroup {
                name,
                radar,
                targets,
            });
        }
    }
    out
}
