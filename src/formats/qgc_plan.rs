//! QGroundControl `.plan` (JSON) to and from a mission's `MISSION_ITEM_INT` items.
//!
//! What QGroundControl requires and this writer gives: `fileType` "Plan", `version` 1,
//! `mission.version` 2, `firmwareType` 3 (ArduPilot), `vehicleType` 1 (fixed wing),
//! `plannedHomePosition` [lat, lon, AMSL alt] taken from item 0 (QGC re-inserts it as seq 0
//! for ArduPilot, so item 0 is not repeated among the items), and one `SimpleItem` per further
//! item with `command`, `frame`, `params` (exactly 7: param1–4, lat, lon, alt; NaN as null),
//! `autoContinue` and `doJumpId` numbered from 1. Items in frame 3 carry `AltitudeMode` 1
//! (relative), `Altitude` and `AMSLAltAboveTerrain` null, as QGC's own files do. Empty
//! `geoFence` and `rallyPoints` (version 2) are written because MAVSDK's importer requires
//! them. Speeds are integers: Mission Planner's reader declares them `int`.
//!
//! The reader ([`parse`]) takes what QGroundControl and this writer write: home from
//! `plannedHomePosition` as item 0 (frame 0, `current`), then every `SimpleItem` in order.
//! Complex items (surveys, corridor scans, structure scans) are refused by name: QGC expands
//! them into waypoints only when it uploads, so the file does not say what will be flown.

use super::items;
use super::wpl::is_global;
use crate::limits;
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMissionType};
use num_traits::{FromPrimitive, ToPrimitive};
use serde_json::{Value, json};
use thiserror::Error;

/// What a `.plan` file does not give, and where in it.
#[derive(Debug, Error, PartialEq)]
#[error("{at}: {message}")]
pub struct QgcPlanError {
    /// The JSON path, e.g. `mission.items[3].command`.
    pub at: String,
    pub message: String,
}

fn num(v: f32) -> Value {
    if v.is_finite() {
        // Through the shortest decimal of the f32, so 584.09 stays 584.09, not 584.0900268…
        format!("{v}")
            .parse::<f64>()
            .map_or(Value::Null, |f| json!(f))
    } else {
        Value::Null
    }
}

fn coord(it: &MISSION_ITEM_INT_DATA, v: i32) -> Value {
    if is_global(it.frame) {
        json!(v as f64 / 1e7)
    } else {
        json!(v)
    }
}

/// The `.plan` JSON of a mission whose item 0 is home; `cruise_speed` in m/s.
pub fn to_json(items: &[MISSION_ITEM_INT_DATA], cruise_speed: f64) -> Value {
    let home = items.first().map_or(json!([0.0, 0.0, 0.0]), |h| {
        json!([h.x as f64 / 1e7, h.y as f64 / 1e7, num(h.z)])
    });
    let simple: Vec<Value> = items
        .iter()
        .skip(1)
        .enumerate()
        .map(|(i, it)| {
            let mut obj = json!({
                "type": "SimpleItem",
                "command": it.command.to_u16().unwrap_or(0),
                "frame": it.frame.to_u8().unwrap_or(0),
                "params": [
                    num(it.param1), num(it.param2), num(it.param3), num(it.param4),
                    coord(it, it.x), coord(it, it.y), num(it.z),
                ],
                "autoContinue": it.autocontinue != 0,
                "doJumpId": i + 1,
            });
            if it.frame == MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
                && let Some(o) = obj.as_object_mut()
            {
                o.insert("AltitudeMode".into(), json!(1));
                o.insert("Altitude".into(), num(it.z));
                o.insert("AMSLAltAboveTerrain".into(), Value::Null);
            }
            obj
        })
        .collect();
    json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": "sortie",
        "mission": {
            "version": 2,
            "firmwareType": 3,
            "vehicleType": 1,
            "globalPlanAltitudeMode": 1,
            "cruiseSpeed": cruise_speed.round() as i64,
            "hoverSpeed": 5,
            "plannedHomePosition": home,
            "items": simple,
        },
        "geoFence": { "circles": [], "polygons": [], "version": 2 },
        "rallyPoints": { "points": [], "version": 2 },
    })
}

