//! The physical ranges of every number sortie reads from a file or a flag other than the
//! scenario (plan.json, `.waypoints`, `.plan`, the fleet file, command-line flags).
//!
//! A number outside these ranges is a typing error, a unit mix-up or a corrupted file, never a
//! flight, and it is refused where it enters, naming the range. They build on the scenario's
//! own [`crate::scenario::limits`], so that everything `sortie plan` writes from a valid
//! scenario reads back. docs/plan-json.md, docs/flight.md and docs/link.md ("Accepted ranges")
//! list them for users.

use crate::scenario::limits as scenario;

/// A closed range `lo..=hi`, or `lo` excluded (`above lo, at most hi`), with its unit: the
/// range a refusal names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub lo: f64,
    pub hi: f64,
    /// Whether `lo` itself is out (a speed of 0 is no speed).
    pub lo_open: bool,
    pub unit: &'static str,
}

impl Range {
    pub const fn closed(lo: f64, hi: f64, unit: &'static str) -> Self {
        Range {
            lo,
            hi,
            lo_open: false,
            unit,
        }
    }

    pub const fn above(lo: f64, hi: f64, unit: &'static str) -> Self {
        Range {
            lo,
            hi,
            lo_open: true,
            unit,
        }
    }

    /// Finite and within: NaN and infinities never are.
    pub fn contains(&self, v: f64) -> bool {
        let above_lo = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        v.is_finite() && above_lo && v <= self.hi
    }

    /// "within 1..=850 m/s" or "above 0 and at most 3000 km/h".
    pub fn describe(&self) -> String {
        let unit = if self.unit.is_empty() || self.unit == "°" {
            self.unit.to_owned()
        } else {
            format!(" {}", self.unit)
        };
        if self.lo_open {
            format!(
                "above {} and at most {}{unit}",
                show(self.lo),
                show(self.hi)
            )
        } else {
            format!("within {}..={}{unit}", show(self.lo), show(self.hi))
        }
    }

    /// `Ok` when `v` is within, else "`v` unit; `what` must be finite and within ...".
    pub fn check(&self, v: f64, what: &str) -> Result<(), String> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(self.refusal(v, what))
        }
    }

    /// The words of a refusal of `v`: "inf m/s; speeds must be finite and within 1..=850 m/s".
    pub fn refusal(&self, v: f64, what: &str) -> String {
        format!(
            "{}{}; {what} must be finite and {}",
            show(v),
            if self.unit.is_empty() || self.unit == "°" {
                self.unit.to_owned()
            } else {
                format!(" {}", self.unit)
            },
            self.describe()
        )
    }
}

