//! What a mission item's numbers may be, whichever file (or vehicle) they come from: the
//! readers of `.waypoints` and `.plan` refuse an item outside these rules where they read it,
//! and the pre-takeoff checks refuse one handed over through the library.
//!
//! The rules are those of a flight, not of the encoding: a NaN parameter is MAVLink's "unset"
//! and is taken wherever the command leaves it free, but never as a speed, a loiter time or
//! the altitude of a position flown; every number must fit MAVLink's 32-bit float; positions,
//! altitudes, speeds, loiter times and radii lie within [`crate::limits`].

use crate::limits::{self, Range, show};
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame};
use num_traits::ToPrimitive;

/// An item's numbers as read, before they become MAVLink's f32 params and i32 coordinates:
/// `x`/`y` are degrees in a global frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Numbers {
    pub params: [f64; 4],
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Numbers {
    /// The numbers of an item already encoded (from the library, or read back from a vehicle).
    pub fn of(it: &MISSION_ITEM_INT_DATA) -> Self {
        let (x, y) = if super::wpl::is_global(it.frame) {
            (f64::from(it.x) / 1e7, f64::from(it.y) / 1e7)
        } else {
            (f64::from(it.x), f64::from(it.y))
        };
        Numbers {
            params: [it.param1, it.param2, it.param3, it.param4].map(f64::from),
            x,
            y,
            z: f64::from(it.z),
        }
    }
}

/// Frame 0 or 5: altitude above mean sea level.
pub fn is_amsl(frame: MavFrame) -> bool {
    matches!(frame.to_u8(), Some(0 | 5))
}

/// Frame 3 or 6: altitude above home.
pub fn is_relative(frame: MavFrame) -> bool {
    matches!(frame.to_u8(), Some(3 | 6))
}

/// The NAV commands whose position and altitude are flown (the pre-takeoff checks' path).
pub fn is_flown_position(command: MavCmd, frame: MavFrame) -> bool {
    matches!(
        command,
        MavCmd::MAV_CMD_NAV_WAYPOINT
            | MavCmd::MAV_CMD_NAV_TAKEOFF
            | MavCmd::MAV_CMD_NAV_LOITER_TURNS
            | MavCmd::MAV_CMD_NAV_LOITER_TIME
            | MavCmd::MAV_CMD_NAV_LOITER_UNLIM
            | MavCmd::MAV_CMD_NAV_LAND
    ) && super::wpl::is_global(frame)
}

/// `DO_CHANGE_SPEED` for `MAV_CMD_DO_CHANGE_SPEED`.
pub fn command_name(command: MavCmd) -> String {
    let name = format!("{command:?}");
    name.strip_prefix("MAV_CMD_").unwrap_or(&name).to_owned()
}

/// The home altitude (AMSL) a mission's relative altitudes are taken from: item 0 in frame
/// 0 or 5 with a number for its altitude (ArduPilot's convention, QGroundControl's planned
/// home); `None` when the mission does not say (a PX4 mission's item 0 is its first item).
pub fn home_amsl(frame: MavFrame, z: f64) -> Option<f64> {
    (is_amsl(frame) && limits::ALTITUDE_AMSL_M.contains(z)).then_some(z)
}

/// Check item `index` of a mission (numbers as read); `home` is [`home_amsl`] of item 0.
/// The error reads "item 2 DO_CHANGE_SPEED param2 (speed): inf m/s; it must be ...".
pub fn check(
    index: usize,
    command: MavCmd,
    frame: MavFrame,
    n: &Numbers,
    home: Option<f64>,
) -> Result<(), String> {
    let name = command_name(command);
    let bad = |field: &str, message: String| format!("item {index} {name} {field}: {message}");
    let within =
        |field: &str, v: f64, range: &Range| range.check(v, "it").map_err(|m| bad(field, m));
    match command {
        MavCmd::MAV_CMD_DO_CHANGE_SPEED => {
            let speed = n.params[1];
            let keyword = speed == f64::from(limits::SPEED_NO_CHANGE)
                || speed == f64::from(limits::SPEED_DEFAULT);
            if !keyword && !limits::MISSION_SPEED_MS.contains(speed) {
                return Err(bad(
                    "param2 (speed)",
                    format!(
                        "{}, or -1 (no change) or -2 (the vehicle's default speed)",
                        limits::MISSION_SPEED_MS.refusal(speed, "it")
                    ),
                ));
            }
            let throttle = n.params[2];
            let keyword = throttle == -1.0 || throttle == -2.0 || throttle.is_nan();
            if !keyword && !limits::THROTTLE_PERCENT.contains(throttle) {
                return Err(bad(
                    "param3 (throttle)",
                    format!(
                        "{}, or -1 (no change) or -2 (the vehicle's default)",
                        limits::THROTTLE_PERCENT.refusal(throttle, "it")
                    ),
                ));
            }
        }
        MavCmd::MAV_CMD_NAV_LOITER_TIME => {
            within("param1 (time)", n.params[0], &limits::LOITER_S)?;
            within("param3 (radius)", n.params[2], &limits::LOITER_RADIUS_M)?;
        }
        _ => {}
    }
    if super::wpl::is_global(frame) {
        within("latitude", n.x, &limits::LATITUDE_DEG)?;
        within("longitude", n.y, &limits::LONGITUDE_DEG)?;
    } else {
        // NaN is an unset coordinate, encoded as 0.
        for (field, v) in [("x", n.x), ("y", n.y)] {
            if !(v.is_nan() || v.abs() <= f64::from(i32::MAX)) {
                return Err(bad(
                    field,
                    format!("{}; it does not fit the 32-bit integer encoding", show(v)),
                ));
            }
        }
    }
    if is_flown_position(command, frame) {
        let z = n.z;
        if is_amsl(frame) {
            within("altitude (AMSL)", z, &limits::ALTITUDE_AMSL_M)?;
        } else {
            within("altitude (relative)", z, &limits::ALTITUDE_RELATIVE_M)?;
            if let Some(h) = home.filter(|_| is_relative(frame)) {
                let amsl = h + z;
                if !limits::ALTITUDE_AMSL_M.contains(amsl) {
                    return Err(bad(
                        "altitude (relative)",
                        format!(
                            "{} m above home ({} m AMSL) is {} m AMSL; altitudes must lie {} AMSL",
                            show(z),
                            show(h),
                            show(amsl),
                            limits::ALTITUDE_AMSL_M.describe()
                        ),
                    ));
                }
            }
        }
    }
    for (i, &v) in n.params.iter().enumerate() {
        fits_f32(v).map_err(|m| bad(&format!("param{}", i + 1), m))?;
    }
    fits_f32(n.z).map_err(|m| bad("param7 (z)", m))
}

