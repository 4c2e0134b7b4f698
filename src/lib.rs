//! sortie plans cooperative missions for fleets of fixed-wing UAVs and flies them onto
//! autopilots.
//!
//! The pipeline, as the modules show it:
//! [`scenario`] (TOML in) → [`plan`] (pure planning) → [`flight`] (missions as flown) →
//! [`formats`] (files out) and [`link`] (MAVLink over UDP).

pub mod flight;
pub mod formats;
pub mod geo;
pub mod limits;
pub mod link;
pub mod plan;
pub mod scenario;
pub mod units;
pub mod utf8;
pub mod words;
