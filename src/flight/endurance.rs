//! Pre-takeoff checks: can each airframe fly its mission, as the items say it will be flown?
//!
//! What is measured, from the items alone (so that a mission read back from a file is checked
//! exactly like one just built):
//! - the path: home (seq 0) → the take-off position → every NAV_WAYPOINT in order → home again
//!   when the mission ends with RTL; each leg the straight (chord) distance between the items'
//!   WGS84 positions at home altitude + their relative altitude. On the ellipsoid, not the
//!   planning plane, which under-states distances far from the origin (see [`crate::geo`]).
//!   Chords are shorter than the surface arc by L³/24R², 1 m on a 100 km leg: noise here.
//! - the climb and the descent: `altitude / sin(climb angle)` each, added on top of the path
//!   (so the ground covered while climbing counts twice: on the safe side);
//! - loiters: the seconds of every NAV_LOITER_TIME, whose radius must not be under the turn
//!   radius;
//! - at the speed the mission sets (its DO_CHANGE_SPEED; else the airframe's cruise speed);
//! - against the airframe's endurance × (1 − reserve) (scenario option `reserve_fraction`).
//!
//! Turns: at every waypoint between two legs, the turning angle θ must not exceed what a
//! polygon inscribed in a circle of the turn radius R turns with legs of the same mean length
//! m: 2·asin(m / 2R). Chord sampling needs a small allowance on top — where a chord meets a
//! straight or a chord of another length the inscribed-polygon figure is exceeded by up to
//! 1.9 % at a 5 m tolerance on a 70 m radius — so [`CHORD_ALLOWANCE`] (3 %) is granted, plus
//! the angle that 1e−7° rounding of both ends can make, ±2.5 cm over the shorter leg.

use super::FlightOptions;
use crate::geo::LocalFrame;
use crate::plan::Plan;
use crate::scenario::{AirframeType, Scenario};
use crate::units::{Hours, Km, KmPerHour, LatLon, Metres};
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame};
use std::fmt::Write;

/// Relative excess over the inscribed-polygon turn that chord sampling may need.
pub const CHORD_ALLOWANCE: f64 = 0.03;
/// Position quantisation, metres, counted at both ends of the shorter leg.
const QUANTISATION_M: f64 = 0.025;

/// A waypoint whose turn is tighter than the airframe can fly.
#[derive(Clone, Debug, PartialEq)]
pub struct TightTurn {
    pub seq: u16,
    pub angle_deg: f64,
    pub allowed_deg: f64,
    /// The radius this turn implies, m / (2 sin(θ/2)).
    pub implied_radius: Metres,
}

/// The check of one mission.
#[derive(Clone, Debug, PartialEq)]
pub struct MissionCheck {
    pub sortie: String,
    pub airframe_type: String,
    pub airframe_id: String,
    /// The path measured on WGS84, climb and descent excluded.
    pub path: Km,
    /// Climb plus descent allowance.
    pub climb: Km,
    pub speed: KmPerHour,
    /// Time spent in NAV_LOITER_TIME items.
    pub loiter: Hours,
    pub required: Hours,
    /// Endurance × (1 − reserve).
    pub available: Hours,
    pub endurance: Hours,
    pub turn_radius: Metres,
    pub tight_turns: Vec<TightTurn>,
    /// What makes the mission unreadable as a flight (no home, no take-off, ...).
    pub problems: Vec<String>,
}

impl MissionCheck {
    pub fn passes(&self) -> bool {
        self.required <= self.available && self.tight_turns.is_empty() && self.problems.is_empty()
    }
}

/// The checks of every mission of a plan.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    pub missions: Vec<MissionCheck>,
    pub reserve_fraction: f64,
}

impl Report {
    pub fn passes(&self) -> bool {
        self.missions.iter().all(MissionCheck::passes)
    }

    pub fn failures(&self) -> impl Iterator<Item = &MissionCheck> {
        self.missions.iter().filter(|m| !m.passes())
    }

    /// A table of every mission (`all`) or of the failing ones.
    pub fn table(&self, all: bool) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<16} {:<10} {:<10} {:>10} {:>11} {:>11}  verdict",
            "sortie", "airframe", "id", "path km", "required h", "available h"
        );
        for m in self.missions.iter().filter(|m| all || !m.passes()) {
            let mut verdict = Vec::new();
            if m.required > m.available {
                verdict.push(format!(
                    "needs {:.3} h, has {:.3} h ({:.3} h endurance less {:.0} % reserve)",
                    m.required.0,
                    m.available.0,
                    m.endurance.0,
                    self.reserve_fraction * 100.0
                ));
            }
            for t in m.tight_turns.iter().take(3) {
                verdict.push(format!(
                    "item {}: turns {:.1}° where {:.1}° is allowed (radius {:.1} m < {:.1} m)",
                    t.seq, t.angle_deg, t.allowed_deg, t.implied_radius.0, m.turn_radius.0
                ));
            }
            if m.tight_turns.len() > 3 {
                verdict.push(format!("and {} more tight turns", m.tight_turns.len() - 3));
            }
            verdict.extend(m.problems.iter().cloned());
            if verdict.is_empty() {
                verdict.push("ok".into());
            }
            let _ = writeln!(
                out,
                "{:<16} {:<10} {:<10} {:>10.3} {:>11.3} {:>11.3}  {}",
                m.sortie,
                m.airframe_type,
                m.airframe_id,
                m.path.0,
                m.required.0,
                m.available.0,
                verdict.join("; ")
            );
        }
        out
    }
}

