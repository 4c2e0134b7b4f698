//! `sortie download --connect URL --out FILE.waypoints`: read a vehicle's mission into a
//! QGC WPL 110 file.

use super::link_args::{LinkArgs, runtime};
use super::{Failure, Outcome};
use anyhow::anyhow;
use sortie::formats::{fleet, wpl};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Our side of the link (udpin:HOST:PORT or udpout:HOST:PORT).
    #[arg(long, value_name = "URL")]
    connect: String,
    /// The vehicle's system id (default: the first vehicle heard).
    #[arg(long)]
    sysid: Option<u8>,
    /// Where to write the mission.
    #[arg(long, value_name = "FILE.waypoints")]
    out: PathBuf,
    #[command(flatten)]
    link: LinkArgs,
}

pub fn run(args: Args) -> Outcome {
    fleet::check_endpoint(&args.connect).map_err(|e| Failure::input(anyhow!("--connect {e}")))?;
    let opts = args.link.options(false).map_err(Failure::input)?;
    let rt = runtime().map_err(Failure::work)?;
    let (items, retries) = rt
        .block_on(sortie::link::fleet::download(
            &args.connect,
            args.sysid,
            &opts,
            &mut |_| {},
        ))
        .map_err(|e| Failure::work(anyhow!("download from {}: {e}", args.connect)))?;
    // Write beside the target and rename, so a failure never leaves half a file.
    let tmp = args.out.with_extension("waypoints.partial");
    std::fs::write(&tmp, wpl::write(&items))
        .and_then(|()| std::fs::rename(&tmp, &args.out))
        .map_err(|e| Failure::work(anyhow!("{}: {e}", args.out.display())))?;
    println!(
        "downloaded {} items ({} retries) to {}",
        items.len(),
        retries,
        args.out.display()
    );
    Ok(())
}
