//! What can go wrong talking to one vehicle. The vehicle's name is added by the fleet runner;
//! every variant here says which step failed and why, in words an operator can act on.

use mavlink::dialects::common::MavMissionResult;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum LinkError {
    /// The vehicle stopped answering: `step` says what never came.
    #[error("{step} (gave up after {retries} retries)")]
    Timeout { step: String, retries: u32 },
    /// The vehicle rejected an item (or the whole transfer) with a MISSION_ACK error.
    #[error("the vehicle rejected {what} with {}", result_name(*result))]
    Nack {
        what: String,
        result: MavMissionResult,
    },
    #[error("the vehicle has no space for {count} items (MAV_MISSION_NO_SPACE)")]
    NoSpace { count: u16 },
    #[error(
        "the vehicle denied the transfer (MAV_MISSION_DENIED: another ground station may be transferring)"
    )]
    Denied,
    #[error("the vehicle cancelled the transfer during {during} (MAV_MISSION_OPERATION_CANCELLED)")]
    Cancelled { during: String },
    /// The vehicle does not take pipelined transfers (it answered with an error, or stopped
    /// answering requests while still heard): the transfer goes again as the spec has it.
    #[error("the vehicle does not take pipelined transfers ({0})")]
    NotPipelined(String),
    /// A pre-takeoff check failed: nothing was sent.
    #[error("not sent: {0}")]
    Refused(String),
    #[error("protocol error: {0}")]
    Protocol(String),
    #[error("the mission to send is invalid: {0}")]
    InvalidMission(String),
    #[error("verify: the vehicle holds {got} items, {sent} were uploaded")]
    VerifyCount { sent: usize, got: usize },
    #[error("verify: item {seq} {field}: uploaded {sent}, read back {got}")]
    VerifyMismatch {
        seq: u16,
        field: &'static str,
        sent: String,
        got: String,
    },
    /// The vehicle answered a command with anything but ACCEPTED; `reason` is what it said.
    #[error("the vehicle refused {command} ({result}): {reason}")]
    CommandRefused {
        command: String,
        result: String,
        reason: String,
    },
    #[error("no heartbeat from {who} on {url} within {seconds:.1} s{hint}")]
    NoHeartbeat {
        who: String,
        url: String,
        seconds: f64,
        hint: &'static str,
    },
    #[error("cannot open {url}: {source}")]
    Connect {
        url: String,
        #[source]
        source: std::io::Error,
    },
    #[error("sending on the link failed: {0}")]
    Send(String),
    #[error("receiving on the link failed: {0}")]
    Receive(String),
    #[error("signing key {path}: {message}")]
    SigningKey { path: String, message: String },
}

/// The MAVLink name of a result, e.g. `MAV_MISSION_UNSUPPORTED_FRAME`.
pub fn result_name(result: MavMissionResult) -> String {
    format!("{result:?}")
}
