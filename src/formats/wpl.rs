//! QGC WPL 110 (`.waypoints`), the plain-text mission format of Mission Planner, MAVProxy and
//! QGroundControl, to and from MAVLink `MISSION_ITEM_INT` items.
//!
//! Written as the stricter readers want it (QGroundControl splits on tabs and needs exactly 12
//! fields): the `QGC WPL 110` header, then one row per item with 12 tab-separated columns, LF
//! line ends, no comments. Latitude and longitude are written with 7 decimals, the exact
//! resolution of the integer degE7 encoding, so a file read back gives the same integers; the
//! writer formats those integers as decimals directly, without a float in between. Floats are
//! written in Rust's shortest round-trip form, so `f32` params come back bit-identical.
//!
//! The reader is as lenient as pymavlink's (any whitespace, `#` comment lines, blank lines) and
//! names the line of anything it cannot take.

use super::items;
use crate::limits;
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMissionType};
use num_traits::{FromPrimitive, ToPrimitive};
use std::fmt::Write;
use thiserror::Error;

pub const HEADER: &str = "QGC WPL 110";

#[derive(Debug, Error, PartialEq)]
#[error("line {line}: {message}")]
pub struct WplError {
    pub line: usize,
    pub message: String,
}

/// Frames whose x/y are latitude/longitude in degE7 (the others carry plain numbers).
pub fn is_global(frame: MavFrame) -> bool {
    matches!(frame.to_u8(), Some(0 | 3 | 5 | 6 | 10 | 11))
}

/// `value` / 1e7 as an exact decimal with 7 places.
fn deg_e7(value: i32) -> String {
    let sign = if value < 0 { "-" } else { "" };
    let abs = value.unsigned_abs();
    format!("{sign}{}.{:07}", abs / 10_000_000, abs % 10_000_000)
}

fn float(v: f32) -> String {
    if v.is_nan() {
        "nan".to_owned()
    } else {
        format!("{v}")
    }
}

/// The `.waypoints` text of a mission (item 0 first: home, in ArduPilot's convention).
pub fn write(items: &[MISSION_ITEM_INT_DATA]) -> String {
    let mut out = String::with_capacity(64 + items.len() * 96);
    out.push_str(HEADER);
    out.push('\n');
    for it in items {
        let (x, y) = if is_global(it.frame) {
            (deg_e7(it.x), deg_e7(it.y))
        } else {
            (it.x.to_string(), it.y.to_string())
        };
        let _ = writeln!(
            out,
            "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}",
            it.seq,
            it.current,
            it.frame.to_u8().unwrap_or(0),
            it.command.to_u16().unwrap_or(0),
            float(it.param1),
            float(it.param2),
            float(it.param3),
            float(it.param4),
            x,
            y,
            float(it.z),
            it.autocontinue,
        );
    }
    out
}

