//! The fleet file (TOML): which vehicle flies which sortie, and how to reach it.
//!
//! ```toml
//! [[vehicle]]
//! id = "P01-FY-1-1"                  # a sortie id (or airframe id) of the plan
//! connect = "udpin:127.0.0.1:14551"  # our (GCS) side, a `mavlink` crate connection string
//! sysid = 11
//! ```
//! `udpin:HOST:PORT` listens for a vehicle that sends to us (ArduPilot SITL's layout),
//! `udpout:HOST:PORT` reaches a vehicle that listens. Other keys are allowed and ignored here
//! (the mock launcher reads its own, e.g. `home`), so the format can grow compatibly.

use crate::limits;
use serde::Deserialize;
use std::collections::HashMap;
use thiserror::Error;
use toml::Spanned;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Vehicle {
    pub id: String,
    pub connect: String,
    pub sysid: u8,
}

/// One thing wrong with a fleet file: where, which vehicle, what.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetProblem {
    /// 1-based line of the value (or of the vehicle's table, for a missing key).
    pub line: Option<usize>,
    /// 1-based index and id (as written, empty when missing) of the vehicle.
    pub vehicle: Option<(usize, String)>,
    pub message: String,
}

impl std::fmt::Display for FleetProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(line) = self.line {
            write!(f, "{line}: ")?;
        }
        if let Some((index, id)) = &self.vehicle {
            write!(f, "vehicle {index} (`{}`): ", id.escape_debug())?;
        }
        write!(f, "{}", self.message)
    }
}

#[derive(Debug, Error, PartialEq)]
pub enum FleetError {
    #[error("{0}")]
    Toml(String),
    /// Every problem of the file, in file order.
    #[error("{}", problems.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    Problems { problems: Vec<FleetProblem> },
    #[error("the fleet file lists no [[vehicle]]")]
    Empty,
}

impl FleetError {
    /// The error as diagnostics of `path`: `FILE:LINE: vehicle N (`id`): what`, one line per
    /// problem under a count when there are several.
    pub fn in_file(&self, path: &std::path::Path) -> String {
        let file = path.display();
        match self {
            FleetError::Problems { problems } if problems.len() > 1 => {
                let mut s = format!("{file} has {} problems:", problems.len());
                for p in problems {
                    s.push_str(&format!("\n  {}", located(&file.to_string(), p)));
                }
                s
            }
            FleetError::Problems { problems } if problems.len() == 1 => {
                located(&file.to_string(), &problems[0])
            }
            e => format!("{file}: {e}"),
        }
    }
}

fn located(file: &str, p: &FleetProblem) -> String {
    match p.line {
        Some(_) => format!("{file}:{p}"),
        None => format!("{file}: {p}"),
    }
}

#[derive(Deserialize)]
struct File {
    #[serde(default)]
    vehicle: Vec<Spanned<Entry>>,
}

/// A vehicle's keys as written: each is checked on its own so that every problem is found.
#[derive(Deserialize)]
struct Entry {
    id: Option<Spanned<toml::Value>>,
    connect: Option<Spanned<toml::Value>>,
    sysid: Option<Spanned<toml::Value>>,
    /// The mock launcher's start position; checked here so that a typo is refused before any
    /// process starts.
    home: Option<Spanned<toml::Value>>,
}

/// `home = [lat, lon, alt_m]`: degrees and metres above mean sea level, within range.
fn check_home(home: &toml::Value) -> Result<(), String> {
    let shape = || "home must be [latitude, longitude, altitude m AMSL]".to_owned();
    let list = home.as_array().filter(|a| a.len() == 3).ok_or_else(shape)?;
    let mut v = [0.0; 3];
    for (slot, x) in v.iter_mut().zip(list) {
        *slot = match x {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            _ => return Err(shape()),
        };
    }
    let named = |what: &str, x: f64, range: &limits::Range| {
        range
            .check(x, "it")
            .map_err(|m| format!("home {what}: {m}"))
    };
    named("latitude", v[0], &limits::LATITUDE_DEG)?;
    named("longitude", v[1], &limits::LONGITUDE_DEG)?;
    named("altitude (AMSL)", v[2], &limits::ALTITUDE_AMSL_M)
}