/// A number as a message shows it: plain when ordinary, in exponent form when enormous or
/// tiny (a plain `-1e308` is 309 digits).
pub fn show(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-3..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Latitude, degrees.
pub const LATITUDE_DEG: Range = Range::closed(-90.0, 90.0, "°");
/// Longitude, degrees.
pub const LONGITUDE_DEG: Range = Range::closed(-180.0, 180.0, "°");

/// Height above mean sea level, metres: from below the Dead Sea shore (−430 m, the lowest
/// ground) to the highest cruise altitude a scenario allows (30 km) over the highest ground it
/// allows a home on (9 km).
pub const ALTITUDE_AMSL_M: Range =
    Range::closed(-500.0, scenario::ORIGIN_ALT_M.1 + scenario::ALTITUDE_M, "m");

/// Height relative to home (or terrain), metres: a waypoint lower than the lowest ground under
/// the highest home allowed is underground; higher than the highest cruise altitude is no
/// airframe's. Where the mission's home is known, a relative altitude must also put the
/// waypoint within [`ALTITUDE_AMSL_M`].
pub const ALTITUDE_RELATIVE_M: Range = Range::closed(
    ALTITUDE_AMSL_M.lo - scenario::ORIGIN_ALT_M.1,
    scenario::ALTITUDE_M,
    "m",
);

/// A speed a mission sets (DO_CHANGE_SPEED), m/s: under 1 m/s no wing flies; 850 m/s is above
/// the 3 000 km/h (833 m/s) a scenario's airframe may cruise at, and above Mach 2.5 at altitude.
pub const MISSION_SPEED_MS: Range = Range::closed(1.0, 850.0, "m/s");

/// DO_CHANGE_SPEED param2 values that are not speeds (MAVLink common.xml): −1 "no change",
/// −2 "return to default vehicle speed".
pub const SPEED_NO_CHANGE: f32 = -1.0;
pub const SPEED_DEFAULT: f32 = -2.0;

/// DO_CHANGE_SPEED param3, throttle percent (besides −1 and −2, as for the speed).
pub const THROTTLE_PERCENT: Range = Range::closed(0.0, 100.0, "%");

/// One NAV_LOITER_TIME, seconds: ArduPilot stores the time in 16 bits, so a longer wait is
/// several items (which is how sortie writes it).
pub const LOITER_S: Range = Range::closed(0.0, u16::MAX as f64, "s");

/// A loiter radius (NAV_LOITER_TIME param3, signed for the direction), metres: a scenario's
/// widest turn.
pub const LOITER_RADIUS_M: Range =
    Range::closed(-scenario::TURN_RADIUS_M.1, scenario::TURN_RADIUS_M.1, "m");

/// Items of one mission: MISSION_COUNT carries the count in 16 bits.
pub const MISSION_ITEMS: usize = u16::MAX as usize;

/// Any time of a plan, hours from its start (time 0, when reconnaissance begins): over a year
/// of operations after it, longer than any campaign a plan describes, so a time beyond it is a
/// unit mix-up or a corrupted file. Relays take off before time 0 to be on station when the
/// first reconnaissance UAV needs them, never earlier than a scenario's longest endurance
/// (1 000 h) before it. The span also bounds the waits a sortie loiters for.
pub const PLAN_TIME_H: Range = Range::closed(-scenario::ENDURANCE_H, 10_000.0, "h");

/// A sortie's flight time, hours: a scenario's longest endurance.
pub const SORTIE_TIME_H: Range = Range::closed(0.0, scenario::ENDURANCE_H, "h");

/// A position of a plan in the local plane, km from the origin: a scenario's positions lie
/// within 5 000 km, and a path goes beyond them by at most a sensor's range and a turn; the
/// plane (an orthographic projection) ends at the Earth's radius, 6 371 km.
pub const PLANE_KM: f64 = 6000.0;

/// A length flown by one sortie, km: a scenario's fastest airframe for its longest endurance.
pub const SORTIE_LENGTH_KM: Range =
    Range::closed(0.0, scenario::SPEED_KMH * scenario::ENDURANCE_H, "km");

/// A distance between two places on the Earth, metres: half its circumference.
pub const EARTH_DISTANCE_M: Range = Range::above(0.0, 20_000_000.0, "m");

/// Greatest distance between a mission's polyline and its Dubins curve, metres: coordinates
/// are rounded to 1e−7° (about 1 cm), and beyond 1 km the polyline is no longer the curve.
pub const ARC_TOLERANCE_M: Range = Range::closed(0.01, 1000.0, "m");

/// Sampled headings per waypoint in the heading search: its cost grows with the square, and
/// one per degree is finer than any autopilot flies.
pub const HEADINGS: (usize, usize) = (4, 360);

/// Link timeout, milliseconds: above a minute no transfer is worth waiting for.
pub const TIMEOUT_MS: (u64, u64) = (1, 60_000);
/// Retries per transfer step (the spec's 5).
pub const RETRIES: u32 = 100;
/// Wait for a vehicle's first heartbeat, seconds: at most an hour.
pub const HEARTBEAT_S: Range = Range::above(0.0, 3600.0, "s");

/// `fly`/`watch --behind-min`, and a `fly --delay`, plan minutes: a week.
pub const PLAN_MINUTES: Range = Range::closed(0.0, 10_080.0, "min");
/// `fly`/`watch --silent-s`: a link silent that long is alerted, seconds; as a heartbeat wait.
pub const SILENT_S: Range = HEARTBEAT_S;

/// `plan --time-limit`, seconds: a week; more is no limit, and the clock cannot add it.
pub const PLAN_TIME_LIMIT_S: Range = Range::closed(0.0, 7.0 * 24.0 * 3600.0, "s");
/// `plan --relay-delay-max`, hours: no take-off waits longer than a sortie can fly.
pub const RELAY_DELAY_H: Range = SORTIE_TIME_H;
