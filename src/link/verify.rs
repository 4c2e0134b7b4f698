//! Compare a mission read back from a vehicle with the one uploaded, item by item, by what the
//! items mean to the vehicle rather than by their bytes.
//!
//! Equal for every vehicle: command and autocontinue exactly; x/y exactly (integers, degE7 in
//! global frames); params and z as f32 within a few ulps, a NaN param as NaN or 0 (ArduPilot
//! and PX4 store no "unset"); the frame, with a global frame and its `_INT` twin taken as one
//! (0 ≡ 5, 3 ≡ 6, 10 ≡ 11: PX4 answers MISSION_REQUEST_INT in the `_INT` frames, ArduPilot in
//! the plain ones). `current` is not compared: the vehicle owns it.
//! What a given autopilot is known not to keep ([`storage::kept`]: ArduPilot's home in item 0,
//! its loiter radius, PX4's take-off params, …) is listed as a note; every other difference
//! fails.

use super::LinkError;
use super::autopilot::Autopilot;
use super::storage;
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavFrame};
use num_traits::ToPrimitive;

/// What verification found beyond "equal": the fields the vehicle rewrote in a way its
/// autopilot is known to (the home it keeps in item 0, a field it does not store).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VerifyReport {
    pub items: usize,
    pub notes: Vec<Note>,
}

/// One kind of known rewrite, and the items it was seen on.
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    /// What was rewritten, e.g. "NAV_LOITER_TIME param3".
    pub what: String,
    /// An example: sent, read back.
    pub sent: String,
    pub got: String,
    pub why: &'static str,
    pub items: Vec<u16>,
}

impl std::fmt::Display for Note {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.items.len();
        let first = self.items.first().copied().unwrap_or_default();
        let at = if n == 1 {
            format!("item {first}")
        } else {
            format!("{n} items from {first}")
        };
        write!(
            f,
            "{} ({at}): sent {}, read back {}: {}",
            self.what, self.sent, self.got, self.why
        )
    }
}

/// Notes gathered by what was rewritten.
#[derive(Default)]
struct Notes(Vec<Note>);

impl Notes {
    fn add(&mut self, seq: u16, what: String, sent: String, got: String, why: &'static str) {
        match self.0.iter_mut().find(|n| n.what == what) {
            Some(n) => n.items.push(seq),
            None => self.0.push(Note {
                what,
                sent,
                got,
                why,
                items: vec![seq],
            }),
        }
    }
}

/// A command's name without the enum's prefix.
fn command_name(item: &MISSION_ITEM_INT_DATA) -> String {
    let name = format!("{:?}", item.command);
    name.strip_prefix("MAV_CMD_").unwrap_or(&name).to_owned()
}

fn close(sent: f32, got: f32) -> bool {
    if sent.is_nan() {
        return got.is_nan() || got == 0.0;
    }
    if got.is_nan() {
        return false;
    }
    let scale = sent.abs().max(got.abs()).max(1.0);
    (sent - got).abs() <= 4.0 * f32::EPSILON * scale
}

/// The plain frame a global `_INT` frame stands for.
fn plain(frame: MavFrame) -> Option<u8> {
    match frame.to_u8()? {
        5 => Some(0),
        6 => Some(3),
        11 => Some(10),
        f => Some(f),
    }
}

fn mismatch(seq: u16, field: &'static str, sent: String, got: String) -> LinkError {
    LinkError::VerifyMismatch {
        seq,
        field,
        sent,
        got,
    }
}

