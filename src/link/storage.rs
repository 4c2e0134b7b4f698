//! What an autopilot keeps of a mission item: the item a read-back returns for the one
//! uploaded, and the fields lost on the way. Verify compares a read-back with this, so that a
//! field the autopilot is known not to keep is a note for the operator (it will not fly the
//! value that was planned) and every other difference is a failure.
//!
//! Written from the autopilots' source for the commands sortie writes (NAV_WAYPOINT, NAV_TAKEOFF,
//! NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, DO_CHANGE_SPEED, DO_DIGICAM_CONTROL) and a few more a
//! ground station commonly sends (NAV_LAND, DO_JUMP); any other command is expected back as sent:
//! - ArduPilot, `libraries/AP_Mission/AP_Mission.cpp`: `mavlink_int_to_mission_cmd` packs an
//!   item into a 15-byte command and `mission_cmd_to_mavlink_int` rebuilds it; the position is
//!   a `Location` (altitude in whole centimetres) for positional commands and nothing for the
//!   others, which read back in frame 0 with x, y, z = 0;
//!   `MissionItemProtocol_Waypoints::get_item` reads autocontinue back as 1.
//! - PX4, `src/modules/mavlink/mavlink_mission.cpp`: `parse_mavlink_mission_item` keeps, per
//!   command, the fields `mission_item_s` has (time inside, acceptance and loiter radius, yaw
//!   in radians wrapped to [0, 2π), two flags), and `format_mavlink_mission_item` writes the
//!   others back as 0; items without a position keep every param.

use super::autopilot::Autopilot;
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame};
use num_traits::{FromPrimitive, ToPrimitive};

/// A field the autopilot does not keep as sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lost {
    pub field: &'static str,
    pub why: &'static str,
}

/// The item as the autopilot returns it, and what of it was lost.
#[derive(Debug, Clone, PartialEq)]
pub struct Kept {
    pub item: MISSION_ITEM_INT_DATA,
    pub lost: Vec<Lost>,
}

/// Whether the autopilot stores a position (a `Location` on ArduPilot) for this command.
fn positional(command: MavCmd) -> bool {
    use MavCmd::*;
    matches!(
        command,
        MAV_CMD_NAV_WAYPOINT
            | MAV_CMD_NAV_LOITER_UNLIM
            | MAV_CMD_NAV_LOITER_TURNS
            | MAV_CMD_NAV_LOITER_TIME
            | MAV_CMD_NAV_LAND
            | MAV_CMD_NAV_TAKEOFF
            | MAV_CMD_NAV_LOITER_TO_ALT
            | MAV_CMD_DO_SET_HOME
            | MAV_CMD_DO_LAND_START
    )
}

/// C's conversion of a float to an unsigned integer field, saturating (as on ARM).
fn to_u(v: f32, max: f32) -> f32 {
    if v.is_nan() {
        0.0
    } else {
        v.clamp(0.0, max).trunc()
    }
}

fn sign(v: f32) -> f32 {
    if v < 0.0 { -1.0 } else { 1.0 }
}

fn flag(v: f32) -> f32 {
    f32::from(u8::from(v > 0.0))
}

/// What `autopilot` keeps of `item`.
pub fn kept(autopilot: Autopilot, item: &MISSION_ITEM_INT_DATA) -> Kept {
    match autopilot {
        Autopilot::ArduPilot => ardupilot(item),
        Autopilot::Px4 => px4(item),
        Autopilot::Other(_) => Kept {
            item: item.clone(),
            lost: Vec::new(),
        },
    }
}

/// Set `field` of `k` to `value`, noting a loss when it differs from what was sent (a NaN sent
/// and 0 kept is no loss: neither autopilot stores "unset").
fn set(k: &mut Kept, field: &'static str, value: f32, why: &'static str) {
    let slot = match field {
        "param1" => &mut k.item.param1,
        "param2" => &mut k.item.param2,
        "param3" => &mut k.item.param3,
        "param4" => &mut k.item.param4,
        "z" => &mut k.item.z,
        _ => return,
    };
    let sent = *slot;
    let same = sent == value || (sent.is_nan() && (value.is_nan() || value == 0.0));
    if !same {
        k.lost.push(Lost { field, why });
    }
    *slot = value;
}

