//! What one vehicle reports in flight, kept from its messages: the heartbeat (armed, mode), the
//! current item (MISSION_CURRENT), the items it starts (STATUSTEXT "Mission: N ..." and changes
//! of MISSION_CURRENT: ArduPlane coalesces MISSION_ITEM_REACHED and misses items, these two miss
//! none), its position (GLOBAL_POSITION_INT) and its warnings. Pure: time is passed in.

use super::Autopilot;
use crate::flight::flown::TrackPoint;
use crate::units::{LatLon, Metres};
use mavlink::MavHeader;
use mavlink::dialects::common::{MavAutopilot, MavMessage, MavModeFlag, MavSeverity, MavType};
use std::time::Instant;

/// Texts kept (the newest).
const TEXTS: usize = 20;

/// A position joins the flown track once this far from the last one kept: the track is copied
/// whole every second for the fleet's view, and a vehicle reporting at 4 Hz for ten hours would
/// make that 144 000 points. Exposure is exact on straight flight whatever the spacing, and
/// loiter circles (tens of metres of radius and more) keep their shape at this one.
const TRACK_SPACING_M: f64 = 20.0;

#[derive(Debug, Clone)]
pub struct Telemetry {
    system: u8,
    pub autopilot: Option<Autopilot>,
    pub last_heartbeat: Option<Instant>,
    pub armed: bool,
    pub custom_mode: u32,
    /// When it was first seen armed, and when it was next seen disarmed after that.
    pub armed_at: Option<Instant>,
    pub disarmed_at: Option<Instant>,
    /// MISSION_CURRENT: the item being flown, numbered as the mission file numbers it (item 0
    /// the home: PX4 and the others, which keep no home in the mission, number one lower on
    /// the wire), the mission's size (without ArduPilot's home),
    /// and the mission's id where the autopilot sets one.
    pub current: Option<u16>,
    pub total: Option<u16>,
    pub mission_id: Option<u32>,
    pub mission_complete: bool,
    pub position: Option<(LatLon, Metres)>,
    /// Ground track flown from arming to disarming, metres (summed from the positions).
    pub flown_m: f64,
    /// The positions from arming to disarming, timed by the vehicle's clock (GLOBAL_POSITION_INT
    /// time_boot_ms: receipt times would carry the link's jitter, times the time scale).
    pub track: Vec<TrackPoint>,
    /// The last time_boot_ms and the seconds it stands for, counted across its wrap.
    clock: Option<(u32, f64)>,
    /// Items in the order the vehicle started them, with when.
    pub items: Vec<(u16, Instant)>,
    /// MISSION_ITEM_REACHED as received (coalesced by ArduPilot: not every item).
    pub reached: Vec<(u16, Instant)>,
    /// Warnings and worse, the newest last.
    pub texts: Vec<(Instant, String)>,
}

impl Telemetry {
    pub fn new(system: u8) -> Self {
        Telemetry {
            system,
            autopilot: None,
            last_heartbeat: None,
            armed: false,
            custom_mode: 0,
            armed_at: None,
            disarmed_at: None,
            current: None,
            total: None,
            mission_id: None,
            mission_complete: false,
            position: None,
            flown_m: 0.0,
            track: Vec::new(),
            clock: None,
            items: Vec::new(),
            reached: Vec::new(),
            texts: Vec::new(),
        }
    }

    /// The flight mode's name as the autopilot calls it.
    pub fn mode(&self) -> String {
        match self.autopilot {
            Some(Autopilot::ArduPilot) => arduplane_mode(self.custom_mode),
            Some(Autopilot::Px4) => px4_mode(self.custom_mode),
            _ => format!("{}", self.custom_mode),
        }
    }

    /// Flown and back on the ground: armed once, disarmed since.
    pub fn landed(&self) -> bool {
        self.disarmed_at.is_some()
    }

    /// The vehicle acknowledged an arm command: armed from now, even before a heartbeat says so
    /// (at 1 Hz it may come after the first items at a high time scale).
    pub fn armed_by_command(&mut self, now: Instant) {
        if self.armed_at.is_none() {
            self.armed_at = Some(now);
        }
    }

    /// Between arming and disarming.
    fn in_flight(&self) -> bool {
        self.armed_at.is_some() && self.disarmed_at.is_none()
    }

    /// Seconds by the vehicle's clock at `ms`: a step back (a reboot, or the mock's flight clock
    /// starting) counts as no time.
    fn vehicle_s(&mut self, ms: u32) -> f64 {
        let s = match self.clock {
            None => f64::from(ms) / 1000.0,
            Some((last, s)) => {
                let step = ms.wrapping_sub(last);
                s + if step < 1 << 31 {
                    f64::from(step) / 1000.0
                } else {
                    0.0
                }
            }
        };
        self.clock = Some((ms, s));
        s
    }

