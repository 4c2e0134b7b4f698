//! The scenario file as written: serde structs that mirror the TOML, units in the key names.
//! Nothing here is checked beyond types; [`super::load`] turns these into a [`super::Scenario`].

use super::model::{RelayCoverage, Role, Side};
use serde::Deserialize;
use std::collections::BTreeMap;

/// Keys allowed at the top level of a scenario file.
pub const TOP_LEVEL_KEYS: &[&str] = &[
    "name",
    "description",
    "origin",
    "options",
    "mission",
    "airframes",
    "sensors",
    "requirements",
    "bases",
    "groups",
];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOrigin {
    pub lat_deg: f64,
    pub lon_deg: f64,
    #[serde(default)]
    pub alt_m: f64,
}

/// `[mission]`: when hour 0 of the plan is.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawMission {
    /// RFC 3339, e.g. "2026-12-22T06:00:00Z".
    pub start: Option<String>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawOptions {
    pub seed: Option<u64>,
    pub turnaround_h: Option<f64>,
    pub reserve_fraction: Option<f64>,
    pub relay_coverage: Option<RelayCoverage>,
    pub strict: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAirframe {
    pub name: String,
    pub role: Role,
    pub speed_kmh: f64,
    pub endurance_h: f64,
    pub altitude_m: f64,
    pub turn_radius_m: f64,
    pub max_bank_deg: Option<f64>,
    pub relay_range_km: Option<f64>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum RawSensorKind {
    SideLooking,
    Optical,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSensor {
    pub name: String,
    pub kind: RawSensorKind,
    pub side: Option<Side>,
    pub swath_km: Option<f64>,
    pub range_km: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRequirements {
    pub observe_with: Vec<String>,
}

/// A position in either frame: `x_km`/`y_km` in the local plane, or `lat_deg`/`lon_deg`.
/// Flattened into the items that have one (serde's `flatten` cannot be combined with
/// `deny_unknown_fields`, so each item repeats the four keys).
pub struct RawPosition {
    pub x_km: Option<f64>,
    pub y_km: Option<f64>,
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
}

macro_rules! positioned {
    ($(#[$m:meta])* pub struct $name:ident { $(pub $f:ident : $t:ty,)* }) => {
        $(#[$m])*
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $(pub $f: $t,)*
            pub x_km: Option<f64>,
            pub y_km: Option<f64>,
            pub lat_deg: Option<f64>,
            pub lon_deg: Option<f64>,
        }
        impl $name {
            pub fn position(&self) -> RawPosition {
                RawPosition {
                    x_km: self.x_km,
                    y_km: self.y_km,
                    lat_deg: self.lat_deg,
                    lon_deg: self.lon_deg,
                }
            }
        }
    };
}

positioned! {
    pub struct RawBase {
        pub name: String,
        pub fleet: BTreeMap<String, u32>,
    }
}

positioned! {
    pub struct RawRadar {
        pub radius_km: f64,
    }
}

positioned! {
    pub struct RawTarget {
        pub name: String,
    }
}
