//! The download with a window of requests in flight, for vehicles known to answer any request
//! in any order (ArduPilot). See [`crate::link::autopilot::Strategy::Pipelined`]; the upload
//! takes the same strategy as a pace, [`crate::link::upload::Pace`].

pub mod download;
