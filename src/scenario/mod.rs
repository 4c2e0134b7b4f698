//! Scenario files: the TOML model people write, its validation, and the validated [`Scenario`].
//!
//! The file format is documented in `docs/scenario.md`.

pub mod error;
pub mod generate;
pub mod ids;
mod load;
pub mod model;
mod raw;

pub use error::{Problem, ScenarioError, Warning, WarningKind};
pub use load::{
    Loaded, bytes, limits, load, load_with_warnings, parse, parse_with_warnings, plan_estimate,
};
pub use model::{
    AirframeType, Base, Options, Origin, Radar, RelayCoverage, Role, Scenario, Sensor, SensorKind,
    Side, Target, TargetGroup,
};
