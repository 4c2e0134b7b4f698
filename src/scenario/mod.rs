//! Scenario files: the TOML model people write, its validation, and the validated [`Scenario`].

pub mod model;

pub use model::{
    AirframeType, Base, Options, Origin, Radar, RelayCoverage, Role, Scenario, Sensor, SensorKind,
    Side, Target, TargetGroup,
};
