//! Options shared by the subcommands that talk to vehicles (upload, download, clear).

use anyhow::Context;
use sortie::limits;
use sortie::link::fleet::Options;
use sortie::link::{SigningKey, Strategy, Timing};
use std::path::PathBuf;
use std::time::Duration;

/// One vehicle on one link, for the commands that talk to a single vehicle.
#[derive(clap::Args, Debug, Clone)]
pub struct VehicleArgs {
    /// Our side of the link (udpin:HOST:PORT or udpout:HOST:PORT).
    #[arg(long, value_name = "URL")]
    pub connect: String,
    /// The vehicle's system id (default: the first vehicle heard).
    #[arg(long)]
    pub sysid: Option<u8>,
    #[command(flatten)]
    pub link: LinkArgs,
}

impl VehicleArgs {
    /// The endpoint checked, and the link options.
    pub fn options(&self) -> Result<Options, super::Failure> {
        sortie::formats::fleet::check_endpoint(&self.connect)
            .map_err(|e| super::Failure::input(anyhow::anyhow!("--connect {e}")))?;
        // As the fleet file's: 0 is MAVLink's broadcast, 255 a ground station's own.
        if let Some(id) = self.sysid.filter(|id| !(1..=254).contains(id)) {
            return Err(super::Failure::input(anyhow::anyhow!(
                "--sysid {id}: a vehicle's system id is within 1..=254"
            )));
        }
        self.link.options(false).map_err(super::Failure::input)
    }
}

#[derive(clap::Args, Debug, Clone)]
pub struct LinkArgs {
    /// MAVLink 2 signing key: a file of 64 hex digits (the 32-byte secret).
    #[arg(long, value_name = "FILE")]
    pub signing_key: Option<PathBuf>,
    /// Longest wait for an answer before resending, in milliseconds (the spec's 1500); resends
    /// start sooner, after the round trip measured on the link.
    #[arg(long, default_value_t = 1500, value_name = "MS")]
    pub timeout_ms: u64,
    /// Retries before giving up (the spec's 5): a transfer fails after no progress for
    /// timeout × (retries + 1).
    #[arg(long, default_value_t = 5)]
    pub retries: u32,
    /// How long to wait for a vehicle's first heartbeat, in seconds.
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    pub heartbeat_s: f64,
    /// Mission items sent ahead of the vehicle's requests while uploading, and requested at
    /// once while downloading (1 = one at a time, as QGroundControl and MAVProxy upload).
    #[arg(long, default_value_t = 8, value_name = "N",
          value_parser = clap::value_parser!(u16).range(1..=64))]
    pub window: u16,
    /// How to talk to each vehicle: `spec` is the protocol as written (one message in flight,
    /// the vehicle asks for each item), `pipelined` keeps --window items and requests in flight
    /// (ArduPilot takes that), `auto` pipelines to ArduPilot, with a fall-back to `spec` if the
    /// vehicle does not take it, and uses `spec` for every other autopilot.
    #[arg(long, default_value = "auto", value_name = "STRATEGY", value_parser = parse_strategy)]
    pub strategy: Strategy,
}

fn parse_strategy(s: &str) -> Result<Strategy, String> {
    match s {
        "auto" => Ok(Strategy::Auto),
        "spec" => Ok(Strategy::Spec),
        "pipelined" => Ok(Strategy::Pipelined),
        other => Err(format!(
            "`{other}` is not a strategy: auto, spec or pipelined"
        )),
    }
}

impl LinkArgs {
    /// The library options; a bad key file or value is bad input (exit 2).
    pub fn options(&self, verify: bool) -> anyhow::Result<Options> {
        let key = match &self.signing_key {
            Some(p) => Some(SigningKey::load(p)?),
            None => None,
        };
        let (lo, hi) = limits::TIMEOUT_MS;
        anyhow::ensure!(
            (lo..=hi).contains(&self.timeout_ms),
            "--timeout-ms {}: it must be within {lo}..={hi} ms",
            self.timeout_ms
        );
        anyhow::ensure!(
            self.retries <= limits::RETRIES,
            "--retries {}: it must be within 0..={}",
            self.retries,
            limits::RETRIES
        );
        // Also what keeps Duration::from_secs_f64 from panicking on an enormous number.
        limits::HEARTBEAT_S
            .check(self.heartbeat_s, "it")
            .map_err(|m| anyhow::anyhow!("--heartbeat-s {m}"))?;
        let timing = Timing {
            timeout: Duration::from_millis(self.timeout_ms),
            retries: self.retries,
            upload_window: self.window,
            download_window: self.window,
            ..Timing::default()
        };
        Ok(Options {
            timing,
            verify,
            key,
            heartbeat_wait: Duration::from_secs_f64(self.heartbeat_s),
            strategy: self.strategy,
            checks: Default::default(),
        })
    }
}

/// A tokio runtime for one command.
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")
}
