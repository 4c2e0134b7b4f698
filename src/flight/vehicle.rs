//! Can this vehicle fly this mission as planned? The checks that need what the vehicle itself
//! reports: where it stands, and its limits. Pure: the facts come in as data (the link reads
//! them, see `link::probe`).
//!
//! - **Where it is.** The mission takes off from its item 0 (the home the plan wrote, the base).
//!   A vehicle farther from it than the tolerance would fly the first leg from somewhere else,
//!   and every length, time and endurance margin checked before would be wrong.
//! - **Speed.** ArduPlane ignores a DO_CHANGE_SPEED above AIRSPEED_MAX silently and flies its
//!   cruise speed: the plan's times are then wrong from the first leg (seen on ArduPlane SITL).
//! - **Turns.** A fixed wing at airspeed v banked at most φ turns no tighter than v²/(g·tan φ).
//!   A mission whose arcs are tighter is flown wide, off the planned track.

use super::bank::{bank_for_turn, min_turn_radius};
use crate::units::{Degrees, KmPerHour, LatLon, Metres};
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd};

/// What the vehicle reported about itself (any of it may be missing).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VehicleFacts {
    /// Where it is: its home, or failing that its current position; and which of the two.
    pub position: Option<(LatLon, Metres, &'static str)>,
    /// Highest airspeed it flies, m/s, with the parameter it came from.
    pub airspeed_max: Option<(String, f64)>,
    /// Airspeed it cruises at when the mission sets none, m/s.
    pub airspeed_cruise: Option<(String, f64)>,
    /// Bank limit, degrees.
    pub bank_max: Option<(String, f64)>,
}

/// One finding: refusals stop the upload (unless the operator overrides them), warnings go in
/// the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    pub refuse: bool,
    pub text: String,
}

/// Great-circle distance (haversine on the mean Earth radius): metres off over hundreds of
/// kilometres, far below any tolerance here.
pub fn ground_distance(a: LatLon, b: LatLon) -> Metres {
    const R: f64 = 6_371_008.8;
    let (la, lb) = (a.lat_deg.to_radians(), b.lat_deg.to_radians());
    let dlat = lb - la;
    let dlon = (b.lon_deg - a.lon_deg).to_radians();
    let h = (dlat / 2.0).sin().powi(2) + la.cos() * lb.cos() * (dlon / 2.0).sin().powi(2);
    Metres(2.0 * R * h.sqrt().min(1.0).asin())
}

fn item_latlon(it: &MISSION_ITEM_INT_DATA) -> LatLon {
    LatLon::new(f64::from(it.x) / 1e7, f64::from(it.y) / 1e7)
}

/// The speeds the mission asks for: (seq of the DO_CHANGE_SPEED, m/s).
fn speeds(items: &[MISSION_ITEM_INT_DATA]) -> Vec<(u16, f64)> {
    items
        .iter()
        .filter(|it| it.command == MavCmd::MAV_CMD_DO_CHANGE_SPEED && it.param2 > 0.0)
        .map(|it| (it.seq, f64::from(it.param2)))
        .collect()
}

/// Check `items` (a mission with its home in item 0) against what the vehicle reported.
/// `tolerance` is how far from the mission's take-off the vehicle may stand; `turn_radius` the
/// radius its arcs were drawn at.
pub fn check(
    items: &[MISSION_ITEM_INT_DATA],
    facts: &VehicleFacts,
    tolerance: Metres,
    turn_radius: Option<Metres>,
) -> Vec<Finding> {
    let mut out = Vec::new();
    let refuse = |text: String| Finding { refuse: true, text };
    match (items.first(), facts.position) {
        (None, _) => out.push(refuse("the mission has no items".into())),
        (Some(_), None) => out.push(refuse(
            "the vehicle did not say where it is (no HOME_POSITION, no GLOBAL_POSITION_INT): \
             cannot check that it stands where the mission takes off"
                .into(),
        )),
        (Some(home), Some((at, _, what))) => {
            let base = item_latlon(home);
            let d = ground_distance(base, at);
            if d.0 > tolerance.0 {
                out.push(refuse(format!(
                    "the vehicle's {what} is at {:.6}, {:.6}, {} from the mission's take-off at {:.6}, {:.6} (tolerance {:.0} m)",
                    at.lat_deg,
                    at.lon_deg,
                    distance_text(d),
                    base.lat_deg,
                    base.lon_deg,
                    tolerance.0
                )));
            }
        }
    }
    let asked = speeds(items);
    if let Some((param, max)) = &facts.airspeed_max {
        for &(seq, v) in &asked {
            if v > *max + 1e-6 {
                out.push(refuse(format!(
                    "item {seq} DO_CHANGE_SPEED asks for {v:.1} m/s, above the vehicle's {param} = {max:.1} m/s: it would ignore it and fly its cruise speed"
                )));
            }
        }
    }
    if let (Some(radius), Some((param, bank))) = (turn_radius, &facts.bank_max) {
        // The fastest the mission flies its turns: its highest DO_CHANGE_SPEED, else cruise.
        let fastest = asked
            .iter()
            .map(|&(_, v)| v)
            .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))))
            .or(facts.airspeed_cruise.as_ref().map(|(_, v)| *v));
        if let Some(v) = fastest {
            let speed = KmPerHour(v * 3.6);
            let can = min_turn_radius(speed, Degrees(*bank));
            if radius.0 < can.0 * 0.999 {
                out.push(refuse(format!(
                    "the mission turns at {:.0} m radius; at {v:.1} m/s that needs a {:.1}° bank, above the vehicle's {param} = {bank:.0}° (it turns no tighter than {:.0} m)",
                    radius.0,
                    bank_for_turn(radius, speed).angle.0,
                    can.0
                )));
            }
        }
    }
    out
}

