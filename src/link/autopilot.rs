//! What sortie knows about each kind of autopilot: how to talk to it (which transfer strategy),
//! what it keeps of a mission item and what it gives back in its place, and the parameters
//! that say whether it will fly a mission as planned.
//!
//! Read from the autopilots' own source (and, for ArduPilot, seen on ArduPlane SITL):
//! - PX4 `src/modules/mavlink/mavlink_mission.cpp`: `parse_mavlink_mission_item` keeps, per
//!   command, only the fields its `mission_item_s` has, and `format_mavlink_mission_item` writes
//!   the rest back as 0 (or as the flags it stored: `force_heading`, `loiter_exit_xtrack`);
//!   global items read back in the `_INT` frames when asked with MISSION_REQUEST_INT.
//! - ArduPilot `libraries/AP_Mission/AP_Mission.cpp` (`mavlink_int_to_mission_cmd`,
//!   `mission_cmd_to_mavlink_int`): item 0 is the vehicle's home; NAV_LOITER_TIME keeps only the
//!   direction of its radius (param3 reads back as ±1, the radius is the vehicle's
//!   WP_LOITER_RAD); items without a position read back in frame 0.
//! - Anything else (MAVSDK's `MissionRawServer`, other vehicles): nothing is assumed, every field
//!   must come back as sent.

use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavAutopilot, MavCmd, MavMissionResult};

/// How the mission transfers talk to a vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Strategy {
    /// [`Strategy::Pipelined`] for ArduPilot, [`Strategy::Spec`] for everything else.
    #[default]
    Auto,
    /// The protocol as written: one message in flight, the vehicle asks for each item, and
    /// only the message that went unanswered is sent again.
    Spec,
    /// Items sent ahead of the vehicle's requests and several download requests in flight:
    /// ArduPilot takes any item whose seq is the one it wants next and answers any request in
    /// any order, so a transfer does not cost one round trip per item.
    Pipelined,
}

impl Strategy {
    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Auto => "auto",
            Strategy::Spec => "spec",
            Strategy::Pipelined => "pipelined",
        }
    }
}

/// The autopilot a HEARTBEAT names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Autopilot {
    ArduPilot,
    Px4,
    /// Any other (MAVSDK's vehicle side says MAV_AUTOPILOT_GENERIC).
    Other(MavAutopilot),
}

/// One vehicle parameter that decides whether a mission is flown as planned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitParam {
    /// The names to ask for, newest first (ArduPlane renamed several in 4.5).
    pub names: &'static [&'static str],
    pub limit: Limit,
    /// What one unit of the parameter is in the limit's unit (cm/s → m/s is 0.01).
    pub scale: f64,
}

/// What a limit parameter bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// The highest airspeed the autopilot will fly, m/s (a faster DO_CHANGE_SPEED is ignored).
    AirspeedMax,
    /// The airspeed it cruises at when a mission sets none, m/s.
    AirspeedCruise,
    /// The bank it will not exceed, degrees: with the speed, the tightest turn it flies.
    BankMax,
    /// How close counts as reaching a waypoint, m.
    WaypointRadius,
}

const ARDUPLANE_LIMITS: &[LimitParam] = &[
    LimitParam {
        names: &["AIRSPEED_MAX", "ARSPD_FBW_MAX"],
        limit: Limit::AirspeedMax,
        scale: 1.0,
    },
    LimitParam {
        names: &["AIRSPEED_CRUISE"],
        limit: Limit::AirspeedCruise,
        scale: 1.0,
    },
    LimitParam {
        names: &["TRIM_ARSPD_CM"],
        limit: Limit::AirspeedCruise,
        scale: 0.01,
    },
    LimitParam {
        names: &["ROLL_LIMIT_DEG"],
        limit: Limit::BankMax,
        scale: 1.0,
    },
    LimitParam {
        names: &["LIM_ROLL_CD"],
        limit: Limit::BankMax,
        scale: 0.01,
    },
    LimitParam {
        names: &["WP_RADIUS"],
        limit: Limit::WaypointRadius,
        scale: 1.0,
    },
];

