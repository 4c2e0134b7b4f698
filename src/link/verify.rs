//! Compare a mission read back from a vehicle with the one uploaded, item by item, by what the
//! items mean to the vehicle rather than by their bytes.
//!
//! Equal for every vehicle: command and autocontinue exactly; x/y exactly (integers, degE7 in
//! global frames); params and z as f32 within a few ulps, a NaN param as NaN or 0 (ArduPilot
//! and PX4 store no "unset"); the frame, with a global frame and its `_INT` twin taken as one
//! (0 ≡ 5, 3 ≡ 6, 10 ≡ 11: PX4 answers MISSION_REQUEST_INT in the `_INT` frames, ArduPilot in
//! the plain ones). `current` is not compared: the vehicle owns it.
//! What a given autopilot is known not to keep ([`Autopilot::rewrite`], item 0 on ArduPilot,
//! frame 2 read back as 0 on ArduPilot) is listed as a note; every other difference fails.

use super::LinkError;
use super::autopilot::{Autopilot, Field};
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

/// The first real difference between one sent and one read-back item; known rewrites go to
/// `notes`.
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
    if plain(s.frame) != plain(g.frame) {
        let ardupilot_plain = autopilot == Autopilot::ArduPilot
            && s.frame == MavFrame::MAV_FRAME_MISSION
            && g.frame == MavFrame::MAV_FRAME_GLOBAL;
        if !ardupilot_plain {
            return Err(mismatch(
                seq,
                "frame",
                format!("{:?}", s.frame),
                format!("{:?}", g.frame),
            ));
        }
        notes.add(
            seq,
            format!("{} frame", command_name(s)),
            "MISSION (2)".into(),
            "GLOBAL (0)".into(),
            "ArduPilot reads items without a position back in frame 0",
        );
    }
    let params = [
        (Field::Param1, s.param1, g.param1),
        (Field::Param2, s.param2, g.param2),
        (Field::Param3, s.param3, g.param3),
        (Field::Param4, s.param4, g.param4),
    ];
    for (field, a, b) in params {
        if close(a, b) {
            continue;
        }
        match autopilot.rewrite(s, field, a, b) {
            Some(why) => notes.add(
                seq,
                format!("{} {}", command_name(s), field.name()),
                a.to_string(),
                b.to_string(),
                why,
            ),
            None => return Err(mismatch(seq, field.name(), a.to_string(), b.to_string())),
        }
    }
    if !close(s.z, g.z) {
        return Err(mismatch(seq, "z", s.z.to_string(), g.z.to_string()));
    }
    if s.x != g.x {
        return Err(mismatch(seq, "x", s.x.to_string(), g.x.to_string()));
    }
    if s.y != g.y {
        return Err(mismatch(seq, "y", s.y.to_string(), g.y.to_string()));
    }
    if s.autocontinue != g.autocontinue {
        return Err(mismatch(
            seq,
            "autocontinue",
            s.autocontinue.to_string(),
            g.autocontinue.to_string(),
        ));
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
    use mavlink::dialects::common::MavCmd;

    fn wp(seq: u16, frame: MavFrame, command: MavCmd, x: i32) -> MISSION_ITEM_INT_DATA {
        MISSION_ITEM_INT_DATA {
            seq,
            frame,
            command,
            x,
            y: 1_491_652_370,
            z: 584.09,
            param2: 30.0,
            param4: f32::NAN,
            autocontinue: 1,
            ..Default::default()
        }
    }

    fn mission() -> Vec<MISSION_ITEM_INT_DATA> {
        vec![
            wp(
                0,
                MavFrame::MAV_FRAME_GLOBAL,
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                -353_632_620,
            ),
            wp(
                1,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                MavCmd::MAV_CMD_NAV_TAKEOFF,
                -353_600_000,
            ),
            wp(
                2,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                -353_599_999,
            ),
            wp(
                3,
                MavFrame::MAV_FRAME_MISSION,
                MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
                0,
            ),
        ]
    }

    #[test]
    #[allow(deprecated)] // the _INT frames, which PX4 still answers in
    fn identical_and_ardupilot_rewritten_missions_verify() {
        let sent = mission();
        let ap = Autopilot::ArduPilot;
        assert!(compare(&sent, &sent, ap).unwrap().notes.is_empty());
        let mut got = sent.clone();
        got[0].x += 12_345; // the vehicle's own home
        got[3].frame = MavFrame::MAV_FRAME_GLOBAL; // RTL reads back in frame 0
        got[2].param4 = 0.0; // NaN stored as 0
        got[2].z = f32::from_bits(sent[2].z.to_bits() + 1); // one ulp off
        let report = compare(&sent, &got, ap).unwrap();
        assert_eq!(report.notes.len(), 2, "{:?}", report.notes);
        assert!(
            report.notes[0].got.contains("-35.3620275"),
            "{}",
            report.notes[0]
        );
        assert!(report.notes[1].what.contains("RETURN_TO_LAUNCH frame"));
        // Elsewhere the home is a mission item like any other, and frame 2 stays 2.
        let generic =
            Autopilot::Other(mavlink::dialects::common::MavAutopilot::MAV_AUTOPILOT_GENERIC);
        assert!(compare(&sent, &got, generic).is_err());
        let mut px4 = sent.clone();
        px4[1].frame = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
        px4[0].frame = MavFrame::MAV_FRAME_GLOBAL_INT;
        assert!(
            compare(&sent, &px4, Autopilot::Px4)
                .unwrap()
                .notes
                .is_empty()
        );
    }

    #[test]
    fn every_real_difference_is_named() {
        let sent = mission();
        type Change = fn(&mut MISSION_ITEM_INT_DATA);
        let cases: [(&str, Change); 5] = [
            ("x", |i| i.x += 1),
            ("z", |i| i.z += 0.01),
            ("param2", |i| i.param2 = 31.0),
            ("command", |i| i.command = MavCmd::MAV_CMD_NAV_LOITER_TIME),
            ("frame", |i| i.frame = MavFrame::MAV_FRAME_GLOBAL),
        ];
        for (field, change) in cases {
            let mut got = sent.clone();
            change(&mut got[2]);
            match compare(&sent, &got, Autopilot::ArduPilot) {
                Err(LinkError::VerifyMismatch {
                    seq: 2, field: f, ..
                }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        assert!(matches!(
            compare(&sent, &sent[..3], Autopilot::ArduPilot),
            Err(LinkError::VerifyCount { sent: 4, got: 3 })
        ));
    }
}
