//! The download as the mission protocol is written: one request in flight, in order, and only
//! what went unanswered asked for again. The default for every vehicle that is not ArduPilot
//! (see [`crate::link::autopilot::Strategy::Spec`]; the upload takes the same strategy as a
//! pace, [`crate::link::upload::Pace`]).

pub mod download;

#[cfg(test)]
mod tests;