/// NaN (unset) or a number MAVLink's f32 carries.
fn fits_f32(v: f64) -> Result<(), String> {
    if v.is_nan() || v.abs() <= f64::from(f32::MAX) {
        Ok(())
    } else {
        Err(format!(
            "{}; a parameter must be a number MAVLink's 32-bit float carries (or NaN, unset)",
            show(v)
        ))
    }
}

/// Check every item of an encoded mission; the first problem, as [`check`] words it.
pub fn check_all(items: &[MISSION_ITEM_INT_DATA]) -> Result<(), String> {
    if items.len() > limits::MISSION_ITEMS {
        return Err(too_many(items.len()));
    }
    let home = items
        .first()
        .and_then(|h| home_amsl(h.frame, f64::from(h.z)));
    for (i, it) in items.iter().enumerate() {
        check(i, it.command, it.frame, &Numbers::of(it), home)?;
    }
    Ok(())
}

/// The refusal of a mission of `n` items.
pub fn too_many(n: usize) -> String {
    format!(
        "{n} items or more: a mission holds at most {} items (MISSION_COUNT carries the count in 16 bits)",
        limits::MISSION_ITEMS
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn speed(v: f64) -> Result<(), String> {
        let n = Numbers {
            params: [0.0, v, -1.0, 0.0],
            x: 0.0,
            y: 0.0,
            z: 0.0,
        };
        check(
            2,
            MavCmd::MAV_CMD_DO_CHANGE_SPEED,
            MavFrame::MAV_FRAME_MISSION,
            &n,
            None,
        )
    }

    #[test]
    fn a_speed_is_a_speed_or_one_of_the_specs_keywords() {
        for ok in [1.0, 22.0, 850.0, -1.0, -2.0] {
            assert_eq!(speed(ok), Ok(()), "{ok}");
        }
        for bad in [0.0, -5.0, f64::NAN, f64::INFINITY, 1e39, 0.5, 851.0] {
            let e = speed(bad).unwrap_err();
            assert!(
                e.starts_with("item 2 DO_CHANGE_SPEED param2 (speed): ")
                    && e.contains("within 1..=850 m/s"),
                "{bad}: {e}"
            );
        }
        assert!(speed(1e39).unwrap_err().contains(": 1e39 m/s;"));
    }

    #[test]
    fn relative_altitudes_are_checked_against_home_when_it_is_known() {
        let wp = |z: f64, home: Option<f64>| {
            check(
                4,
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                &Numbers {
                    params: [0.0, 0.0, 0.0, f64::NAN],
                    x: -35.0,
                    y: 149.0,
                    z,
                },
                home,
            )
        };
        assert_eq!(wp(1500.0, Some(584.0)), Ok(()));
        assert_eq!(wp(-5000.0, None), Ok(()));
        let e = wp(-5000.0, Some(584.0)).unwrap_err();
        assert!(
            e.contains("-4416 m AMSL") && e.contains("-500..=39000"),
            "{e}"
        );
        for bad in [f64::NAN, -1e39, 1e6] {
            let e = wp(bad, Some(584.0)).unwrap_err();
            assert!(e.contains("item 4 NAV_WAYPOINT altitude"), "{e}");
        }
    }
}
