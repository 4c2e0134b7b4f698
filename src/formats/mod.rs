//! File formats written and read at the edges: QGroundControl .plan, QGC WPL 110, GeoJSON, SVG, reports.

pub mod clock;
pub mod fleet;
pub mod flight_files;
pub mod geojson;
pub mod items;
pub mod out_dir;
pub mod qgc_plan;
pub mod report;
pub mod svg;
pub mod tsplib;
pub mod wpl;

pub use flight_files::{FormatsError, flight_files, read_plan, write_flight_files};

/// A mission item as the format tests write and read it back: the fields every row has.
#[cfg(test)]
pub(crate) fn test_item(
    seq: u16,
    frame: mavlink::dialects::common::MavFrame,
    command: mavlink::dialects::common::MavCmd,
    x: i32,
    y: i32,
    z: f32,
) -> mavlink::dialects::common::MISSION_ITEM_INT_DATA {
    mavlink::dialects::common::MISSION_ITEM_INT_DATA {
        seq,
        frame,
        command,
        x,
        y,
        z,
        autocontinue: 1,
        mission_type: mavlink::dialects::common::MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    }
}
