//! Transfers as the mission protocol is written: one message in flight, the vehicle's answers
//! drive the transfer, and only what went unanswered is sent again. The default for every
//! vehicle that is not ArduPilot. See [`crate::link::autopilot::Strategy::Spec`].

pub mod download;
pub mod upload;

#[cfg(test)]
mod tests;