    /// The mission file's number of an item the vehicle numbers `seq`.
    fn file_seq(&self, seq: u16) -> u16 {
        match self.autopilot {
            Some(a) if !a.replaces_home() => seq.saturating_add(1),
            _ => seq,
        }
    }

    fn started(&mut self, seq: u16, now: Instant) {
        // A repeat of one of the last few (MISSION_CURRENT after "Mission: N", or a
        // streamed MISSION_CURRENT after the DO items that followed its nav item) is not new.
        if !self.items.iter().rev().take(4).any(|(s, _)| *s == seq) {
            self.items.push((seq, now));
        }
    }

    pub fn on_message(&mut self, now: Instant, header: &MavHeader, msg: &MavMessage) {
        if header.system_id != u32::from(self.system) {
            return;
        }
        match msg {
            MavMessage::HEARTBEAT(hb)
                if hb.mavtype != MavType::MAV_TYPE_GCS
                    && hb.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID =>
            {
                self.autopilot = Some(Autopilot::from_heartbeat(hb.autopilot));
                self.last_heartbeat = Some(now);
                self.custom_mode = hb.custom_mode;
                let armed = hb
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                if armed && self.armed_at.is_none() {
                    self.armed_at = Some(now);
                }
                if !armed && self.armed && self.armed_at.is_some() {
                    self.disarmed_at = Some(now);
                }
                self.armed = armed;
            }
            MavMessage::MISSION_CURRENT(mc) => {
                let seq = self.file_seq(mc.seq);
                if self.current != Some(seq) && self.in_flight() {
                    self.started(seq, now);
                }
                self.current = Some(seq);
                if mc.total != 0 {
                    self.total = Some(mc.total);
                }
                if mc.mission_id != 0 {
                    self.mission_id = Some(mc.mission_id);
                }
                self.mission_complete = mc.mission_state
                    == mavlink::dialects::common::MissionState::MISSION_STATE_COMPLETE;
            }
            MavMessage::MISSION_ITEM_REACHED(r) => {
                let seq = self.file_seq(r.seq);
                self.reached.push((seq, now));
            }
            MavMessage::GLOBAL_POSITION_INT(p) => {
                let at = LatLon::new(f64::from(p.lat) / 1e7, f64::from(p.lon) / 1e7);
                // From the arm command's answer on, not the next heartbeat's: at a high time
                // scale a heartbeat second is many minutes of flight.
                if let Some((before, _)) = self.position
                    && self.in_flight()
                {
                    self.flown_m += crate::flight::vehicle::ground_distance(before, at).0;
                }
                self.position = Some((at, Metres(f64::from(p.alt) / 1000.0)));
                let t_s = self.vehicle_s(p.time_boot_ms);
                let far = self.track.last().is_none_or(|last| {
                    crate::flight::vehicle::ground_distance(last.at, at).0 >= TRACK_SPACING_M
                });
                if self.in_flight() && far {
                    self.track.push(TrackPoint { at, t_s });
                }
            }
            MavMessage::STATUSTEXT(t) => {
                let text = t.text.to_str().unwrap_or("").trim().to_owned();
                if let Some(seq) = mission_item(&text) {
                    self.started(seq, now);
                } else if (t.severity as u32) <= MavSeverity::MAV_SEVERITY_WARNING as u32
                    && !text.is_empty()
                {
                    self.texts.push((now, text));
                    if self.texts.len() > TEXTS {
                        self.texts.remove(0);
                    }
                }
            }
            _ => {}
        }
    }
}

/// N of ArduPilot's "Mission: N NAME" (AP_Mission::start_command).
pub fn mission_item(text: &str) -> Option<u16> {
    let rest = text.strip_prefix("Mission: ")?;
    rest.split_whitespace().next()?.parse().ok()
}

/// ArduPlane's flight modes (ArduPlane/mode.h, enum Mode::Number).
fn arduplane_mode(m: u32) -> String {
    let name = match m {
        0 => "MANUAL",
        1 => "CIRCLE",
        2 => "STABILIZE",
        3 => "TRAINING",
        4 => "ACRO",
        5 => "FBWA",
        6 => "FBWB",
        7 => "CRUISE",
        8 => "AUTOTUNE",
        10 => "AUTO",
        11 => "RTL",
        12 => "LOITER",
        13 => "TAKEOFF",
        14 => "AVOID_ADSB",
        15 => "GUIDED",
        _ => return format!("mode {m}"),
    };
    name.to_owned()
}

