//! The `MISSION_ITEM_INT` sequence of a flown sortie, in ArduPilot's (ArduPlane's) convention,
//! built from the `mavlink` crate's own types so that an upload sends them as they are.
//!
//! | seq | command | frame | what |
//! |---|---|---|---|
//! | 0 | NAV_WAYPOINT (16) | 0 GLOBAL | home: the base, z = the scenario origin's altitude AMSL |
//! | 1 | NAV_TAKEOFF (22) | 3 RELATIVE_ALT | param1 = minimum pitch (ArduPlane), z = cruise altitude |
//! | 2 | DO_CHANGE_SPEED (178) | 2 MISSION | param1 = 0 (airspeed), param2 = cruise m/s, param3 = −1 (throttle unchanged) |
//! | 3… | NAV_WAYPOINT (16) | 3 RELATIVE_ALT | the flown polyline from the climb-out point to the base |
//! | after an observation waypoint | DO_DIGICAM_CONTROL (203) | 2 MISSION | x (param5) = 1: take one picture |
//! | after a waypoint with a wait | NAV_LOITER_TIME (19) | 3 RELATIVE_ALT | param1 = seconds, param3 = turn radius (clockwise), param4 = 1 (leave on the line to the next point) |
//! | last | NAV_RETURN_TO_LAUNCH (20) | 2 MISSION | |
//!
//! Camera: ArduPilot runs the DO commands that follow a NAV command once that NAV command is
//! reached, so a DO_DIGICAM_CONTROL right after the observation waypoint fires the camera at
//! the observation point. The same command serves both sensors: S-2 takes its single photo
//! there; for S-1 the observation point is the abeam point on a straight imaging leg, where the
//! target is at its nearest on the sensor's side, and one frame triggered there is the strip's
//! image of that target (a continuous strip would be DO_SET_CAM_TRIGG_DIST on/off around the
//! leg; the plan asks for one observation per target, and one trigger per observation is what
//! can be checked).
//!
//! Return: RTL rather than a landing sequence. A fixed-wing landing needs an approach into the
//! wind along a runway the scenario does not know; a NAV_LAND written without one would aim
//! the airframe at the ground from an arbitrary direction. ArduPlane's RTL flies home and
//! loiters at its RTL altitude, where the crew (or an autoland sequence set up at the field
//! with DO_LAND_START) lands it. The path already ends over the base, so RTL starts there.
//!
//! Coordinates: x/y = round(degrees × 1e7); seq 0 is `current` (MAVSDK and QGC expect one
//! current item), the others are not; every item autocontinues; `mission_type` is MISSION.

use super::{FlightError, FlightOptions, FlownSortie, PointKind};
use crate::limits;
use crate::scenario::{AirframeType, Scenario};
use crate::units::LatLon;
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMissionType};

/// Degrees as MAVLink's integer degE7.
pub fn deg_e7(deg: f64) -> i32 {
    (deg * 1e7).round() as i32
}

fn item(command: MavCmd, frame: MavFrame) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        command,
        frame,
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    }
}

fn positioned(command: MavCmd, frame: MavFrame, at: LatLon, z: f32) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        x: deg_e7(at.lat_deg),
        y: deg_e7(at.lon_deg),
        z,
        ..item(command, frame)
    }
}

/// NAV_LOITER_TIME items a wait of `seconds` takes: ArduPilot stores loiter time as 16-bit
/// seconds, so longer waits are split.
fn loiter_items(seconds: f64) -> usize {
    (seconds.ceil() / f64::from(u16::MAX)).ceil() as usize
}

/// The mission of a flown sortie (its `points` must start at the base).
///
/// Refused before anything is allocated: a wait that is not a number of seconds within
/// [`limits::PLAN_TIME_H`], or more items than MISSION_COUNT carries.
pub fn build(
    flown: &FlownSortie,
    scenario: &Scenario,
    airframe: &AirframeType,
    opts: &FlightOptions,
) -> Result<Vec<MISSION_ITEM_INT_DATA>, FlightError> {
    let alt = airframe.altitude.0 as f32;
    let Some(base) = flown.points.first() else {
        return Ok(Vec::new());
    };
    let longest_wait_s = (limits::PLAN_TIME_H.hi - limits::PLAN_TIME_H.lo) * 3600.0;
    // home, take-off, speed, RTL
    let mut count: usize = 4;
    for (i, p) in flown.points.iter().enumerate() {
        if !(p.loiter_s.is_finite() && (0.0..=longest_wait_s).contains(&p.loiter_s)) {
            return Err(FlightError::BadWait {
                sortie: flown.sortie_id.clone(),
                point: i,
                seconds: p.loiter_s,
            });
        }
        if i > 0 {
            count += 1 + usize::from(matches!(p.kind, PointKind::Observation(_)));
            count += loiter_items(p.loiter_s);
        }
    }
    if count > limits::MISSION_ITEMS {
        return Err(FlightError::TooManyItems {
            sortie: flown.sortie_id.clone(),
            items: count,
        });
    }
    let mut items = Vec::with_capacity(count);
    let mut home = positioned(
        MavCmd::MAV_CMD_NAV_WAYPOINT,
        MavFrame::MAV_FRAME_GLOBAL,
        base.latlon,
        scenario.origin.alt.0 as f32,
    );
    home.current = 1;
    items.push(home);
    items.push(MISSION_ITEM_INT_DATA {
        param1: opts.takeoff_pitch_deg as f32,
        ..positioned(
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            base.latlon,
            alt,
        )
    });
    items.push(MISSION_ITEM_INT_DATA {
        param1: 0.0,
        param2: airframe.speed.to_metres_per_second() as f32,
        param3: -1.0,
        ..item(MavCmd::MAV_CMD_DO_CHANGE_SPEED, MavFrame::MAV_FRAME_MISSION)
    });
    for p in &flown.points[1..] {
        items.push(positioned(
            MavCmd::MAV_CMD_NAV_WAYPOINT,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            p.latlon,
            alt,
        ));
        if let PointKind::Observation(_) = p.kind {
            items.push(MISSION_ITEM_INT_DATA {
                x: 1,
                ..item(
                    MavCmd::MAV_CMD_DO_DIGICAM_CONTROL,
                    MavFrame::MAV_FRAME_MISSION,
                )
            });
        }
        // ArduPilot stores loiter time as 16-bit seconds: split longer waits.
        let mut left = p.loiter_s.ceil();
        while left >= 1.0 {
            let now = left.min(f64::from(u16::MAX));
            items.push(MISSION_ITEM_INT_DATA {
                param1: now as f32,
                param3: airframe.turn_radius.0 as f32,
                param4: 1.0,
                ..positioned(
                    MavCmd::MAV_CMD_NAV_LOITER_TIME,
                    MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                    p.latlon,
                    alt,
                )
            });
            left -= now;
        }
    }
    items.push(item(
        MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
        MavFrame::MAV_FRAME_MISSION,
    ));
    debug_assert_eq!(items.len(), count);
    for (seq, it) in items.iter_mut().enumerate() {
        it.seq = seq as u16;
    }
    Ok(items)
}
