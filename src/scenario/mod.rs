//! Scenario files: the TOML model people write, its validation, and the validated [`Scenario`].
//!
//! The file format is documented in `docs/scenario.md`.

pub mod error;
pub mod generate;
mod load;
pub mod model;
mod raw;

pub use error::{Problem, ScenarioError};
pub use load::{load, parse};
pub use model::{
    AirframeType, Base, Options, Origin, Radar, RelayCoverage, Role, Scenario, Sensor, SensorKind,
    Side, Target, TargetGroup,
};