/// The first real difference between what the vehicle should hold of one sent item (what its
/// autopilot keeps, [`storage::kept`]) and what it read back; fields the autopilot is known not
/// to keep go to `notes`.
fn compare_item(
    s: &MISSION_ITEM_INT_DATA,
    g: &MISSION_ITEM_INT_DATA,
    autopilot: Autopilot,
    notes: &mut Notes,
) -> Result<(), LinkError> {
    let seq = s.seq;
    if s.command != g.command {
        return Err(mismatch(
            seq,
            "command",
            format!("{:?}", s.command),
            format!("{:?}", g.command),
        ));
    }
    let k = storage::kept(autopilot, s);
    let e = &k.item;
    if plain(e.frame) != plain(g.frame) {
        return Err(mismatch(
            seq,
            "frame",
            format!("{:?}", s.frame),
            format!("{:?}", g.frame),
        ));
    }
    let floats = [
        ("param1", s.param1, e.param1, g.param1),
        ("param2", s.param2, e.param2, g.param2),
        ("param3", s.param3, e.param3, g.param3),
        ("param4", s.param4, e.param4, g.param4),
        ("z", s.z, e.z, g.z),
    ];
    for (field, sent, want, got) in floats {
        if !close(want, got) {
            return Err(mismatch(seq, field, sent.to_string(), got.to_string()));
        }
    }
    if e.x != g.x {
        return Err(mismatch(seq, "x", s.x.to_string(), g.x.to_string()));
    }
    if e.y != g.y {
        return Err(mismatch(seq, "y", s.y.to_string(), g.y.to_string()));
    }
    if e.autocontinue != g.autocontinue {
        return Err(mismatch(
            seq,
            "autocontinue",
            s.autocontinue.to_string(),
            g.autocontinue.to_string(),
        ));
    }
    for lost in &k.lost {
        let value = |i: &MISSION_ITEM_INT_DATA| match lost.field {
            "param1" => i.param1.to_string(),
            "param2" => i.param2.to_string(),
            "param3" => i.param3.to_string(),
            "param4" => i.param4.to_string(),
            "z" => i.z.to_string(),
            _ => format!("{}, {}", i.x, i.y),
        };
        notes.add(
            seq,
            format!("{} {}", command_name(s), lost.field),
            value(s),
            value(g),
            lost.why,
        );
    }
    Ok(())
}

