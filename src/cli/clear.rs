//! `sortie clear --connect URL`: erase a vehicle's flight plan (fence and rally stay).

use super::link_args::{VehicleArgs, runtime};
use super::{Failure, Outcome};
use anyhow::anyhow;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    vehicle: VehicleArgs,
}

pub fn run(args: Args) -> Outcome {
    let opts = args.vehicle.options()?;
    let (connect, sysid) = (&args.vehicle.connect, args.vehicle.sysid);
    let rt = runtime().map_err(Failure::work)?;
    let retries = rt
        .block_on(sortie::link::fleet::clear(connect, sysid, &opts))
        .map_err(|e| Failure::work(anyhow!("clear on {}: {e}", connect)))?;
    println!("mission cleared ({retries} retries)");
    Ok(())
}
