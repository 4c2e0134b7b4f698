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
//! Bank: the turn radius the mission is drawn at must be one the airframe can fly at the
//! mission's speed within its bank limit ([`super::bank`]); a turn that needs more is a warning,
//! and a failure when the scenario's options say `strict = true`.
//!
//! Missions read back from a vehicle come in the vehicle's own dialect, and are checked the
//! same: frames 5 and 6 (GLOBAL_INT, GLOBAL_RELATIVE_ALT_INT) are frames 0 and 3 with integer
//! coordinates; ArduPilot keeps only a loiter's direction and returns NAV_LOITER_TIME's radius
//! (param3) as ±1, so a radius of 1 m or less is a direction, not a radius; and home (item 0)
//! is wherever the vehicle put it.
//!
//! Turns: at every waypoint between two legs, the turning angle θ must not exceed what a
//! polygon inscribed in a circle of the turn radius R turns with legs of the same mean length
//! m: 2·asin(m / 2R). Chord sampling needs a small allowance on top — where a chord meets a
//! straight or a chord of another length the inscribed-polygon figure is exceeded by up to
//! 1.9 % at a 5 m tolerance on a 70 m radius — so [`CHORD_ALLOWANCE`] (3 %) is granted, plus
//! the angle that 1e−7° rounding of both ends can make, ±2.5 cm over the shorter leg.

use super::FlightOptions;
use super::bank::{self, Bank};
use crate::formats::items;
use crate::geo::LocalFrame;
use crate::limits::SPEED_DEFAULT;
use crate::plan::Plan;
use crate::scenario::{AirframeType, Options, Scenario};
use crate::units::{Degrees, Hours, Km, KmPerHour, LatLon, Metres};
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd};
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

/// What the checks need to know of the airframe that flies a mission.
#[derive(Clone, Debug, PartialEq)]
pub struct AirframeLimits {
    /// The airframe type, for messages.
    pub airframe_type: String,
    /// The speed flown where the mission sets none (no DO_CHANGE_SPEED).
    pub cruise: KmPerHour,
    /// Flight time available on one sortie, before the reserve.
    pub endurance: Hours,
    /// The tightest turn the mission may fly: its turns and loiters are checked against it.
    pub turn_radius: Metres,
    /// The steepest bank the airframe flies.
    pub max_bank: Degrees,
}

impl From<&AirframeType> for AirframeLimits {
    fn from(a: &AirframeType) -> Self {
        AirframeLimits {
            airframe_type: a.name.clone(),
            cruise: a.speed,
            endurance: a.endurance,
            turn_radius: a.turn_radius,
            max_bank: a.max_bank,
        }
    }
}

/// How strictly missions are checked.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckOptions {
    /// Share of endurance kept in reserve (0.1 = 10 %).
    pub reserve_fraction: f64,
    /// A turn that needs more bank than the airframe's limit fails the mission (else it is a
    /// warning).
    pub strict: bool,
    /// Climb and descent angle, degrees, for the climb counted against endurance.
    pub climb_angle_deg: f64,
}

impl CheckOptions {
    /// The checks a scenario's options ask for, at `flight`'s climb angle.
    pub fn of(options: &Options, flight: &FlightOptions) -> Self {
        CheckOptions {
            reserve_fraction: options.reserve_fraction,
            strict: options.strict,
            climb_angle_deg: flight.climb_angle_deg,
        }
    }
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions::of(&Options::default(), &FlightOptions::default())
    }
}

/// The bank a mission's turns need: at its turn radius and the fastest speed it flies.
#[derive(Clone, Debug, PartialEq)]
pub struct BankCheck {
    pub radius: Metres,
    pub speed: KmPerHour,
    pub need: Bank,
    pub max_bank: Degrees,
}

impl BankCheck {
    pub fn exceeded(&self) -> bool {
        self.need.angle > self.max_bank
    }

    /// "70 m at 55.6 m/s needs a 77.5° bank (4.6 g); max_bank_deg is 45: ..." when exceeded.
    pub fn shortfall(&self) -> Option<String> {
        self.exceeded()
            .then(|| bank::shortfall(self.radius, self.speed, self.need, self.max_bank))
    }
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
    /// The bank the turns need; `None` when there is no airframe to ask.
    pub bank: Option<BankCheck>,
    /// Whether a bank beyond the limit fails the mission.
    pub strict: bool,
    /// What makes the mission unreadable as a flight (no home, no take-off, ...).
    pub problems: Vec<String>,
}

impl MissionCheck {
    pub fn passes(&self) -> bool {
        self.required <= self.available
            && self.tight_turns.is_empty()
            && self.problems.is_empty()
            && !(self.strict && self.bank_exceeded())
    }

    pub fn bank_exceeded(&self) -> bool {
        self.bank.as_ref().is_some_and(BankCheck::exceeded)
    }