const PX4_FW_LIMITS: &[LimitParam] = &[
    LimitParam {
        names: &["FW_AIRSPD_MAX"],
        limit: Limit::AirspeedMax,
        scale: 1.0,
    },
    LimitParam {
        names: &["FW_AIRSPD_TRIM"],
        limit: Limit::AirspeedCruise,
        scale: 1.0,
    },
    LimitParam {
        names: &["FW_R_LIM"],
        limit: Limit::BankMax,
        scale: 1.0,
    },
    LimitParam {
        names: &["NAV_ACC_RAD"],
        limit: Limit::WaypointRadius,
        scale: 1.0,
    },
];

impl Autopilot {
    pub fn from_heartbeat(a: MavAutopilot) -> Self {
        match a {
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => Autopilot::ArduPilot,
            MavAutopilot::MAV_AUTOPILOT_PX4 => Autopilot::Px4,
            other => Autopilot::Other(other),
        }
    }

    pub fn name(self) -> String {
        match self {
            Autopilot::ArduPilot => "ArduPilot".into(),
            Autopilot::Px4 => "PX4".into(),
            Autopilot::Other(a) => format!("{a:?}"),
        }
    }

    /// The strategy `Auto` means for this autopilot.
    pub fn strategy(self, asked: Strategy) -> Strategy {
        match (asked, self) {
            (Strategy::Auto, Autopilot::ArduPilot) => Strategy::Pipelined,
            (Strategy::Auto, _) => Strategy::Spec,
            (s, _) => s,
        }
    }

    /// Whether item 0 is the vehicle's own home, which it fills in itself.
    pub fn replaces_home(self) -> bool {
        self == Autopilot::ArduPilot
    }

    /// The mission as this autopilot takes it. A `.waypoints` file (and sortie's missions) put
    /// the home in item 0, as ArduPilot keeps it; PX4 and every other vehicle take item 0 as
    /// the first item to fly, so for them it is left out and the rest renumbered, as
    /// QGroundControl does (its firmware plugins send a home item to ArduPilot only). DO_JUMP
    /// targets move with the items.
    pub fn mission_for(self, items: &[MISSION_ITEM_INT_DATA]) -> Vec<MISSION_ITEM_INT_DATA> {
        if self.replaces_home() || items.is_empty() {
            return items.to_vec();
        }
        items[1..]
            .iter()
            .enumerate()
            .map(|(i, it)| {
                let mut it = it.clone();
                it.seq = i as u16;
                if it.command == MavCmd::MAV_CMD_DO_JUMP && it.param1 >= 1.0 {
                    it.param1 -= 1.0;
                }
                it.current = u8::from(i == 0);
                it
            })
            .collect()
    }

    /// Whether a download request for an item before the next one moves the vehicle's cursor
    /// back there, so that it then serves only the item after. MAVSDK does
    /// (`SendOutgoingMission::process_mission_request_int`), and so is every vehicle nothing is
    /// known of taken to (walking on from an older item is safe on any that answers it); PX4
    /// aborts instead and ArduPilot answers any request in any order.
    pub fn goes_back_on_older_requests(self) -> bool {
        matches!(self, Autopilot::Other(_))
    }

    /// Whether the vehicle answers a count that comes again while it receives the upload the
    /// first one started. PX4 asks for item 0 again (`handle_mission_count` in GETLIST, before
    /// any item) and ArduPilot starts over; MAVSDK's MissionRawServer answers nothing (a
    /// "busy" callback to its app) and asks again only on its own 0.5 s timer, so a lost first
    /// request is answered with item 0 itself (see
    /// [`Upload::for_autopilot`](crate::link::upload::Upload::for_autopilot)).
    pub fn answers_count_while_receiving(self) -> bool {
        !matches!(self, Autopilot::Other(_))
    }

    /// Whether the vehicle answers a copy of an upload item that arrives once the upload is
    /// over: PX4 answers a repeat of the last item ACCEPTED again (`handle_mission_item_both`),
    /// ArduPilot any item ERROR (`GCS_MAVLINK::handle_mission_item`); MAVSDK has nobody
    /// listening for items then and answers nothing.
    pub fn answers_items_after_upload(self) -> bool {
        !matches!(self, Autopilot::Other(_))
    }

