//! A mission's own timeline and where a vehicle flying it stands against it. Pure.
//!
//! The timeline is walked on the mission's items as the autopilot flies them: from the home
//! (item 0) leg by leg along the great circle at the mission's airspeed (DO_CHANGE_SPEED, else
//! the airframe's cruise speed), NAV_LOITER_TIME holding for its time once there, RTL flying
//! home. It starts at the sortie's take-off hour of the plan. Climb is flown on the way to the
//! first point (the planner puts the climb-out point there), so it takes no time of its own.

use super::vehicle::ground_distance;
use crate::units::{Hours, Km, LatLon};
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame};

/// Within this of a loiter's point a vehicle is taken to be loitering (it circles at its
/// loiter radius, tens to hundreds of metres).
const AT_LOITER_M: f64 = 1000.0;

/// One item of the mission on the timeline, in seconds after take-off.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedItem {
    pub seq: u16,
    pub command: MavCmd,
    /// Where it flies to (nav items with a position; RTL: home).
    pub at: Option<LatLon>,
    /// When it becomes the current item, when the point is reached, and when the item is done
    /// (after a loiter's time).
    pub start_s: f64,
    pub arrive_s: f64,
    pub done_s: f64,
    /// The airspeed of the leg to it, m/s.
    pub speed_mps: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    pub takeoff: Hours,
    pub items: Vec<PlannedItem>,
    /// Ground track, home to home.
    pub length: Km,
}

fn position(it: &MISSION_ITEM_INT_DATA) -> Option<LatLon> {
    #[allow(deprecated)]
    let global = matches!(
        it.frame,
        MavFrame::MAV_FRAME_GLOBAL
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
            | MavFrame::MAV_FRAME_GLOBAL_INT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT
            | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
    );
    (global && (it.x != 0 || it.y != 0))
        .then(|| LatLon::new(f64::from(it.x) / 1e7, f64::from(it.y) / 1e7))
}

impl Timeline {
    /// The timeline of `items` (a `.waypoints` mission: item 0 the home) taking off at
    /// `takeoff` at `cruise_mps` until a DO_CHANGE_SPEED says otherwise.
    pub fn of(items: &[MISSION_ITEM_INT_DATA], takeoff: Hours, cruise_mps: f64) -> Self {
        let home = items.first().and_then(position);
        let mut here = home;
        let mut t = 0.0;
        let mut speed = cruise_mps.max(0.1);
        let mut length = 0.0;
        let mut out = Vec::with_capacity(items.len());
        for it in items.iter().skip(1) {
            let start = t;
            let target = match it.command {
                MavCmd::MAV_CMD_DO_CHANGE_SPEED => {
                    // Airspeed or ground speed; -1 or 0 leave it.
                    if it.param2 > 0.0 && it.param1 <= 1.0 {
                        speed = f64::from(it.param2);
                    }
                    None
                }
                MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH => home,
                MavCmd::MAV_CMD_NAV_WAYPOINT
                | MavCmd::MAV_CMD_NAV_LOITER_TIME
                | MavCmd::MAV_CMD_NAV_LOITER_TURNS
                | MavCmd::MAV_CMD_NAV_LOITER_UNLIM
                | MavCmd::MAV_CMD_NAV_LOITER_TO_ALT
                | MavCmd::MAV_CMD_NAV_LAND
                | MavCmd::MAV_CMD_NAV_SPLINE_WAYPOINT => position(it),
                _ => None,
            };
            if let (Some(to), Some(from)) = (target, here) {
                let d = ground_distance(from, to).0;
                length += d;
                t += d / speed;
            }
            let arrive = t;
            if it.command == MavCmd::MAV_CMD_NAV_LOITER_TIME {
                t += f64::from(it.param1.max(0.0));
            }
            if target.is_some() {
                here = target;
            }
            out.push(PlannedItem {
                seq: it.seq,
                command: it.command,
                at: target,
                start_s: start,
                arrive_s: arrive,
                done_s: t,
                speed_mps: speed,
            });
        }
        Timeline {
            takeoff,
            items: out,
            length: Km(length / 1000.0),
        }
    }

    /// The planned landing: take-off plus the whole timeline.
    pub fn landing(&self) -> Hours {
        Hours(self.takeoff.0 + self.items.last().map_or(0.0, |i| i.done_s) / 3600.0)
    }

    pub fn item(&self, seq: u16) -> Option<&PlannedItem> {
        self.items.iter().find(|i| i.seq == seq)
    }