    /// Why the mission fails, one reason a line (empty when it passes); `reserve_fraction` for
    /// the wording of an endurance shortfall.
    pub fn reasons(&self, reserve_fraction: f64) -> Vec<String> {
        let mut out = Vec::new();
        if self.required > self.available {
            out.push(format!(
                "needs {:.3} h, has {:.3} h ({:.3} h endurance less {:.0} % reserve)",
                self.required.0,
                self.available.0,
                self.endurance.0,
                reserve_fraction * 100.0
            ));
        }
        for t in self.tight_turns.iter().take(3) {
            out.push(format!(
                "item {}: turns {:.1}° where {:.1}° is allowed (radius {:.1} m < {:.1} m)",
                t.seq, t.angle_deg, t.allowed_deg, t.implied_radius.0, self.turn_radius.0
            ));
        }
        if self.tight_turns.len() > 3 {
            out.push(format!(
                "and {} more tight turns",
                self.tight_turns.len() - 3
            ));
        }
        if self.strict
            && let Some(s) = self.bank.as_ref().and_then(BankCheck::shortfall)
        {
            out.push(format!("{s} (strict = true)"));
        }
        out.extend(self.problems.iter().cloned());
        out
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

    /// One line per bank shortfall that does not fail its mission (not strict), naming the
    /// sorties that share it, e.g. "sorties FY1-01, FY1-02 (FY-1): 70 m at 55.6 m/s needs ...".
    pub fn warnings(&self) -> Vec<String> {
        let mut grouped: Vec<(String, String, Vec<&str>)> = Vec::new();
        for m in self.missions.iter().filter(|m| !m.strict) {
            let Some(s) = m.bank.as_ref().and_then(BankCheck::shortfall) else {
                continue;
            };
            match grouped
                .iter_mut()
                .find(|g| g.0 == s && g.1 == m.airframe_type)
            {
                Some(g) => g.2.push(&m.sortie),
                None => grouped.push((s, m.airframe_type.clone(), vec![&m.sortie])),
            }
        }
        grouped
            .into_iter()
            .map(|(s, ty, sorties)| {
                let which = if sorties.len() == 1 {
                    "sortie"
                } else {
                    "sorties"
                };
                // "-": an airframe given by its figures, with no type name.
                let ty = if ty == "-" {
                    String::new()
                } else {
                    format!(" ({ty})")
                };
                format!("{which} {}{ty}: {s}", sorties.join(", "))
            })
            .collect()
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
            let mut verdict = m.reasons(self.reserve_fraction);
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

/// A NAV_LOITER_TIME param3 at or under this is a direction (±1, as ArduPilot returns it),
/// not a radius.
const DIRECTION_ONLY_M: f64 = 1.0;

/// Check one mission before it flies: can an airframe with `limits` fly `items` as they stand?
///
/// `items` is the whole mission as MAVLink numbers it, seq 0 being home (ArduPilot's
/// convention; a mission read back from a vehicle qualifies as it comes). `sortie` and
/// `airframe_id` only label the result. Pure: no I/O, nothing but the arguments consulted.
///
/// The result says, with the figures (see the module doc for what is measured):
/// - `required` against `available` hours: the flown WGS84 path, climb and descent at
///   `opts.climb_angle_deg`, and loiters, at the mission's DO_CHANGE_SPEED (else
///   `limits.cruise`), against `limits.endurance × (1 − opts.reserve_fraction)`;
/// - `tight_turns`: waypoints turning tighter than `limits.turn_radius` allows, and loiter
///   radii under it (in `problems`);
/// - `bank`: the bank `limits.turn_radius` needs at the fastest speed the mission sets,
///   against `limits.max_bank`; exceeding it fails the mission only when `opts.strict`;
/// - `problems`: what makes the items unreadable as a flight (no home in frame 0/5, no
///   NAV_TAKEOFF, no items).
///
/// [`MissionCheck::passes`] is the verdict; [`MissionCheck::reasons`] says why not. The home's
/// position is not compared with any base here (the caller knows which base, if any).
pub fn check_mission(
    sortie: &str,
    airframe_id: &str,
    limits: &AirframeLimits,
    items: &[MISSION_ITEM_INT_DATA],
    opts: &CheckOptions,
) -> MissionCheck {
    let mut problems = Vec::new();
    // The readers refuse such items; a mission handed over through the library (or built by
    // hand) gets the same verdict here rather than figures computed from them.
    if let Err(e) = items::check_all(items) {
        problems.push(e);
    }
    let home = items.first();
    let home_alt = match home {
        Some(h) if items::is_amsl(h.frame) => h.z as f64,
        Some(h) => {
            problems.push(format!(
                "item 0 (home) is in frame {:?}, not GLOBAL (0 or 5)",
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
    let mut speed = limits.cruise;
    let mut fastest: Option<KmPerHour> = None;
    let mut climb_alt: Option<f64> = None;
    let mut rtl = false;
    let mut loiter_s = 0.0;
    for it in items.iter().skip(1) {
        match it.command {
            MavCmd::MAV_CMD_NAV_LOITER_TIME => {
                loiter_s += f64::from(it.param1.max(0.0));
                let r = f64::from(it.param3.abs());
                if r > DIRECTION_ONLY_M && r < limits.turn_radius.0 - 1e-3 {
                    problems.push(format!(
                        "item {}: loiter radius {r:.1} m is tighter than the turn radius {:.1} m",
                        it.seq, limits.turn_radius.0
                    ));
                }
            }
            MavCmd::MAV_CMD_DO_CHANGE_SPEED if it.param2 > 0.0 => {
                speed = KmPerHour(it.param2 as f64 * 3.6);
                fastest = Some(fastest.map_or(speed, |f| if speed > f { speed } else { f }));
            }
            // MAVLink's "return to default vehicle speed": the airframe's cruise.
            MavCmd::MAV_CMD_DO_CHANGE_SPEED if it.param2 == SPEED_DEFAULT => {
                speed = limits.cruise;
            }
            MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH => rtl = true,
            _ => {}
        }
        if !items::is_flown_position(it.command, it.frame) {
            continue;
        }
        let relative = items::is_relative(it.frame);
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
    // Without a take-off (already a problem) the climb is to the highest point flown.
    let highest = track.iter().map(|t| t.2 - home_alt).fold(0.0, f64::max);
    let alt = climb_alt.unwrap_or(highest).max(0.0);
    let climb = 2.0 * alt / opts.climb_angle_deg.to_radians().sin() / 1000.0;
    let loiter = Hours(loiter_s / 3600.0);
    let required = Km(path + climb) / speed + loiter;
    let available = limits.endurance * (1.0 - opts.reserve_fraction);
    let tight_turns = tight_turns(&track, limits.turn_radius.0);
    // The turn radius is the same all mission long; the bank it needs grows with speed.
    let bank_speed = fastest.unwrap_or(limits.cruise);
    MissionCheck {
        sortie: sortie.to_owned(),
        airframe_type: limits.airframe_type.clone(),
        airframe_id: airframe_id.to_owned(),
        path: Km(path),
        climb: Km(climb),
        speed,
        loiter,
        required,
        available,
        endurance: limits.endurance,
        turn_radius: limits.turn_radius,
        tight_turns,
        bank: Some(BankCheck {
            radius: limits.turn_radius,
            speed: bank_speed,
            need: bank::bank_for_turn(limits.turn_radius, bank_speed),
            max_bank: limits.max_bank,
        }),
        strict: opts.strict,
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
    let check_opts = CheckOptions::of(&scenario.options, opts);
    // Each mission is checked on its own; rayon keeps their order.
    use rayon::prelude::*;
    // The first sortie of each id, as a search in order would find.
    let mut sorties: std::collections::HashMap<&str, &crate::plan::Sortie> = Default::default();
    for s in &plan.sorties {
        sorties.entry(s.id.as_str()).or_insert(s);
    }
    let checked: Vec<MissionCheck> = missions
        .par_iter()
        .map(|(id, items)| {
            let sortie = sorties.get(id.as_str()).copied();
            let af = sortie.and_then(|s| scenario.airframe(&s.airframe_type));
            match (sortie, af) {
                (Some(s), Some(af)) => {
                    let limits = AirframeLimits::from(af);
                    let mut check = check_mission(id, &s.airframe_id, &limits, items, &check_opts);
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
                    check
                }
                _ => MissionCheck {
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
                    bank: None,
                    strict: check_opts.strict,
                    problems: vec![if sortie.is_none() {
                        "no sortie of this id in the plan".into()
                    } else {
                        "its airframe type is not in the scenario".into()
                    }],
                },
            }
        })
        .collect();
    Report {
        missions: checked,
        reserve_fraction: check_opts.reserve_fraction,
    }
}

/// Write each checked mission's figures into its sortie ([`crate::plan::Flown`]) and the
/// reconnaissance totals, so that plan.json, report.md and map.svg print what `validate`
/// prints. A sortie without a check keeps none (and the totals none when any lacks one).
pub fn record_flown(plan: &mut Plan, report: &Report) {
    for s in &mut plan.sorties {
        s.flown = report
            .missions
            .iter()
            .find(|m| m.sortie == s.id)
            .map(|m| crate::plan::Flown {
                length_km: m.path,
                time_h: m.required,
                margin_h: Hours(m.available.0 - m.required.0),
            });
    }
    let recon: Vec<_> = plan
        .sorties
        .iter()
        .filter(|s| s.role == crate::scenario::Role::Recon)
        .map(|s| s.flown.as_ref())
        .collect();
    let all: Option<Vec<_>> = recon.into_iter().collect();
    plan.totals.flown_km = all
        .as_ref()
        .map(|f| Km(f.iter().map(|f| f.length_km.0).sum()));
    plan.totals.flown_time_h = all.map(|f| Hours(f.iter().map(|f| f.time_h.0).sum()));
}
