//! The plan: the one hand-over between planning and everything after it.
//!
//! A [`Plan`] is pure data. It serialises to `plan.json`, and every later step (mission items,
//! files, validation, upload) can start from a saved one, so it carries the scenario it was
//! planned for.
//!
//! Timing: a sortie flies its `path_km` at its airframe's cruise speed from `takeoff_h`, unless
//! it carries `times_h` (one time per point of `path_km`, for loiters or waits).

use crate::scenario::{Role, Scenario};
use crate::units::{Hours, Km, LatLon, Point2};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Written into `plan.json` so that readers can refuse a plan they do not understand.
pub const PLAN_SCHEMA: &str = "sortie-plan/1";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub schema: String,
    pub seed: u64,
    pub scenario: Scenario,
    /// The paper's "target groups": clusters of target subgroups (scenario groups).
    pub clusters: Vec<Cluster>,
    pub sorties: Vec<Sortie>,
    pub totals: Totals,
    /// Readings taken and constraints that bound the plan, in words, for the report.
    #[serde(default)]
    pub notes: Vec<String>,
    /// The communication relays planned (their sorties are in `sorties`, role `relay`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relays: Option<RelaySummary>,
    /// Hour 0 of every `_h` figure, UTC: the scenario's `[mission] start`, else the time the
    /// plan was made (`sortie plan` sets it). None only in plans made before the key existed.
    #[serde(
        default,
        with = "time::serde::rfc3339::option",
        skip_serializing_if = "Option::is_none"
    )]
    pub start_utc: Option<time::OffsetDateTime>,
}

/// What the relay planning found: how many relay airframes, against which lower bound.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RelaySummary {
    /// Distinct relay airframes flown.
    pub airframes: u32,
    /// No plan can do with fewer relays in the air at once (or airframes, when a relief is
    /// unavoidable).
    pub lower_bound: u32,
    pub bound_reason: String,
    pub distance_km: Km,
    pub flight_time_h: Hours,
    /// Reconnaissance take-offs delayed so that fewer relays serve.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub delays: Vec<Delay>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Delay {
    pub sortie: String,
    pub by_h: Hours,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cluster {
    pub name: String,
    /// Scenario group names, in the order the cluster's route visits them.
    pub subgroups: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sortie {
    pub id: String,
    pub airframe_type: String,
    /// The physical airframe; the same id on two sorties means it flies twice.
    pub airframe_id: String,
    pub base: String,
    pub role: Role,
    /// The sensor carried (reconnaissance sorties), e.g. "S-1".
    pub sensor: Option<String>,
    pub takeoff_h: Hours,
    pub landing_h: Hours,
    /// The flown polyline in the local plane, base to base.
    pub path_km: Vec<Point2>,
    /// `path_km` in WGS84.
    pub path_latlon: Vec<LatLon>,
    /// Time at each point of `path_km`, when the sortie does not fly it at constant speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub times_h: Option<Vec<Hours>>,
    pub observations: Vec<Observation>,
    pub length_km: Km,
    pub time_h: Hours,
    /// Time inside any radar's detection radius (the paper's t1 for this sortie).
    pub exposure_h: Hours,
    /// Relays: which reconnaissance sortie this one covers, when.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub covers: Vec<Cover>,
    /// The sortie as its mission flies it, once the mission is built and checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flown: Option<Flown>,
}

/// A sortie as its MAVLink mission flies it: what `sortie validate` prints for it, and what
/// report.md and map.svg print. `length_km` and `time_h` of the [`Sortie`] are the planner's
/// model of the route (the local plane, the arcs it allows for); these are measured on the
/// mission's items (WGS84, every Dubins arc, climb and descent), which is what the endurance
/// check holds against the airframe.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Flown {
    /// The ground track, on WGS84, climb and descent excluded.
    pub length_km: Km,
    /// What endurance must cover: the track with climb and descent at cruise, and loiters.
    pub time_h: Hours,
    /// Endurance less its reserve, less `time_h`; negative when the mission fails its check.
    pub margin_h: Hours,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    pub target: String,
    pub sensor: String,
    /// Where on the path the observation is made; it lies on `path_km`.
    pub at_km: Point2,
    /// Distance flown from take-off to `at_km`.
    pub along_km: Km,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cover {
    pub sortie: String,
    pub from_h: Hours,
    pub to_h: Hours,
}

/// Distance, flight time and exposure are the reconnaissance sorties' (the paper's Eq. 11
/// objective); relays have their own figures in [`RelaySummary`]. Makespan and airframes
/// count every sortie.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    pub distance_km: Km,
    pub flight_time_h: Hours,
    /// Time inside radar range, reconnaissance sorties (t1).
    pub exposure_h: Hours,
    /// Time outside radar range, reconnaissance sorties (t2).
    pub outside_h: Hours,
    /// When the last airframe lands.
    pub makespan_h: Hours,
    /// Distinct physical airframes flown, by airframe type.
    pub airframes_used: BTreeMap<String, u32>,
    /// `distance_km` and `flight_time_h` as the missions fly them ([`Flown`]), once built.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flown_km: Option<Km>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flown_time_h: Option<Hours>,
}
