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

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Vehicle {
    pub id: String,
    pub connect: String,
    pub sysid: u8,
}

#[derive(Debug, Error, PartialEq)]
pub enum FleetError {
    #[error("{0}")]
    Toml(String),
    #[error("vehicle {index} (`{id}`): {message}")]
    Vehicle {
        index: usize,
        id: String,
        message: String,
    },
    #[error("the fleet file lists no [[vehicle]]")]
    Empty,
}

#[derive(Deserialize)]
struct File {
    #[serde(default)]
    vehicle: Vec<Entry>,
}

#[derive(Deserialize)]
struct Entry {
    id: String,
    connect: String,
    sysid: i64,
    /// The mock launcher's start position; checked here so that a typo is refused before any
    /// process starts.
    #[serde(default)]
    home: Option<toml::Value>,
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
pub fn parse(text: &str) -> Result<Vec<Vehicle>, FleetError> {
    let file: File = toml::from_str(text).map_err(|e| FleetError::Toml(e.to_string()))?;
    if file.vehicle.is_empty() {
        return Err(FleetError::Empty);
    }
    let mut ids = HashMap::new();
    let mut endpoints = HashMap::new();
    let mut out = Vec::with_capacity(file.vehicle.len());
    for (i, e) in file.vehicle.into_iter().enumerate() {
        let index = i + 1;
        let err = |message: String| FleetError::Vehicle {
            index,
            id: e.id.clone(),
            message,
        };
        if e.id.trim().is_empty() {
            return Err(err("the id is empty".into()));
        }
        check_endpoint(&e.connect).map_err(err)?;
        if let Some(home) = &e.home {
            check_home(home).map_err(err)?;
        }
        let sysid = u8::try_from(e.sysid)
            .ok()
            .filter(|s| (1..=254).contains(s))
            .ok_or_else(|| err(format!("sysid {} is not 1..254", e.sysid)))?;
        if let Some(j) = ids.insert(e.id.clone(), index) {
            return Err(err(format!("the id is also vehicle {j}'s")));
        }
        if let Some(j) = endpoints.insert(e.connect.clone(), index) {
            return Err(err(format!("endpoint {} is also vehicle {j}'s", e.connect)));
        }
        out.push(Vehicle {
            id: e.id,
            connect: e.connect,
            sysid,
        });
    }
    Ok(out)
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
                e.starts_with("vehicle 1 (`P01-FY-1-1`): ") && e.contains(words),
                "{e}"
            );
        }
        assert_eq!(parse(""), Err(FleetError::Empty));
        assert!(matches!(
            parse("[[vehicle]]\nid = 3"),
            Err(FleetError::Toml(_))
        ));
    }
}