fn ardupilot(sent: &MISSION_ITEM_INT_DATA) -> Kept {
    use MavCmd::*;
    let mut k = Kept {
        item: sent.clone(),
        lost: Vec::new(),
    };
    let (p1, p2, p3, p4) = (sent.param1, sent.param2, sent.param3, sent.param4);
    k.item.autocontinue = 1;
    match sent.command {
        MAV_CMD_NAV_WAYPOINT => {
            // ArduPlane packs the acceptance and pass radii into one byte each.
            set(
                &mut k,
                "param1",
                0.0,
                "ArduPlane keeps no hold time at a waypoint",
            );
            set(
                &mut k,
                "param2",
                to_u(p2, 255.0),
                "ArduPlane keeps the acceptance radius as whole metres up to 255",
            );
            set(
                &mut k,
                "param3",
                to_u(p3, 255.0),
                "ArduPlane keeps the pass radius as whole metres up to 255",
            );
            set(
                &mut k,
                "param4",
                0.0,
                "ArduPlane keeps no yaw at a waypoint",
            );
        }
        MAV_CMD_NAV_LOITER_TIME => {
            set(
                &mut k,
                "param1",
                to_u(p1, 65535.0),
                "ArduPilot keeps the loiter time as whole seconds",
            );
            set(
                &mut k,
                "param2",
                0.0,
                "ArduPilot keeps no heading flag for a timed loiter",
            );
            set(
                &mut k,
                "param3",
                sign(p3),
                "ArduPilot keeps only the loiter direction and flies WP_LOITER_RAD",
            );
            set(
                &mut k,
                "param4",
                flag(p4),
                "ArduPilot keeps the exit flag as 0/1",
            );
        }
        MAV_CMD_NAV_TAKEOFF => {
            set(
                &mut k,
                "param1",
                to_u(p1, 65535.0),
                "ArduPilot keeps the take-off pitch as whole degrees",
            );
            for f in ["param2", "param3", "param4"] {
                set(&mut k, f, 0.0, "ArduPilot keeps only the take-off pitch");
            }
        }
        MAV_CMD_NAV_LAND => {
            set(
                &mut k,
                "param1",
                to_u(p1, 65535.0),
                "ArduPilot keeps the abort altitude as whole metres",
            );
            set(
                &mut k,
                "param2",
                0.0,
                "ArduPilot keeps no precision-land mode",
            );
            set(
                &mut k,
                "param3",
                0.0,
                "ArduPilot keeps no landing altitude here",
            );
            set(
                &mut k,
                "param4",
                sign(p4),
                "ArduPilot keeps only the landing direction",
            );
        }
        MAV_CMD_NAV_RETURN_TO_LAUNCH => {
            for f in ["param1", "param2", "param3", "param4"] {
                set(&mut k, f, 0.0, "RTL has no parameters on ArduPilot");
            }
        }
        MAV_CMD_DO_JUMP => {
            set(
                &mut k,
                "param1",
                to_u(p1, 65535.0),
                "ArduPilot keeps the jump target as an integer",
            );
            set(
                &mut k,
                "param2",
                p2.trunc().clamp(-32768.0, 32767.0),
                "ArduPilot keeps the repeat count as an integer",
            );
            set(&mut k, "param3", 0.0, "DO_JUMP has no param3");
            set(&mut k, "param4", 0.0, "DO_JUMP has no param4");
        }
        MAV_CMD_DO_CHANGE_SPEED => {
            set(
                &mut k,
                "param1",
                to_u(p1, 255.0),
                "ArduPilot keeps the speed type as a byte",
            );
            set(
                &mut k,
                "param4",
                0.0,
                "ArduPilot keeps no param4 for DO_CHANGE_SPEED",
            );
        }
        MAV_CMD_DO_DIGICAM_CONTROL => {
            let why = "ArduPilot keeps camera controls as bytes";
            set(&mut k, "param1", to_u(p1, 255.0), why);
            set(&mut k, "param2", to_u(p2, 255.0), why);
            set(&mut k, "param3", p3.trunc().clamp(-128.0, 127.0), why);
            set(&mut k, "param4", to_u(p4, 255.0), why);
        }
        _ => {}
    }
    if positional(sent.command) {
        // A Location: altitude in whole centimetres, frames 5/6/11 as 0/3/10.
        let cm = (f64::from(sent.z) * 100.0).trunc() / 100.0;
        set(
            &mut k,
            "z",
            cm as f32,
            "ArduPilot keeps altitudes in whole centimetres",
        );
        let plain = match sent.frame.to_u8() {
            Some(5) => Some(0),
            Some(6) => Some(3),
            Some(11) => Some(10),
            f => f,
        };
        if let Some(f) = plain.and_then(MavFrame::from_u8) {
            k.item.frame = f;
        }
    } else {
        k.item.frame = MavFrame::MAV_FRAME_GLOBAL;
        if sent.command == MAV_CMD_DO_DIGICAM_CONTROL {
            k.item.x = sent.x & 0xFF;
            k.item.y = sent.y & 0xFF;
        } else if matches!(
            sent.command,
            MAV_CMD_NAV_RETURN_TO_LAUNCH | MAV_CMD_DO_JUMP | MAV_CMD_DO_CHANGE_SPEED
        ) {
            k.item.x = 0;
            k.item.y = 0;
        }
        if !matches!(
            sent.command,
            MAV_CMD_NAV_RETURN_TO_LAUNCH
                | MAV_CMD_DO_JUMP
                | MAV_CMD_DO_CHANGE_SPEED
                | MAV_CMD_DO_DIGICAM_CONTROL
        ) {
            return k;
        }
        if k.item.x != sent.x || k.item.y != sent.y {
            k.lost.push(Lost {
                field: "x/y",
                why: "ArduPilot keeps no position for a command without one",
            });
        }
        set(
            &mut k,
            "z",
            0.0,
            "ArduPilot keeps no altitude for a command without a position",
        );
    }
    k
}