fn distance_text(d: Metres) -> String {
    if d.0 >= 10_000.0 {
        format!("{:.1} km", d.0 / 1000.0)
    } else {
        format!("{:.0} m", d.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::MavFrame;

    fn mission(speed: f32) -> Vec<MISSION_ITEM_INT_DATA> {
        vec![
            MISSION_ITEM_INT_DATA {
                seq: 0,
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                frame: MavFrame::MAV_FRAME_GLOBAL,
                x: -353_632_620,
                y: 1_491_652_370,
                ..Default::default()
            },
            MISSION_ITEM_INT_DATA {
                seq: 1,
                command: MavCmd::MAV_CMD_DO_CHANGE_SPEED,
                frame: MavFrame::MAV_FRAME_MISSION,
                param1: 0.0,
                param2: speed,
                ..Default::default()
            },
        ]
    }

    fn at(lat: f64, lon: f64) -> VehicleFacts {
        VehicleFacts {
            position: Some((LatLon::new(lat, lon), Metres(584.0), "home")),
            ..Default::default()
        }
    }

    #[test]
    fn a_degree_of_latitude_is_111_km() {
        // On the mean sphere: 6 371 008.8 m × π / 180.
        let d = ground_distance(LatLon::new(0.0, 10.0), LatLon::new(1.0, 10.0));
        assert!((d.0 - 111_195.0).abs() < 1.0, "{d:?}");
    }

    #[test]
    fn a_vehicle_away_from_the_take_off_is_refused_and_one_at_it_is_not() {
        let m = mission(20.0);
        let tol = Metres(500.0);
        // 2 km north of the base.
        let far = check(&m, &at(-35.345_276, 149.165_237), tol, None);
        assert_eq!(far.len(), 1, "{far:?}");
        assert!(
            far[0].refuse && far[0].text.contains("2000 m from the mission's take-off"),
            "{}",
            far[0].text
        );
        assert!(check(&m, &at(-35.363_262, 149.165_237), tol, None).is_empty());
        let unknown = check(&m, &VehicleFacts::default(), tol, None);
        assert!(unknown[0].refuse && unknown[0].text.contains("did not say where it is"));
    }

    #[test]
    fn speeds_and_turns_beyond_the_vehicle_are_named_with_the_parameter() {
        let mut facts = at(-35.363_262, 149.165_237);
        facts.airspeed_max = Some(("AIRSPEED_MAX".into(), 30.0));
        facts.bank_max = Some(("ROLL_LIMIT_DEG".into(), 45.0));
        let found = check(&mission(55.6), &facts, Metres(500.0), Some(Metres(70.0)));
        assert_eq!(found.len(), 2, "{found:?}");
        assert!(found[0].text.contains(
            "item 1 DO_CHANGE_SPEED asks for 55.6 m/s, above the vehicle's AIRSPEED_MAX = 30.0"
        ));
        assert!(
            found[1]
                .text
                .contains("77.5° bank, above the vehicle's ROLL_LIMIT_DEG = 45°"),
            "{}",
            found[1].text
        );
        // Within the limits: nothing.
        facts.airspeed_max = Some(("AIRSPEED_MAX".into(), 60.0));
        facts.bank_max = Some(("ROLL_LIMIT_DEG".into(), 80.0));
        assert!(check(&mission(55.6), &facts, Metres(500.0), Some(Metres(70.0))).is_empty());
    }
}
