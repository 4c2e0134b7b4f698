//! `sortie download --connect URL --out FILE.waypoints`: read a vehicle's mission into a
//! QGC WPL 110 file.

use super::link_args::{VehicleArgs, runtime};
use super::{Failure, Outcome};
use anyhow::anyhow;
use sortie::formats::wpl;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    vehicle: VehicleArgs,
    /// Where to write the mission.
    #[arg(long, value_name = "FILE.waypoints")]
    out: PathBuf,
}

pub fn run(args: Args) -> Outcome {
    let opts = args.vehicle.options()?;
    let (connect, sysid) = (&args.vehicle.connect, args.vehicle.sysid);
    let rt = runtime().map_err(Failure::work)?;
    let got = rt
        .block_on(sortie::link::fleet::download(
            connect,
            sysid,
            &opts,
            &mut |_| {},
        ))
        .map_err(|e| Failure::work(anyhow!("download from {}: {e}", connect)))?;
    // Write beside the target and rename, so a failure never leaves half a file.
    let tmp = args.out.with_extension("waypoints.partial");
    std::fs::write(&tmp, wpl::write(&got.items))
        .and_then(|()| std::fs::rename(&tmp, &args.out))
        .map_err(|e| Failure::work(anyhow!("{}: {e}", args.out.display())))?;
    if let Some(note) = &got.home_note {
        println!("note: {note}");
    }
    println!(
        "downloaded {} items in {:.3} s ({} retries) to {}",
        got.items.len(),
        got.seconds,
        got.retries,
        args.out.display()
    );
    Ok(())
}
