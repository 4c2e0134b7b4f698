//! The MAVLink mission protocol over UDP: upload, download, clear and verify, one task per
//! vehicle.
//!
//! [`upload`], [`download`] and [`clear`] are sans-IO state machines (messages and time in,
//! messages out) sharing [`transfer`]; [`conn`] drives one of them over one `mavlink` crate
//! connection; [`fleet`] runs one task per vehicle; [`verify`] compares a read-back mission;
//! [`sim`] is an in-memory vehicle and lossy link for tests and benchmarks. [`command`] sends one
//! command by the command protocol; [`telemetry`] keeps what a vehicle reports in flight;
//! [`flying`] arms and starts each vehicle at its time and watches it.

pub mod autopilot;
pub mod clear;
pub mod command;
pub mod conn;
mod download;
mod error;
pub mod fleet;
pub mod flying;
pub mod pipelined;
pub mod probe;
pub mod signing;
pub mod sim;
pub mod spec;
pub mod storage;
pub mod telemetry;
mod timer;
pub mod transfer;
pub mod upload;
pub mod verify;

pub use autopilot::{Autopilot, Strategy};
pub use error::{LinkError, result_name};
pub use signing::SigningKey;
pub use transfer::{Peer, Progress, Timing};
