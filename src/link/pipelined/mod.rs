//! Transfers that keep several messages in flight, for vehicles known to take them
//! (ArduPilot): items sent ahead of the vehicle's requests, and a window of download requests.
//! See [`crate::link::autopilot::Strategy::Pipelined`].

pub mod download;
pub mod upload;
