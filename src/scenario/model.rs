//! The validated scenario: what the planner may rely on without checking again.
//!
//! Every position is already in the local plane ([`Point2`], km), every number finite and in
//! range, every name unique and every reference resolved. Only [`super::load`] builds one from
//! a file; tests and generators build them directly.

use crate::units::{Degrees, Hours, Km, KmPerHour, LatLon, Metres, Point2};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub origin: Origin,
    pub airframes: Vec<AirframeType>,
    pub sensors: Vec<Sensor>,
    /// Every target must be observed once by each of these sensors.
    pub required_sensors: Vec<String>,
    pub bases: Vec<Base>,
    pub groups: Vec<TargetGroup>,
    pub options: Options,
    /// The instant (UTC) hour 0 of the plan is: `[mission] start`. None: the plan starts when
    /// it is made.
    #[serde(
        default,
        with = "time::serde::rfc3339::option",
        skip_serializing_if = "Option::is_none"
    )]
    pub start: Option<time::OffsetDateTime>,
}

/// The geodetic anchor of the local plane. `alt` is the ground's altitude above mean sea level
/// there; it becomes the home altitude of missions and the height of the ENU plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Origin {
    pub position: LatLon,
    pub alt: Metres,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Carries a sensor and observes targets (the paper's FY-1).
    Recon,
    /// Keeps reconnaissance UAVs in communication range (the paper's FY-2).
    Relay,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AirframeType {
    pub name: String,
    pub role: Role,
    pub speed: KmPerHour,
    /// Flight time available on one sortie.
    pub endurance: Hours,
    /// Cruise altitude above home (the base), as MAVLink's relative-altitude frame takes it.
    pub altitude: Metres,
    pub turn_radius: Metres,
    /// The steepest bank the airframe flies (scenario key `max_bank_deg`): with the speed it
    /// sets the tightest turn it can fly ([`crate::flight::bank`]). Plans saved before the key
    /// existed read as the default.
    #[serde(default = "default_max_bank")]
    pub max_bank: Degrees,
    /// Communication range to a reconnaissance UAV; relays only.
    pub relay_range: Option<Km>,
}

fn default_max_bank() -> Degrees {
    crate::flight::bank::DEFAULT_MAX_BANK
}

impl AirframeType {
    /// The paper's reconnaissance UAV, FY-1: 200 km/h, 10 h, 1 500 m, 70 m turn radius.
    pub fn paper_fy1() -> Self {
        AirframeType {
            name: "FY-1".into(),
            role: Role::Recon,
            speed: KmPerHour(200.0),
            endurance: Hours(10.0),
            altitude: Metres(1500.0),
            turn_radius: Metres(70.0),
            max_bank: default_max_bank(),
            relay_range: None,
        }
    }

    /// The paper's relay UAV, FY-2: 300 km/h, 8 h, 5 000 m, 70 m turn radius, 50 km range.
    pub fn paper_fy2() -> Self {
        AirframeType {
            name: "FY-2".into(),
            role: Role::Relay,
            speed: KmPerHour(300.0),
            endurance: Hours(8.0),
            altitude: Metres(5000.0),
            turn_radius: Metres(70.0),
            max_bank: default_max_bank(),
            relay_range: Some(Km(50.0)),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum SensorKind {
    /// S-1: images a strip beside the track; a target is seen when it passes on `side`
    /// within `swath` of the track.
    SideLooking { side: Side, swath: Km },
    /// S-2: photographs a target instantly from at most `range`.
    Optical { range: Km },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensor {
    pub name: String,
    #[serde(flatten)]
    pub kind: SensorKind,
}

impl Sensor {
    /// The paper's S-1: side-looking imaging, 2 km swath on the right.
    pub fn paper_s1() -> Self {
        Sensor {
            name: "S-1".into(),
            kind: SensorKind::SideLooking {
                side: Side::Right,
                swath: Km(2.0),
            },
        }
    }

    /// The paper's S-2: an instant photograph from at most 7.5 km.
    pub fn paper_s2() -> Self {
        Sensor {
            name: "S-2".into(),
            kind: SensorKind::Optical { range: Km(7.5) },
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Base {
    pub name: String,
    pub position: Point2,
    /// Airframes owned, by airframe type name. Types the base does not own are absent.
    pub fleet: BTreeMap<String, u32>,
}

impl Base {
    pub fn owns(&self, airframe_type: &str) -> u32 {
        self.fleet.get(airframe_type).copied().unwrap_or(0)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Radar {
    pub position: Point2,
    pub radius: Km,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    pub name: String,
    pub position: Point2,
}

/// The paper's "target subgroup": targets defended by one radar station.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetGroup {
    pub name: String,
    pub radar: Radar,
    pub targets: Vec<Target>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RelayCoverage {
    /// A reconnaissance UAV needs a relay while it is inside any radar's detection radius.
    #[default]
    InRadar,
    /// ... for its whole flight.
    Always,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Options {
    pub seed: u64,
    /// Ground time between an airframe's landing and its next take-off.
    pub turnaround: Hours,
    /// Share of endurance kept in reserve by pre-takeoff checks (0.1 = 10 %).
    pub reserve_fraction: f64,
    pub relay_coverage: RelayCoverage,
    /// Refuse missions whose turns need more bank than their airframe's `max_bank` (instead of
    /// warning about them).
    #[serde(default)]
    pub strict: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            seed: 1,
            turnaround: Hours(1.0),
            reserve_fraction: 0.10,
            relay_coverage: RelayCoverage::InRadar,
            strict: false,
        }
    }
}

impl Scenario {
    pub fn airframe(&self, name: &str) -> Option<&AirframeType> {
        self.airframes.iter().find(|a| a.name == name)
    }

    pub fn sensor(&self, name: &str) -> Option<&Sensor> {
        self.sensors.iter().find(|s| s.name == name)
    }

    pub fn base(&self, name: &str) -> Option<&Base> {
        self.bases.iter().find(|b| b.name == name)
    }

    pub fn group(&self, name: &str) -> Option<&TargetGroup> {
        self.groups.iter().find(|g| g.name == name)
    }

    pub fn target_count(&self) -> usize {
        self.groups.iter().map(|g| g.targets.len()).sum()
    }

    /// Airframes of `airframe_type` owned by all bases together.
    pub fn fleet_size(&self, airframe_type: &str) -> u32 {
        self.bases.iter().map(|b| b.owns(airframe_type)).sum()
    }

    /// The local frame of this scenario's origin.
    pub fn frame(&self) -> crate::geo::LocalFrame {
        crate::geo::LocalFrame::new(self.origin.position, self.origin.alt)
    }
}