/// PX4's main mode (byte 2) and auto sub mode (byte 3) of px4_custom_mode.
fn px4_mode(m: u32) -> String {
    let main = (m >> 16) & 0xFF;
    let sub = (m >> 24) & 0xFF;
    let name = match (main, sub) {
        (1, _) => "MANUAL",
        (2, _) => "ALTCTL",
        (3, _) => "POSCTL",
        (4, 2) => "TAKEOFF",
        (4, 3) => "LOITER",
        (4, 4) => "MISSION",
        (4, 5) => "RTL",
        (4, 6) => "LAND",
        (4, _) => "AUTO",
        (5, _) => "ACRO",
        (6, _) => "OFFBOARD",
        (7, _) => "STABILIZED",
        _ => return format!("mode {m:#x}"),
    };
    name.to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{
        GLOBAL_POSITION_INT_DATA, HEARTBEAT_DATA, MISSION_CURRENT_DATA, STATUSTEXT_DATA,
    };

    fn h(system: u32) -> MavHeader {
        MavHeader {
            system_id: system,
            component_id: 1,
            sequence: 0,
        }
    }

    fn hb(armed: bool) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 10,
            mavtype: MavType::MAV_TYPE_FIXED_WING,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: if armed {
                MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            } else {
                MavModeFlag::empty()
            },
            ..Default::default()
        })
    }

    fn text(s: &str) -> MavMessage {
        MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity: MavSeverity::MAV_SEVERITY_INFO,
            text: s.into(),
            ..Default::default()
        })
    }

    fn current(seq: u16) -> MavMessage {
        MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq,
            total: 9,
            ..Default::default()
        })
    }

    fn position(lat: f64, ms: u32) -> MavMessage {
        MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: ms,
            lat: (lat * 1e7) as i32,
            lon: 1_491_652_370,
            ..Default::default()
        })
    }

    /// The track runs from the arm command's answer to the disarm, timed by the vehicle's clock
    /// across its wrap, without the positions that barely moved.
    #[test]
    fn the_track_is_kept_from_arming_to_disarming_on_the_vehicles_clock() {
        let mut t = Telemetry::new(3);
        let now = Instant::now();
        t.on_message(now, &h(3), &position(-35.0, 1_000));
        assert!(t.track.is_empty(), "not armed yet");
        t.armed_by_command(now);
        let near_wrap = u32::MAX - 499;
        for (lat, ms) in [
            (-35.001, near_wrap),
            (-35.001_01, near_wrap.wrapping_add(100)), // a metre on: not kept
            (-35.002, near_wrap.wrapping_add(1_500)),  // past the wrap: 1.5 s on
            (-35.003, 200),                            // a step back: no time
        ] {
            t.on_message(now, &h(3), &position(lat, ms));
        }
        let times: Vec<f64> = t.track.iter().map(|p| p.t_s).collect();
        assert_eq!(times.len(), 3, "{times:?}");
        assert!((times[1] - times[0] - 1.5).abs() < 1e-9 && times[2] == times[1]);
        assert!(t.flown_m > 200.0, "{}", t.flown_m);
        t.on_message(now, &h(3), &hb(true));
        t.on_message(now, &h(3), &hb(false));
        t.on_message(now, &h(3), &position(-35.1, 300));
        assert_eq!(t.track.len(), 3, "nothing after the disarm");
    }

    /// PX4 numbers from the first item after the home and says nothing per item: its
    /// MISSION_CURRENT alone gives the items, in the file's numbering.
    #[test]
    fn px4_items_come_from_mission_current_in_the_files_numbering() {
        let mut t = Telemetry::new(5);
        let now = Instant::now();
        let px4 = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: (4 << 16) | (4 << 24),
            mavtype: MavType::MAV_TYPE_FIXED_WING,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            ..Default::default()
        });
        t.on_message(now, &h(5), &px4);
        for seq in [0, 1, 2, 2, 3] {
            t.on_message(now, &h(5), &current(seq));
        }
        let seqs: Vec<u16> = t.items.iter().map(|(s, _)| *s).collect();
        assert_eq!(seqs, vec![1, 2, 3, 4]);
        assert_eq!(t.current, Some(4));
        assert_eq!(t.mode(), "MISSION");
    }

    #[test]
    fn items_come_in_order_from_texts_and_mission_current_without_repeats() {
        let mut t = Telemetry::new(3);
        let now = Instant::now();
        t.on_message(now, &h(3), &hb(true));
        for m in [
            current(1),
            text("Mission: 1 Takeoff"),
            text("Mission: 2 ChangeSpeed"),
            current(1), // streamed again after the DO item
            current(3), // its text lost
            current(3),
            text("Mission: 4 WP"),
            current(4),
        ] {
            t.on_message(now, &h(3), &m);
        }
        // Another vehicle's traffic never counts.
        t.on_message(now, &h(4), &text("Mission: 7 WP"));
        let seqs: Vec<u16> = t.items.iter().map(|(s, _)| *s).collect();
        assert_eq!(seqs, vec![1, 2, 3, 4]);
        assert_eq!(t.mode(), "AUTO");
        t.on_message(now, &h(3), &hb(false));
        assert!(t.landed());
    }
}
