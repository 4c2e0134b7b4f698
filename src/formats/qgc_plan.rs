//! QGroundControl `.plan` (JSON) from a mission's `MISSION_ITEM_INT` items.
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

use super::wpl::is_global;
use mavlink::dialects::common::{MISSION_ITEM_INT_DATA, MavFrame};
use num_traits::ToPrimitive;
use serde_json::{Value, json};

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
