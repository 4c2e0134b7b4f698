//! Planning: from a validated scenario to a [`Plan`]. Pure: no I/O, no clock, seeded randomness.

pub mod aco;
pub mod model;

pub use model::{Cluster, Cover, Observation, PLAN_SCHEMA, Plan, Sortie, Totals};
pub mod relay;
pub mod timeline;