/// Check a connection string: `udpin:` or `udpout:` followed by HOST:PORT.
pub fn check_endpoint(url: &str) -> Result<(), String> {
    let Some((scheme, addr)) = url.split_once(':') else {
        return Err(format!("`{url}` is not SCHEME:HOST:PORT"));
    };
    if !matches!(scheme, "udpin" | "udpout") {
        return Err(format!(
            "`{url}`: the scheme must be udpin or udpout, not `{scheme}`"
        ));
    }
    let Some((host, port)) = addr.rsplit_once(':') else {
        return Err(format!("`{url}` has no port"));
    };
    if host.is_empty() {
        return Err(format!("`{url}` has no host"));
    }
    match port.parse::<u16>() {
        Ok(p) if p > 0 => Ok(()),
        _ => Err(format!("`{url}`: port `{port}` is not 1..65535")),
    }
}

/// Parse and check a fleet file: ids, endpoints and system ids present, valid and unique.
/// Every problem is reported, not only the first.
pub fn parse(text: &str) -> Result<Vec<Vehicle>, FleetError> {
    let file: File = toml::from_str(text).map_err(|e| FleetError::Toml(e.to_string()))?;
    if file.vehicle.is_empty() {
        return Err(FleetError::Empty);
    }
    let line = |span: std::ops::Range<usize>| {
        Some(text.get(..span.start).unwrap_or(text).matches('\n').count() + 1)
    };
    let mut problems = Vec::new();
    let mut ids: HashMap<String, usize> = HashMap::new();
    let mut endpoints: HashMap<String, usize> = HashMap::new();
    let mut out = Vec::with_capacity(file.vehicle.len());
    for (i, spanned) in file.vehicle.into_iter().enumerate() {
        let index = i + 1;
        let table_line = line(spanned.span());
        let e = spanned.into_inner();
        let id_text =
            e.id.as_ref()
                .and_then(|v| v.get_ref().as_str())
                .unwrap_or_default()
                .to_owned();
        let mut problem = |at: Option<usize>, message: String| {
            problems.push(FleetProblem {
                line: at.or(table_line),
                vehicle: Some((index, id_text.clone())),
                message,
            })
        };
        let string = |key: &str, v: &Option<Spanned<toml::Value>>| match v {
            None => Err((None, format!("`{key}` is required but missing"))),
            Some(v) => match v.get_ref().as_str() {
                Some(s) => Ok((s.to_owned(), line(v.span()))),
                None => Err((
                    line(v.span()),
                    format!("`{key}` must be a string (in quotes)"),
                )),
            },
        };
        let id = match string("id", &e.id) {
            Ok((id, at)) if id.trim().is_empty() => {
                problem(at, "the id is empty".into());
                None
            }
            Ok((id, at)) => {
                if let Some(j) = ids.insert(id.clone(), index) {
                    problem(at, format!("the id is also vehicle {j}'s"));
                }
                Some(id)
            }
            Err((at, m)) => {
                problem(at, m);
                None
            }
        };
        let connect = match string("connect", &e.connect) {
            Ok((url, at)) => match check_endpoint(&url) {
                Err(m) => {
                    problem(at, m);
                    None
                }
                Ok(()) => {
                    if let Some(j) = endpoints.insert(url.clone(), index) {
                        problem(at, format!("endpoint {url} is also vehicle {j}'s"));
                    }
                    Some(url)
                }
            },
            Err((at, m)) => {
                problem(at, m);
                None
            }
        };
        let sysid = match &e.sysid {
            None => {
                problem(None, "`sysid` is required but missing".into());
                None
            }
            Some(v) => {
                let at = line(v.span());
                let n = v.get_ref().as_integer();
                match n
                    .and_then(|n| u8::try_from(n).ok())
                    .filter(|s| (1..=254).contains(s))
                {
                    Some(s) => Some(s),
                    None => {
                        let shown = n.map_or_else(|| v.get_ref().to_string(), |n| n.to_string());
                        problem(at, format!("sysid {shown} is not 1..254"));
                        None
                    }
                }
            }
        };
        if let Some(home) = &e.home
            && let Err(m) = check_home(home.get_ref())
        {
            problem(line(home.span()), m);
        }
        if let (Some(id), Some(connect), Some(sysid)) = (id, connect, sysid) {
            out.push(Vehicle { id, connect, sysid });
        }
    }
    if problems.is_empty() {
        Ok(out)
    } else {
        Err(FleetError::Problems { problems })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fleet_files_parse_and_mistakes_are_named() {
        let ok = "[[vehicle]]\nid = \"P01-FY-1-1\"\nconnect = \"udpin:127.0.0.1:14551\"\nsysid = 11\nhome = [1, 2, 3]\n\n[[vehicle]]\nid = \"B\"\nconnect = \"udpout:10.0.0.2:14550\"\nsysid = 12\n";
        let v = parse(ok).unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[0].sysid, 11);
        assert_eq!(v[1].connect, "udpout:10.0.0.2:14550");

        let dup = ok.replace("udpout:10.0.0.2:14550", "udpin:127.0.0.1:14551");
        assert!(
            parse(&dup)
                .unwrap_err()
                .to_string()
                .contains("also vehicle 1")
        );
        let bad_sysid = ok.replace("sysid = 12", "sysid = 300");
        assert!(
            parse(&bad_sysid)
                .unwrap_err()
                .to_string()
                .contains("vehicle 2 (`B`): sysid 300")
        );
        let bad_url = ok.replace("udpout:10.0.0.2:14550", "tcp:10.0.0.2:14550");
        assert!(
            parse(&bad_url)
                .unwrap_err()
                .to_string()
                .contains("udpin or udpout")
        );
        for (home, words) in [
            (
                "[95, 2, 3]",
                "home latitude: 95°; it must be finite and within -90..=90°",
            ),
            ("[1, 2, nan]", "home altitude (AMSL): NaN m"),
            ("[1, 2, -1e9]", "within -500..=39000 m"),
            ("[1, 2]", "home must be [latitude"),
        ] {
            let bad_home = ok.replace("home = [1, 2, 3]", &format!("home = {home}"));
            let e = parse(&bad_home).unwrap_err().to_string();
            assert!(
                e.starts_with("5: vehicle 1 (`P01-FY-1-1`): ") && e.contains(words),
                "{e}"
            );
        }
        assert_eq!(parse(""), Err(FleetError::Empty));
        assert!(matches!(
            parse("[[vehicle]]\nid = 3"),
            Err(FleetError::Problems { .. })
        ));
        assert!(matches!(parse("[[vehicle]"), Err(FleetError::Toml(_))));
    }

    #[test]
    fn every_problem_of_a_fleet_file_is_reported_at_once_with_its_line() {
        let text = "[[vehicle]]\nid = \"A\"\nconnect = \"tcp:1.2.3.4:5\"\nsysid = 0\n\n[[vehicle]]\nid = \"A\"\nconnect = \"udpin:127.0.0.1:14551\"\n\n[[vehicle]]\nid = 7\nconnect = \"udpin:127.0.0.1:14551\"\nsysid = 99999999999\nhome = [95, 0, 0]\n";
        let Err(FleetError::Problems { problems }) = parse(text) else {
            panic!("{:?}", parse(text));
        };
        let said: Vec<String> = problems.iter().map(ToString::to_string).collect();
        assert_eq!(
            said,
            [
                "3: vehicle 1 (`A`): `tcp:1.2.3.4:5`: the scheme must be udpin or udpout, not `tcp`",
                "4: vehicle 1 (`A`): sysid 0 is not 1..254",
                "7: vehicle 2 (`A`): the id is also vehicle 1's",
                "6: vehicle 2 (`A`): `sysid` is required but missing",
                "11: vehicle 3 (``): `id` must be a string (in quotes)",
                "12: vehicle 3 (``): endpoint udpin:127.0.0.1:14551 is also vehicle 2's",
                "13: vehicle 3 (``): sysid 99999999999 is not 1..254",
                "14: vehicle 3 (``): home latitude: 95°; it must be finite and within -90..=90°",
            ]
        );
        let shown = FleetError::Problems { problems }.in_file(std::path::Path::new("f.toml"));
        assert!(
            shown.starts_with("f.toml has 8 problems:\n  f.toml:3: vehicle 1"),
            "{shown}"
        );
    }
}
