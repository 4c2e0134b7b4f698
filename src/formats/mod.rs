//! File formats written and read at the edges: QGroundControl .plan, QGC WPL 110, GeoJSON, SVG, reports.
pub mod fleet;
pub mod wpl;