/// PX4's yaw: degrees to radians, wrapped to [0, 2π), and back, in f32 (NaN stays NaN).
fn px4_yaw(deg: f32) -> f32 {
    let r = deg.to_radians();
    let two_pi = 2.0 * std::f32::consts::PI;
    let wrapped = if (0.0..two_pi).contains(&r) || !r.is_finite() {
        r
    } else {
        r - two_pi * (r / two_pi).floor()
    };
    wrapped.to_degrees()
}

fn px4(sent: &MISSION_ITEM_INT_DATA) -> Kept {
    use MavCmd::*;
    let mut k = Kept {
        item: sent.clone(),
        lost: Vec::new(),
    };
    if sent.frame == MavFrame::MAV_FRAME_MISSION {
        // Items without a position keep every param (`mission_item_s::params`).
        return k;
    }
    let (p2, p4) = (sent.param2, sent.param4);
    let yaw = "PX4 keeps the yaw wrapped to 0–360°";
    match sent.command {
        MAV_CMD_NAV_WAYPOINT => {
            set(
                &mut k,
                "param3",
                0.0,
                "PX4 keeps no pass radius at a waypoint",
            );
            set(&mut k, "param4", px4_yaw(p4), yaw);
        }
        MAV_CMD_NAV_LOITER_TIME => {
            set(
                &mut k,
                "param2",
                flag(p2),
                "PX4 keeps the heading flag as 0/1",
            );
            set(&mut k, "param4", flag(p4), "PX4 keeps the exit flag as 0/1");
        }
        MAV_CMD_NAV_TAKEOFF => {
            for f in ["param1", "param2", "param3"] {
                set(&mut k, f, 0.0, "PX4 keeps only the take-off yaw");
            }
            set(&mut k, "param4", px4_yaw(p4), yaw);
        }
        MAV_CMD_NAV_LAND => {
            set(&mut k, "param1", 0.0, "PX4 keeps no abort altitude");
            set(
                &mut k,
                "param2",
                to_u(p2, 65535.0),
                "PX4 keeps the precision-land mode as an integer",
            );
            set(&mut k, "param3", 0.0, "PX4 keeps no landing altitude here");
            set(&mut k, "param4", px4_yaw(p4), yaw);
        }
        _ => {}
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::MavAutopilot;

    fn item(command: MavCmd, frame: MavFrame, params: [f32; 4], z: f32) -> MISSION_ITEM_INT_DATA {
        MISSION_ITEM_INT_DATA {
            command,
            frame,
            param1: params[0],
            param2: params[1],
            param3: params[2],
            param4: params[3],
            x: -353_632_620,
            y: 1_491_652_370,
            z,
            autocontinue: 1,
            ..Default::default()
        }
    }

    #[test]
    fn ardupilot_keeps_a_loiters_direction_not_its_radius() {
        let loiter = item(
            MavCmd::MAV_CMD_NAV_LOITER_TIME,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            [120.0, 0.0, 70.0, 1.0],
            1500.009,
        );
        let k = kept(Autopilot::ArduPilot, &loiter);
        assert_eq!(
            (k.item.param1, k.item.param3, k.item.param4),
            (120.0, 1.0, 1.0)
        );
        assert!((k.item.z - 1500.0).abs() < 1e-3, "{}", k.item.z);
        let fields: Vec<&str> = k.lost.iter().map(|l| l.field).collect();
        assert_eq!(fields, ["param3", "z"]);
        // Counter-clockwise survives as -1.
        let ccw = MISSION_ITEM_INT_DATA {
            param3: -70.0,
            ..loiter.clone()
        };
        assert_eq!(kept(Autopilot::ArduPilot, &ccw).item.param3, -1.0);
        // PX4 keeps the radius; nothing is known of other vehicles, so nothing changes.
        assert!(kept(Autopilot::Px4, &loiter).lost.is_empty());
        let generic = Autopilot::Other(MavAutopilot::MAV_AUTOPILOT_GENERIC);
        assert_eq!(kept(generic, &loiter).item, loiter);
    }

    #[test]
    fn ardupilot_reads_items_without_a_position_back_in_frame_0_at_0_0_0() {
        let rtl = item(
            MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
            MavFrame::MAV_FRAME_MISSION,
            [0.0; 4],
            0.0,
        );
        let k = kept(
            Autopilot::ArduPilot,
            &MISSION_ITEM_INT_DATA { x: 0, y: 0, ..rtl },
        );
        assert_eq!(
            (k.item.frame, k.item.x, k.item.y, k.item.z),
            (MavFrame::MAV_FRAME_GLOBAL, 0, 0, 0.0)
        );
        assert!(k.lost.is_empty(), "{:?}", k.lost);
    }

    #[test]
    fn px4_keeps_takeoff_yaw_only_and_wraps_it() {
        let takeoff = item(
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            [15.0, 0.0, 0.0, -90.0],
            100.0,
        );
        let k = kept(Autopilot::Px4, &takeoff);
        assert_eq!(k.item.param1, 0.0);
        assert!((k.item.param4 - 270.0).abs() < 1e-3, "{}", k.item.param4);
        assert_eq!(k.lost.len(), 2);
    }
}