/// Parse `.waypoints` text into items addressed to no one (target system/component 0).
pub fn parse(text: &str) -> Result<Vec<MISSION_ITEM_INT_DATA>, WplError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let header = lines.by_ref().find(|(_, l)| !l.is_empty());
    match header {
        Some((_, l)) if l.split_whitespace().collect::<Vec<_>>() == ["QGC", "WPL", "110"] => {}
        Some((n, l)) => {
            return Err(WplError {
                line: n,
                message: format!("expected the header `{HEADER}`, found `{l}`"),
            });
        }
        None => {
            return Err(WplError {
                line: 1,
                message: "the file is empty".into(),
            });
        }
    }
    let mut items: Vec<MISSION_ITEM_INT_DATA> = Vec::new();
    let mut home = None;
    for (n, line) in lines {
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let err = |message: String| WplError { line: n, message };
        // Refused as the row past the limit arrives: MISSION_COUNT could not carry it, and a
        // file of millions of rows is not read into memory first.
        if items.len() >= limits::MISSION_ITEMS {
            return Err(err(items::too_many(items.len() + 1)));
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() != 12 {
            return Err(err(format!("expected 12 fields, found {}", fields.len())));
        }
        let int = |i: usize, what: &str| -> Result<i64, WplError> {
            fields[i]
                .parse::<i64>()
                .map_err(|_| err(format!("{what} `{}` is not an integer", fields[i])))
        };
        let num = |i: usize, what: &str| -> Result<f64, WplError> {
            fields[i]
                .parse::<f64>()
                .map_err(|_| err(format!("{what} `{}` is not a number", fields[i])))
        };
        let seq = int(0, "index")?;
        if seq != items.len() as i64 {
            return Err(err(format!(
                "index {seq} out of sequence: expected {}",
                items.len()
            )));
        }
        let frame_no = int(2, "frame")?;
        let frame = u8::try_from(frame_no)
            .ok()
            .and_then(MavFrame::from_u8)
            .ok_or_else(|| err(format!("frame {frame_no} is not a MAV_FRAME")))?;
        let cmd_no = int(3, "command")?;
        let command = u16::try_from(cmd_no)
            .ok()
            .and_then(MavCmd::from_u16)
            .ok_or_else(|| {
                err(format!(
                    "command {cmd_no} is not a MAV_CMD this dialect knows"
                ))
            })?;
        let flag = |i: usize, what: &str| -> Result<u8, WplError> {
            match int(i, what)? {
                0 => Ok(0),
                1 => Ok(1),
                v => Err(err(format!("{what} must be 0 or 1, found {v}"))),
            }
        };
        let numbers = items::Numbers {
            params: [
                num(4, "param1")?,
                num(5, "param2")?,
                num(6, "param3")?,
                num(7, "param4")?,
            ],
            x: num(8, "latitude")?,
            y: num(9, "longitude")?,
            z: num(10, "altitude")?,
        };
        if items.is_empty() {
            home = items::home_amsl(frame, numbers.z);
        }
        items::check(items.len(), command, frame, &numbers, home).map_err(err)?;
        let coord = |v: f64| -> i32 {
            // In range (checked above): degrees to degE7, or a plain integer (NaN unset: 0).
            let scaled = if is_global(frame) { v * 1e7 } else { v };
            if scaled.is_nan() {
                0
            } else {
                scaled.round() as i32
            }
        };
        let [param1, param2, param3, param4] = numbers.params.map(|p| p as f32);
        items.push(MISSION_ITEM_INT_DATA {
            param1,
            param2,
            param3,
            param4,
            x: coord(numbers.x),
            y: coord(numbers.y),
            z: numbers.z as f32,
            seq: items.len() as u16,
            command,
            target_system: 0,
            target_component: 0,
            frame,
            current: flag(1, "current")?,
            autocontinue: flag(11, "autocontinue")?,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
    }
    Ok(items)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::formats::test_item as item;

    #[test]
    fn round_trip_is_exact() {
        let mut items = vec![
            item(
                0,
                MavFrame::MAV_FRAME_GLOBAL,
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                -353632620,
                1491652370,
                584.09,
            ),
            item(
                1,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                MavCmd::MAV_CMD_NAV_TAKEOFF,
                -1,
                1,
                80.0,
            ),
            item(
                2,
                MavFrame::MAV_FRAME_MISSION,
                MavCmd::MAV_CMD_DO_CHANGE_SPEED,
                0,
                0,
                0.0,
            ),
            item(
                3,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                -900000000,
                -1799999999,
                1500.0,
            ),
        ];
        // A fraction in a parameter column, to see it written and read back exactly.
        for it in &mut items {
            it.param1 = 15.5;
        }
        items[2].param2 = 22.0;
        let text = write(&items);
        assert!(text.starts_with("QGC WPL 110\n"));
        for row in text.lines().skip(1) {
            assert_eq!(row.split('\t').count(), 12, "{row}");
        }
        assert!(
            text.contains("\t-35.3632620\t149.1652370\t584.09\t"),
            "{text}"
        );
        assert!(text.contains("\t-0.0000001\t0.0000001\t"), "{text}");
        assert_eq!(parse(&text).unwrap(), items);
    }

    #[test]
    fn bad_rows_name_their_line() {
        let text = "QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t-35\t149\t584\t1\n1\t0\t3\t16\t0\t0\t0\t0\t-35\t149\n";
        assert_eq!(parse(text).unwrap_err().line, 3);
        assert!(
            parse("QGC WPL 120\n")
                .unwrap_err()
                .message
                .contains("header")
        );
        let bad_lat = "QGC WPL 110\n0 0 3 16 0 0 0 0 95 149 584 1\n";
        assert!(parse(bad_lat).unwrap_err().message.contains("latitude"));
        let bad_cmd = "QGC WPL 110\n0 0 3 9999 0 0 0 0 5 149 584 1\n";
        assert!(parse(bad_cmd).unwrap_err().message.contains("command 9999"));
    }
}
