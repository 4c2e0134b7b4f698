//! File formats written and read at the edges: QGroundControl .plan, QGC WPL 110, GeoJSON, SVG, reports.

pub mod fleet;
pub mod flight_files;
pub mod geojson;
pub mod out_dir;
pub mod qgc_plan;
pub mod report;
pub mod svg;
pub mod tsplib;
pub mod wpl;

pub use flight_files::{FormatsError, flight_files, read_plan, write_flight_files};