    /// The plan hour at which a vehicle flying to item `current` should stand where it is
    /// (`at`), at plan hour `now`: on a leg, the arrival less the distance still to fly at the
    /// leg's speed; while it is at a loiter point, any moment of the loiter.
    pub fn expected(&self, current: u16, at: Option<LatLon>, now: Hours) -> Option<Hours> {
        let it = self.item(current)?;
        let now_s = (now.0 - self.takeoff.0) * 3600.0;
        // An item without a point of its own (the take-off: climbing toward the first point)
        // is measured on the way to the next item that has one.
        let start_s = it.start_s;
        let it = match it.at {
            Some(_) => it,
            None => self
                .items
                .iter()
                .find(|n| n.seq > current && n.at.is_some())
                .unwrap_or(it),
        };
        let s = match (it.at, at) {
            (Some(target), Some(here)) => {
                let d = ground_distance(here, target).0;
                if it.done_s > it.arrive_s && d <= AT_LOITER_M {
                    now_s.clamp(it.arrive_s, it.done_s)
                } else {
                    (it.arrive_s - d / it.speed_mps).clamp(start_s.min(it.arrive_s), it.arrive_s)
                }
            }
            _ => start_s,
        };
        Some(Hours(self.takeoff.0 + s / 3600.0))
    }

    /// How far `at` is from item `current`'s point.
    pub fn distance_to(&self, current: u16, at: LatLon) -> Option<Km> {
        let target = self.item(current)?.at?;
        Some(Km(ground_distance(at, target).0 / 1000.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wp(seq: u16, command: MavCmd, lat: f64, lon: f64) -> MISSION_ITEM_INT_DATA {
        MISSION_ITEM_INT_DATA {
            seq,
            command,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            x: (lat * 1e7).round() as i32,
            y: (lon * 1e7).round() as i32,
            z: 100.0,
            ..Default::default()
        }
    }

    #[test]
    fn legs_take_their_length_at_the_mission_speed_and_loiters_their_time() {
        // 0.1 degree of latitude is 11.12 km on the mean sphere (a home at 0, 0 is no position).
        let speed = MISSION_ITEM_INT_DATA {
            seq: 1,
            command: MavCmd::MAV_CMD_DO_CHANGE_SPEED,
            frame: MavFrame::MAV_FRAME_MISSION,
            param2: 50.0,
            ..Default::default()
        };
        let mut loiter = wp(3, MavCmd::MAV_CMD_NAV_LOITER_TIME, 10.2, 0.0);
        loiter.param1 = 600.0;
        let items = vec![
            wp(0, MavCmd::MAV_CMD_NAV_WAYPOINT, 10.0, 0.0),
            speed,
            wp(2, MavCmd::MAV_CMD_NAV_WAYPOINT, 10.1, 0.0),
            loiter,
            MISSION_ITEM_INT_DATA {
                seq: 4,
                command: MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
                ..Default::default()
            },
        ];
        let t = Timeline::of(&items, Hours(2.0), 20.0);
        let leg = 0.1f64.to_radians() * 6_371_008.8;
        assert!((t.item(2).unwrap().arrive_s - leg / 50.0).abs() < 1e-6);
        assert!((t.item(3).unwrap().done_s - (2.0 * leg / 50.0 + 600.0)).abs() < 1e-6);
        assert!((t.landing().0 - (2.0 + (4.0 * leg / 50.0 + 600.0) / 3600.0)).abs() < 1e-9);
        assert!((t.length.0 - 4.0 * leg / 1000.0).abs() < 1e-6);
        // Halfway along the leg to item 2, at the time the plan has it there: on time.
        let half = Hours(2.0 + leg / 100.0 / 3600.0);
        let e = t.expected(2, Some(LatLon::new(10.05, 0.0)), half).unwrap();
        assert!((e.0 - half.0).abs() * 3600.0 < 1.0);
        // Still at home then: the whole half leg (1.85 min) behind.
        let e = t.expected(2, Some(LatLon::new(10.0, 0.0)), half).unwrap();
        assert!((half.0 - e.0) * 60.0 > 1.5);
        // At the loiter point during its loiter: on time, whenever in it.
        let mid = Hours(2.0 + (2.0 * leg / 50.0 + 300.0) / 3600.0);
        let e = t.expected(3, Some(LatLon::new(10.2, 0.0)), mid).unwrap();
        assert!((e.0 - mid.0).abs() < 1e-9);
    }
}