/// `.plan` text (pretty JSON, LF, trailing newline).
pub fn write(items: &[MISSION_ITEM_INT_DATA], cruise_speed: f64) -> String {
    let mut s = serde_json::to_string_pretty(&to_json(items, cruise_speed)).unwrap_or_default();
    s.push('\n');
    s
}

/// The items of a `.plan` file's mission, home (seq 0) first.
pub fn parse(text: &str) -> Result<Vec<MISSION_ITEM_INT_DATA>, QgcPlanError> {
    let err = |at: &str, message: String| QgcPlanError {
        at: at.to_owned(),
        message,
    };
    let v: Value =
        serde_json::from_str(text).map_err(|e| err("the file", format!("not JSON: {e}")))?;
    if v["fileType"] != "Plan" {
        return Err(err(
            "fileType",
            format!(
                "is {}, not \"Plan\": not a QGroundControl plan",
                v["fileType"]
            ),
        ));
    }
    let mission = &v["mission"];
    let home = mission["plannedHomePosition"]
        .as_array()
        .filter(|h| h.len() == 3)
        .ok_or_else(|| {
            err(
                "mission.plannedHomePosition",
                "must be [latitude, longitude, altitude AMSL]".into(),
            )
        })?;
    let number = |x: &Value, at: &str| -> Result<f64, QgcPlanError> {
        match x {
            Value::Null => Ok(f64::NAN),
            x => x
                .as_f64()
                .ok_or_else(|| err(at, format!("{x} is not a number"))),
        }
    };
    let degrees = |x: &Value, at: &str, limit: f64| -> Result<i32, QgcPlanError> {
        let d = number(x, at)?;
        if d.is_nan() || d.abs() > limit {
            return Err(err(at, format!("{d} is not a degree within ±{limit}")));
        }
        Ok((d * 1e7).round() as i32)
    };
    let at = "mission.plannedHomePosition";
    let home_z = number(&home[2], at)?;
    let home_amsl = items::home_amsl(MavFrame::MAV_FRAME_GLOBAL, home_z);
    let home_numbers = items::Numbers {
        params: [0.0; 4],
        x: number(&home[0], at)?,
        y: number(&home[1], at)?,
        z: home_z,
    };
    items::check(
        0,
        MavCmd::MAV_CMD_NAV_WAYPOINT,
        MavFrame::MAV_FRAME_GLOBAL,
        &home_numbers,
        home_amsl,
    )
    .map_err(|m| err(at, m))?;
    let mut items = vec![MISSION_ITEM_INT_DATA {
        x: degrees(&home[0], at, 90.0)?,
        y: degrees(&home[1], at, 180.0)?,
        z: home_z as f32,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        frame: MavFrame::MAV_FRAME_GLOBAL,
        current: 1,
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    }];
    let list = mission["items"]
        .as_array()
        .ok_or_else(|| err("mission.items", "is missing or not an array".into()))?;
    // Home is item 0, so the file's items number one fewer than MISSION_COUNT carries.
    if list.len() >= limits::MISSION_ITEMS {
        return Err(err("mission.items", items::too_many(list.len() + 1)));
    }
    for (i, it) in list.iter().enumerate() {
        let at = format!("mission.items[{i}]");
        if it["type"] != "SimpleItem" {
            let what = it["complexItemType"]
                .as_str()
                .map_or_else(|| format!("type {}", it["type"]), |c| format!("a {c}"));
            return Err(err(
                &at,
                format!(
                    "is {what}: only simple items are read (QGroundControl turns complex items into waypoints when it uploads; upload from QGC, then read the mission back)"
                ),
            ));
        }
        let cmd = it["command"].as_u64().unwrap_or(u64::MAX);
        let command = u16::try_from(cmd)
            .ok()
            .and_then(MavCmd::from_u16)
            .ok_or_else(|| {
                err(
                    &format!("{at}.command"),
                    format!("{} is not a MAV_CMD this dialect knows", it["command"]),
                )
            })?;
        let frame = it["frame"]
            .as_u64()
            .and_then(|f| u8::try_from(f).ok())
            .and_then(MavFrame::from_u8)
            .ok_or_else(|| {
                err(
                    &format!("{at}.frame"),
                    format!("{} is not a MAV_FRAME", it["frame"]),
                )
            })?;
        let p = it["params"]
            .as_array()
            .filter(|p| p.len() == 7)
            .ok_or_else(|| err(&format!("{at}.params"), "must be 7 numbers or nulls".into()))?;
        let pat = format!("{at}.params");
        let numbers = items::Numbers {
            params: [
                number(&p[0], &pat)?,
                number(&p[1], &pat)?,
                number(&p[2], &pat)?,
                number(&p[3], &pat)?,
            ],
            x: number(&p[4], &pat)?,
            y: number(&p[5], &pat)?,
            z: number(&p[6], &pat)?,
        };
        items::check(i + 1, command, frame, &numbers, home_amsl).map_err(|m| err(&pat, m))?;
        let (x, y) = if is_global(frame) {
            (degrees(&p[4], &pat, 90.0)?, degrees(&p[5], &pat, 180.0)?)
        } else {
            // In range (checked above); NaN (null) is an unset coordinate, encoded as 0.
            let int = |v: f64| if v.is_nan() { 0 } else { v.round() as i32 };
            (int(numbers.x), int(numbers.y))
        };
        let [param1, param2, param3, param4] = numbers.params.map(|v| v as f32);
        items.push(MISSION_ITEM_INT_DATA {
            param1,
            param2,
            param3,
            param4,
            x,
            y,
            z: numbers.z as f32,
            seq: (i + 1) as u16,
            command,
            frame,
            autocontinue: u8::from(it["autoContinue"].as_bool().unwrap_or(true)),
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            ..Default::default()
        });
    }
    Ok(items)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::formats::test_item as item;

    #[test]
    fn what_is_written_reads_back_as_the_same_items() {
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
                -353632620,
                1491652370,
                1500.0,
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
            item(
                4,
                MavFrame::MAV_FRAME_MISSION,
                MavCmd::MAV_CMD_DO_DIGICAM_CONTROL,
                1,
                0,
                0.0,
            ),
            item(
                5,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                MavCmd::MAV_CMD_NAV_LOITER_TIME,
                1,
                -1,
                1500.0,
            ),
            item(
                6,
                MavFrame::MAV_FRAME_MISSION,
                MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
                0,
                0,
                0.0,
            ),
        ];
        items[0].current = 1;
        items[1].param1 = 15.0;
        items[2].param2 = 55.555557;
        items[2].param3 = -1.0;
        items[5].param1 = 900.0;
        items[5].param3 = 70.0;
        items[5].param4 = 1.0;
        let text = write(&items, 55.6);
        assert_eq!(parse(&text).unwrap(), items);
    }

    #[test]
    fn what_cannot_be_read_is_named() {
        let text = write(
            &[item(
                0,
                MavFrame::MAV_FRAME_GLOBAL,
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                0,
                0,
                0.0,
            )],
            20.0,
        );
        let mut v: Value = serde_json::from_str(&text).unwrap();
        v["mission"]["items"] = json!([{ "type": "ComplexItem", "complexItemType": "survey" }]);
        let e = parse(&v.to_string()).unwrap_err();
        assert!(
            e.to_string().starts_with("mission.items[0]: is a survey"),
            "{e}"
        );
        v["fileType"] = json!("GeoFence");
        assert!(
            parse(&v.to_string())
                .unwrap_err()
                .to_string()
                .starts_with("fileType")
        );
        assert!(
            parse("QGC WPL 110")
                .unwrap_err()
                .message
                .contains("not JSON")
        );
    }
}
