//! Compare a mission read back from a vehicle with the one uploaded, item by item.
//!
//! What counts as equal is what survives the wire and ArduPilot's storage unchanged:
//! command and autocontinue exactly; x/y exactly (integers, degE7 in global frames); params and
//! z as f32 within a few ulps; the frame exactly, except the rewrites ArduPilot makes on
//! read-back (the `_INT` frames 5/6/11 come back as 0/3/10; RTL and non-positional items in
//! MAV_FRAME_MISSION come back in frame 0). A NaN param reads back as NaN or 0 (ArduPilot does
//! not store "unset"). `current` is not compared: the vehicle owns it.
//! Item 0 is the home position on ArduPilot, which the vehicle replaces with its own: it is
//! compared on its own and a difference is reported as a note, never as a failure.

use super::LinkError;
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame};
use num_traits::ToPrimitive;

/// What verification found beyond "equal".
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VerifyReport {
    pub items: usize,
    /// Set when item 0 came back different from what was sent (the vehicle's own home).
    pub home_replaced: Option<String>,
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

fn frame_matches(sent: &MISSION_ITEM_INT_DATA, got: MavFrame) -> bool {
    let (s, g) = (sent.frame.to_u8(), got.to_u8());
    if s == g {
        return true;
    }
    matches!(
        (s, g),
        (Some(5), Some(0)) | (Some(6), Some(3)) | (Some(11), Some(10))
    ) || (g == Some(0) && (s == Some(2) || sent.command == MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH))
}

fn mismatch(seq: u16, field: &'static str, sent: String, got: String) -> LinkError {
    LinkError::VerifyMismatch {
        seq,
        field,
        sent,
        got,
    }
}

/// The first difference between one sent and one read-back item.
fn compare_item(s: &MISSION_ITEM_INT_DATA, g: &MISSION_ITEM_INT_DATA) -> Result<(), LinkError> {
    let seq = s.seq;
    if s.command != g.command {
        return Err(mismatch(
            seq,
            "command",
            format!("{:?}", s.command),
            format!("{:?}", g.command),
        ));
    }
    if !frame_matches(s, g.frame) {
        return Err(mismatch(
            seq,
            "frame",
            format!("{:?}", s.frame),
            format!("{:?}", g.frame),
        ));
    }
    let floats = [
        ("param1", s.param1, g.param1),
        ("param2", s.param2, g.param2),
        ("param3", s.param3, g.param3),
        ("param4", s.param4, g.param4),
        ("z", s.z, g.z),
    ];
    for (field, a, b) in floats {
        if !close(a, b) {
            return Err(mismatch(seq, field, a.to_string(), b.to_string()));
        }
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

/// Check that `got` (read back, in seq order) holds `sent`.
pub fn compare(
    sent: &[MISSION_ITEM_INT_DATA],
    got: &[MISSION_ITEM_INT_DATA],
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
    let mut report = VerifyReport {
        items: sent.len(),
        home_replaced: None,
    };
    if let (Some(s), Some(g)) = (sent.first(), got.first())
        && compare_item(s, g).is_err()
    {
        report.home_replaced = Some(format!(
            "item 0 (home) read back as the vehicle's own home {:.7}, {:.7}, {} m (ArduPilot replaces it; not compared)",
            f64::from(g.x) / 1e7,
            f64::from(g.y) / 1e7,
            g.z
        ));
    }
    for (s, g) in sent.iter().zip(got).skip(1) {
        compare_item(s, g)?;
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn identical_and_ardupilot_rewritten_missions_verify() {
        let sent = mission();
        assert_eq!(compare(&sent, &sent).unwrap().home_replaced, None);
        let mut got = sent.clone();
        got[0].x += 12_345; // the vehicle's own home
        got[3].frame = MavFrame::MAV_FRAME_GLOBAL; // RTL reads back in frame 0
        got[2].param4 = 0.0; // NaN stored as 0
        got[2].z = f32::from_bits(sent[2].z.to_bits() + 1); // one ulp off
        let report = compare(&sent, &got).unwrap();
        assert!(report.home_replaced.unwrap().contains("-35.3620275"));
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
            match compare(&sent, &got) {
                Err(LinkError::VerifyMismatch {
                    seq: 2, field: f, ..
                }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        assert!(matches!(
            compare(&sent, &sent[..3]),
            Err(LinkError::VerifyCount { sent: 4, got: 3 })
        ));
    }
}