/// Check that `got` (read back, in seq order) holds `sent` (as uploaded to that vehicle).
pub fn compare(
    sent: &[MISSION_ITEM_INT_DATA],
    got: &[MISSION_ITEM_INT_DATA],
    autopilot: Autopilot,
) -> Result<VerifyReport, LinkError> {
    if sent.len() != got.len() {
        return Err(LinkError::VerifyCount {
            sent: sent.len(),
            got: got.len(),
        });
    }
    for (i, g) in got.iter().enumerate() {
        if usize::from(g.seq) != i {
            return Err(LinkError::Protocol(format!(
                "read-back item {i} carries seq {}",
                g.seq
            )));
        }
    }
    let mut notes = Notes::default();
    let mut items = sent.iter().zip(got);
    if autopilot.replaces_home()
        && let Some((s, g)) = items.next()
        && compare_item(s, g, autopilot, &mut Notes::default()).is_err()
    {
        let at = |i: &MISSION_ITEM_INT_DATA| {
            format!(
                "{:.7}, {:.7}, {} m",
                f64::from(i.x) / 1e7,
                f64::from(i.y) / 1e7,
                i.z
            )
        };
        notes.add(
            0,
            "home (item 0)".into(),
            at(s),
            at(g),
            "ArduPilot keeps its own home in item 0 (not compared)",
        );
    }
    for (s, g) in items {
        compare_item(s, g, autopilot, &mut notes)?;
    }
    Ok(VerifyReport {
        items: sent.len(),
        notes: notes.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{MavAutopilot, MavCmd};

    const GENERIC: Autopilot = Autopilot::Other(MavAutopilot::MAV_AUTOPILOT_GENERIC);

    fn item(seq: u16, frame: MavFrame, command: MavCmd, params: [f32; 4]) -> MISSION_ITEM_INT_DATA {
        let positional = frame != MavFrame::MAV_FRAME_MISSION;
        MISSION_ITEM_INT_DATA {
            seq,
            frame,
            command,
            x: if positional {
                -353_632_620 + i32::from(seq) * 1000
            } else {
                0
            },
            y: if positional { 1_491_652_370 } else { 0 },
            z: if positional { 584.09 } else { 0.0 },
            param1: params[0],
            param2: params[1],
            param3: params[2],
            param4: params[3],
            autocontinue: 1,
            ..Default::default()
        }
    }

    /// Like a sortie mission: home, take-off, a waypoint, a timed loiter at 70 m, RTL.
    fn mission() -> Vec<MISSION_ITEM_INT_DATA> {
        use MavCmd::*;
        let rel = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT;
        vec![
            item(
                0,
                MavFrame::MAV_FRAME_GLOBAL,
                MAV_CMD_NAV_WAYPOINT,
                [0.0; 4],
            ),
            item(1, rel, MAV_CMD_NAV_TAKEOFF, [15.0, 0.0, 0.0, 0.0]),
            item(2, rel, MAV_CMD_NAV_WAYPOINT, [0.0, 30.0, 0.0, f32::NAN]),
            item(3, rel, MAV_CMD_NAV_LOITER_TIME, [120.0, 0.0, 70.0, 1.0]),
            item(
                4,
                MavFrame::MAV_FRAME_MISSION,
                MAV_CMD_NAV_RETURN_TO_LAUNCH,
                [0.0; 4],
            ),
        ]
    }

    /// What `autopilot` would read back of `sent`, as its source says.
    fn stored(sent: &[MISSION_ITEM_INT_DATA], autopilot: Autopilot) -> Vec<MISSION_ITEM_INT_DATA> {
        sent.iter()
            .map(|s| storage::kept(autopilot, s).item)
            .collect()
    }

    #[test]
    #[allow(deprecated)] // the _INT frames, which PX4 still answers in
    fn what_each_autopilot_keeps_verifies_and_what_it_drops_is_noted() {
        let sent = mission();
        for ap in [Autopilot::ArduPilot, Autopilot::Px4, GENERIC] {
            let report = compare(&sent, &stored(&sent, ap), ap).unwrap();
            let noted: Vec<&str> = report.notes.iter().map(|n| n.what.as_str()).collect();
            match ap {
                // The losses an operator must know of: ArduPilot flies its own loiter radius,
                // PX4 its own take-off pitch.
                Autopilot::ArduPilot => assert_eq!(noted, ["NAV_LOITER_TIME param3"]),
                Autopilot::Px4 => assert_eq!(noted, ["NAV_TAKEOFF param1"]),
                _ => assert!(noted.is_empty(), "{ap:?}: {noted:?}"),
            }
        }
        // ArduPilot's own home in item 0 is a note; PX4's _INT frames are the same frames.
        let mut got = stored(&sent, Autopilot::ArduPilot);
        got[0].x += 12_345;
        let report = compare(&sent, &got, Autopilot::ArduPilot).unwrap();
        assert!(
            report.notes[0].got.contains("-35.3620275"),
            "{}",
            report.notes[0]
        );
        let mut px4 = stored(&sent, Autopilot::Px4);
        px4[1].frame = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
        let notes = compare(&sent, &px4, Autopilot::Px4).unwrap().notes;
        assert_eq!(notes.len(), 1, "{notes:?}");
        // A vehicle nothing is known of must give back every field: ArduPilot's rewrites fail.
        assert!(compare(&sent, &stored(&sent, Autopilot::ArduPilot), GENERIC).is_err());
    }

    #[test]
    fn every_real_difference_is_named() {
        let sent = mission();
        type Change = fn(&mut MISSION_ITEM_INT_DATA);
        let cases: [(&str, Change); 5] = [
            ("x", |i| i.x += 1),
            ("z", |i| i.z += 0.02),
            ("param2", |i| i.param2 = 31.0),
            ("command", |i| i.command = MavCmd::MAV_CMD_NAV_LOITER_TIME),
            ("frame", |i| i.frame = MavFrame::MAV_FRAME_GLOBAL),
        ];
        for ap in [Autopilot::ArduPilot, Autopilot::Px4, GENERIC] {
            for (field, change) in cases {
                let mut got = stored(&sent, ap);
                change(&mut got[2]);
                match compare(&sent, &got, ap) {
                    Err(LinkError::VerifyMismatch {
                        seq: 2, field: f, ..
                    }) => assert_eq!(f, field, "{ap:?}"),
                    other => panic!("{ap:?} {field}: {other:?}"),
                }
            }
        }
        assert!(matches!(
            compare(&sent, &sent[..3], GENERIC),
            Err(LinkError::VerifyCount { sent: 5, got: 3 })
        ));
    }
}