    /// Whether the vehicle answers an upload item it does not want with a refusal: ArduPilot
    /// does, INVALID_SEQUENCE during an upload (which says what it holds) and ERROR once it is
    /// over (which an upload cannot tell from a vehicle that dropped it). PX4 ("Item sequence
    /// not expected, ignore item", `handle_mission_item_both`) and MAVSDK drop such an item in
    /// silence during an upload, and after it PX4 answers a repeat of the last item ACCEPTED.
    pub fn refuses_unwanted_items(self) -> bool {
        self == Autopilot::ArduPilot
    }

    /// Whether the vehicle answers a list request with a count while it serves a download
    /// already. PX4 does (`handle_mission_request_list` starts the list again for the same
    /// partner) and ArduPilot answers every one; MAVSDK's MissionRawServer serves one download
    /// at a time and sends nothing for a second list request, its count going again only on
    /// its own 0.5 s timer (measured on MAVSDK 4.1), so a lost count is ended with a MISSION_ACK
    /// first, which ends any download it serves.
    pub fn answers_list_while_serving(self) -> bool {
        !matches!(self, Autopilot::Other(_))
    }

    /// How many times the vehicle sends one item of a download before it gives the download up
    /// without a word, if it does. MAVSDK counts every request of an item it has already sent as
    /// a retry and ends the transfer at the fifth send ("In mission_request_int: retries
    /// exceeded", `SendOutgoingMission::process_mission_request_int`), four sends that can be
    /// answered; PX4 and ArduPilot answer every request.
    pub fn download_sends(self) -> Option<u32> {
        matches!(self, Autopilot::Other(_)).then_some(4)
    }

    /// Whether a MISSION_ACK `result` that reaches a download (before the vehicle's count when
    /// `before_count`) is stale rather than the vehicle's answer to it. ERROR is what ArduPilot
    /// answers an upload item that arrives once the upload is over
    /// (`GCS_MAVLINK::handle_mission_item`): copies of the last items of an upload just before,
    /// delayed or resent, answered while the read-back runs. ArduPilot refuses a download only
    /// with DENIED and never aborts one, so from it an ERROR is always stale; before the count
    /// no vehicle has anything of this download to refuse with ERROR.
    pub fn stale_download_error(self, result: MavMissionResult, before_count: bool) -> bool {
        result == MavMissionResult::MAV_MISSION_ERROR
            && (before_count || self == Autopilot::ArduPilot)
    }

    /// The limit parameters this autopilot has (none known for others).
    pub fn limit_params(self) -> &'static [LimitParam] {
        match self {
            Autopilot::ArduPilot => ARDUPLANE_LIMITS,
            Autopilot::Px4 => PX4_FW_LIMITS,
            Autopilot::Other(_) => &[],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_pipelines_only_to_ardupilot() {
        assert_eq!(
            Autopilot::ArduPilot.strategy(Strategy::Auto),
            Strategy::Pipelined
        );
        assert_eq!(Autopilot::Px4.strategy(Strategy::Auto), Strategy::Spec);
        let generic = Autopilot::from_heartbeat(MavAutopilot::MAV_AUTOPILOT_GENERIC);
        assert_eq!(generic.strategy(Strategy::Auto), Strategy::Spec);
        assert_eq!(generic.strategy(Strategy::Pipelined), Strategy::Pipelined);
    }

    #[test]
    fn only_ardupilot_gets_the_home_item() {
        let items: Vec<MISSION_ITEM_INT_DATA> = (0..4)
            .map(|i| MISSION_ITEM_INT_DATA {
                seq: i,
                command: if i == 3 {
                    MavCmd::MAV_CMD_DO_JUMP
                } else {
                    MavCmd::MAV_CMD_NAV_WAYPOINT
                },
                param1: if i == 3 { 2.0 } else { 0.0 },
                x: i32::from(i),
                ..Default::default()
            })
            .collect();
        assert_eq!(Autopilot::ArduPilot.mission_for(&items), items);
        let px4 = Autopilot::Px4.mission_for(&items);
        assert_eq!(px4.len(), 3);
        assert_eq!((px4[0].seq, px4[0].x, px4[0].current), (0, 1, 1));
        // The jump to old item 2 now goes to item 1, the same waypoint.
        assert_eq!((px4[2].param1, px4[1].x), (1.0, 2));
    }
}