fn latlon(it: &MISSION_ITEM_INT_DATA) -> LatLon {
    LatLon::new(it.x as f64 / 1e7, it.y as f64 / 1e7)
}

fn is_nav_position(it: &MISSION_ITEM_INT_DATA) -> bool {
    matches!(
        it.command,
        MavCmd::MAV_CMD_NAV_WAYPOINT
            | MavCmd::MAV_CMD_NAV_TAKEOFF
            | MavCmd::MAV_CMD_NAV_LOITER_TURNS
            | MavCmd::MAV_CMD_NAV_LOITER_TIME
            | MavCmd::MAV_CMD_NAV_LOITER_UNLIM
            | MavCmd::MAV_CMD_NAV_LAND
    ) && crate::formats::wpl::is_global(it.frame)
}

/// Check one mission (`items`, seq 0 = home) flown by an airframe of type `airframe`.
pub fn check_mission(
    sortie: &str,
    airframe_id: &str,
    airframe: &AirframeType,
    items: &[MISSION_ITEM_INT_DATA],
    reserve_fraction: f64,
    opts: &FlightOptions,
) -> MissionCheck {
    let mut problems = Vec::new();
    let home = items.first();
    let home_alt = match home {
        Some(h) if h.frame == MavFrame::MAV_FRAME_GLOBAL => h.z as f64,
        Some(h) => {
            problems.push(format!(
                "item 0 (home) is in frame {:?}, not GLOBAL (0)",
                h.frame
            ));
            h.z as f64
        }
        None => {
            problems.push("the mission has no items".into());
            0.0
        }
    };
    // (seq, position, height above the ellipsoid taken as home AMSL + relative altitude).
    let mut track: Vec<(u16, LatLon, f64)> = Vec::new();
    if let Some(h) = home {
        track.push((0, latlon(h), home_alt));
    }
    let mut speed = airframe.speed;
    let mut climb_alt: Option<f64> = None;
    let mut rtl = false;
    let mut loiter_s = 0.0;
    for it in items.iter().skip(1) {
        match it.command {
            MavCmd::MAV_CMD_NAV_LOITER_TIME => {
                loiter_s += f64::from(it.param1.max(0.0));
                let r = f64::from(it.param3.abs());
                if r > 0.0 && r < airframe.turn_radius.0 - 1e-3 {
                    problems.push(format!(
                        "item {}: loiter radius {r:.1} m is tighter than the turn radius {:.1} m",
                        it.seq, airframe.turn_radius.0
                    ));
                }
            }
            MavCmd::MAV_CMD_DO_CHANGE_SPEED if it.param2 > 0.0 => {
                speed = KmPerHour(it.param2 as f64 * 3.6);
            }
            MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH => rtl = true,
            _ => {}
        }
        if !is_nav_position(it) {
            continue;
        }
        let relative = it.frame == MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT;
        let h = if relative {
            home_alt + it.z as f64
        } else {
            it.z as f64
        };
        if it.command == MavCmd::MAV_CMD_NAV_TAKEOFF {
            climb_alt = Some(h - home_alt);
            // ArduPlane takes off where it stands; a 0/0 position means "here".
            let at = if it.x == 0 && it.y == 0 {
                track.first().map_or(latlon(it), |t| t.1)
            } else {
                latlon(it)
            };
            track.push((it.seq, at, home_alt));
        } else {
            track.push((it.seq, latlon(it), h));
        }
    }
    if climb_alt.is_none() {
        problems.push("no NAV_TAKEOFF: ArduPlane refuses an AUTO start without one".into());
    }
    if rtl && let Some(&(_, ll, _)) = track.first() {
        let h = track.last().map_or(home_alt, |t| t.2);
        track.push((u16::MAX, ll, h));
    }
    let mut path = 0.0;
    for w in track.windows(2) {
        // Horizontal legs: the climb is priced on its own below.
        let h = w[1].2.max(w[0].2);
        path += LocalFrame::chord(w[0].1, Metres(h), w[1].1, Metres(h)).0;
    }
    let alt = climb_alt.unwrap_or(airframe.altitude.0).max(0.0);
    let climb = 2.0 * alt / opts.climb_angle_deg.to_radians().sin() / 1000.0;
    let loiter = Hours(loiter_s / 3600.0);
    let required = Km(path + climb) / speed + loiter;
    let available = airframe.endurance * (1.0 - reserve_fraction);
    let tight_turns = tight_turns(&track, airframe.turn_radius.0);
    MissionCheck {
        sortie: sortie.to_owned(),
        airframe_type: airframe.name.clone(),
        airframe_id: airframe_id.to_owned(),
        path: Km(path),
        climb: Km(climb),
        speed,
        loiter,
        required,
        available,
        endurance: airframe.endurance,
        turn_radius: airframe.turn_radius,
        tight_turns,
        problems,
    }
}

