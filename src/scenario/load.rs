//! Reading a scenario file: TOML syntax, then each item on its own (so that one pass reports
//! every item's problems, not just the first), then the meaning (ranges, names, references).
//!
//! Every problem carries the line and column of the offending value, the item (`bases[2]
//! "P03"`) and the key. The document is parsed once into toml's spanned tree; each item is
//! deserialised from its own subtree, which keeps the spans of the original text.

use super::error::{Problem, ScenarioError};
use super::model::*;
use super::raw::*;
use crate::geo::LocalFrame;
use crate::units::{Hours, Km, KmPerHour, LatLon, Metres, Point2};
use serde::de::DeserializeOwned;
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::Path;
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

/// Load and validate the scenario at `path`.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse(&text, path)
}

/// Validate scenario `text`; `path` names it in messages and gives the default name.
pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
    let mut cx = Cx {
        text,
        problems: Vec::new(),
    };
    let scenario = match DeTable::parse_recoverable(text) {
        (_, errors) if !errors.is_empty() => {
            for e in errors {
                cx.push(
                    e.span(),
                    "TOML syntax".into(),
                    None,
                    e.message().trim().to_owned(),
                );
            }
            None
        }
        (doc, _) => build(&mut cx, doc.get_ref(), path),
    };
    match scenario {
        Some(s) if cx.problems.is_empty() => Ok(s),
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

type Value<'i> = Spanned<DeValue<'i>>;

struct Cx<'t> {
    text: &'t str,
    problems: Vec<Problem>,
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

    fn push(
        &mut self,
        span: Option<Range<usize>>,
        item: String,
        field: Option<String>,
        message: String,
    ) {
        let (line, column) = match span {
            Some(s) => {
                let (l, c) = self.line_col(s.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        self.problems.push(Problem {
            line,
            column,
            item,
            field,
            message,
        });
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
            self.bad(item, &[field], format!("must be greater than 0, found {v}"));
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
    let m = message
        .replace("expected f64", "expected a number")
        .replace("expected u64", "expected a whole number ≥ 0")
        .replace("expected u32", "expected a whole number ≥ 0")
        .replace("expected a string", "expected a string (in quotes)");
    (None, m)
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
            cx.push(
                None,
                key.into(),
                None,
                format!("is required: add at least one [[{key}]] table"),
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

/// Report names used twice within one kind of item.
fn unique(cx: &mut Cx<'_>, kind: &str, names: &[(String, &Item<'_, '_>)]) {
    let mut seen: HashMap<&str, &str> = HashMap::new();
    for (name, item) in names {
        if let Some(first) = seen.get(name.as_str()) {
            cx.bad(
                item,
                &["name"],
                format!("duplicate {kind} name \"{name}\": already used by {first}"),
            );
        } else {
            seen.insert(name, &item.label);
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
    let name = text_field(cx, "name").unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scenario".into())
    });
    let description = text_field(cx, "description").unwrap_or_default();

    // Origin first: lat/lon positions elsewhere need its frame.
    let origin = match doc.get("origin") {
        None => {
            cx.push(
                None,
                "origin".into(),
                None,
                "is required: add an [origin] table with lat_deg, lon_deg, alt_m".into(),
            );
            None
        }
        Some(v) => {
            let item = Item::new("origin".into(), v);
            cx.de::<RawOrigin>(&item, &["lat_deg", "lon_deg", "alt_m"])
                .and_then(|o| {
                    let ok = cx.latitude(&item, "lat_deg", o.lat_deg)
                        & cx.longitude(&item, "lon_deg", o.lon_deg)
                        & cx.finite(&item, "alt_m", o.alt_m);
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
    let airframes = airframes(cx, doc);
    let sensors = sensors(cx, doc);
    let required_sensors = requirements(cx, doc.get("requirements"), &sensors, &sensor_names);
    let bases = bases(cx, doc, frame.as_ref(), &airframe_names);
    let groups = groups(cx, doc, frame.as_ref());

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
    })
}

fn options(cx: &mut Cx<'_>, v: Option<&Value<'_>>) -> Option<Options> {
    let defaults = Options::default();
    let Some(v) = v else { return Some(defaults) };
    let item = Item::new("options".into(), v);
    let raw: RawOptions = cx.de(
        &item,
        &["seed", "turnaround_h", "reserve_fraction", "relay_coverage"],
    )?;
    let turnaround = raw.turnaround_h.unwrap_or(defaults.turnaround.0);
    if cx.finite(&item, "turnaround_h", turnaround) && turnaround < 0.0 {
        cx.bad(
            &item,
            &["turnaround_h"],
            format!("must be 0 or more, found {turnaround}"),
        );
    }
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
    })
}

fn airframes(cx: &mut Cx<'_>, doc: &DeTable<'_>) -> Vec<AirframeType> {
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
        let speed = cx.positive(item, "speed_kmh", a.speed_kmh);
        let endurance = cx.positive(item, "endurance_h", a.endurance_h);
        let altitude = cx.positive(item, "altitude_m", a.altitude_m);
        let radius = cx.positive(item, "turn_radius_m", a.turn_radius_m);
        let range = match (a.role, a.relay_range_km) {
            (Role::Relay, Some(r)) => Some(Km(cx.positive(item, "relay_range_km", r))),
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
        if a.name.trim().is_empty() {
            cx.bad(item, &["name"], "must not be empty");
        }
        names.push((a.name.clone(), item));
        out.push(AirframeType {
            name: a.name,
            role: a.role,
            speed: KmPerHour(speed),
            endurance: Hours(endurance),
            altitude: Metres(altitude),
            turn_radius: Metres(radius),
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
                        swath: Km(cx.positive(item, "swath_km", w)),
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
                        range: Km(cx.positive(item, "range_km", r)),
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
            out.push(Sensor { name: s.name, kind });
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
    let mut out: Vec<String> = Vec::new();
    for name in r.observe_with {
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
    for item in &items {
        let Some(b) = cx.de::<RawBase>(item, &keys) else {
            continue;
        };
        let position = cx.position(item, b.position(), frame);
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
        names.push((b.name.clone(), item));
        let fleet: BTreeMap<String, u32> = b.fleet.into_iter().filter(|(_, n)| *n > 0).collect();
        if let Some(position) = position {
            out.push(Base {
                name: b.name,
                position,
                fleet,
            });
        }
    }
    unique(cx, "base", &names);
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
                    let radius = cx.positive(&ritem, "radius_km", r.radius_km);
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
                for (ti, tv) in a.iter().enumerate() {
                    target_items.push((
                        Item::new(format!("{} {}", item.label, label("targets", ti, tv)), tv),
                        gi,
                    ));
                }
            }
        }
        if let Some(n) = &name {
            group_names.push((n.clone(), item));
        }
        heads.push((name, radar));
    }
    unique(cx, "group", &group_names);

    let mut targets: Vec<Vec<Target>> = vec![Vec::new(); items.len()];
    let mut target_names = Vec::new();
    for (titem, gi) in &target_items {
        let Some(t) = cx.de::<RawTarget>(titem, &target_keys) else {
            continue;
        };
        let position = cx.position(titem, t.position(), frame);
        target_names.push((t.name.clone(), titem));
        if let Some(position) = position {
            targets[*gi].push(Target {
                name: t.name,
                position,
            });
        }
    }
    unique(cx, "target", &target_names);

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