/// The largest turning angle (radians) allowed between legs of lengths `l1`, `l2` (metres).
pub fn allowed_turn(l1: f64, l2: f64, radius: f64) -> f64 {
    let m = (l1 + l2) / 2.0;
    let inscribed = 2.0 * (m / (2.0 * radius)).min(1.0).asin();
    inscribed * (1.0 + CHORD_ALLOWANCE) + 2.0 * QUANTISATION_M / l1.min(l2)
}

fn tight_turns(track: &[(u16, LatLon, f64)], radius: f64) -> Vec<TightTurn> {
    let mut out = Vec::new();
    // The take-off point is track[1] (after home); turns are checked from the first leg on.
    let start = 1.min(track.len());
    let t = &track[start..];
    for i in 1..t.len().saturating_sub(1) {
        let (seq, at, h) = t[i];
        if seq == u16::MAX {
            continue;
        }
        let frame = LocalFrame::new(at, Metres(h));
        let a = frame.enu(t[i - 1].1, Metres(h));
        let b = frame.enu(t[i + 1].1, Metres(h));
        let (l1, l2) = (a.x.hypot(a.y), b.x.hypot(b.y));
        if l1 < 1e-3 || l2 < 1e-3 {
            continue;
        }
        // Incoming direction is −a, outgoing b.
        let cross = (-a.x) * b.y - (-a.y) * b.x;
        let dot = (-a.x) * b.x + (-a.y) * b.y;
        let angle = cross.atan2(dot).abs();
        let allowed = allowed_turn(l1, l2, radius);
        if angle > allowed {
            let m = (l1 + l2) / 2.0;
            out.push(TightTurn {
                seq,
                angle_deg: angle.to_degrees(),
                allowed_deg: allowed.to_degrees(),
                implied_radius: Metres(m / (2.0 * (angle / 2.0).sin())),
            });
        }
    }
    out
}

/// Check every mission of a plan; `missions` pairs each sortie id with its items.
pub fn check_plan(
    plan: &Plan,
    missions: &[(String, Vec<MISSION_ITEM_INT_DATA>)],
    opts: &FlightOptions,
) -> Report {
    check_missions(&plan.scenario, plan, missions, opts)
}

fn check_missions(
    scenario: &Scenario,
    plan: &Plan,
    missions: &[(String, Vec<MISSION_ITEM_INT_DATA>)],
    opts: &FlightOptions,
) -> Report {
    let reserve = scenario.options.reserve_fraction;
    let mut report = Report {
        missions: Vec::new(),
        reserve_fraction: reserve,
    };
    for (id, items) in missions {
        let sortie = plan.sorties.iter().find(|s| &s.id == id);
        let af = sortie.and_then(|s| scenario.airframe(&s.airframe_type));
        match (sortie, af) {
            (Some(s), Some(af)) => {
                let mut check = check_mission(id, &s.airframe_id, af, items, reserve, opts);
                // A mission whose home is not the sortie's base is the wrong file.
                if let (Some(base), Some(home)) = (scenario.base(&s.base), items.first()) {
                    let at = scenario.frame().to_latlon(base.position);
                    let h = Metres(f64::from(home.z));
                    let off = LocalFrame::chord(at, h, latlon(home), h).to_metres();
                    if off.0 > 100.0 {
                        check.problems.push(format!(
                            "home (item 0) is {:.0} m from base {}: not this sortie's mission?",
                            off.0, base.name
                        ));
                    }
                }
                report.missions.push(check);
            }
            _ => report.missions.push(MissionCheck {
                sortie: id.clone(),
                airframe_type: sortie.map_or("?".into(), |s| s.airframe_type.clone()),
                airframe_id: sortie.map_or("?".into(), |s| s.airframe_id.clone()),
                path: Km(0.0),
                climb: Km(0.0),
                speed: KmPerHour(0.0),
                loiter: Hours(0.0),
                required: Hours(0.0),
                available: Hours(0.0),
                endurance: Hours(0.0),
                turn_radius: Metres(0.0),
                tight_turns: Vec::new(),
                problems: vec![if sortie.is_none() {
                    "no sortie of this id in the plan".into()
                } else {
                    "its airframe type is not in the scenario".into()
                }],
            }),
        }
    }
    report
}
