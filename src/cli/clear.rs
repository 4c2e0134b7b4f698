//! `sortie clear --connect URL`: erase a vehicle's flight plan (fence and rally stay).

use super::link_args::{LinkArgs, runtime};
use super::{Failure, Outcome};
use anyhow::anyhow;
use sortie::formats::fleet;

#[derive(clap::Args)]
pub struct Args {
    /// Our side of the link (udpin:HOST:PORT or udpout:HOST:PORT).
    #[arg(long, value_name = "URL")]
    connect: String,
    /// The vehicle's system id (default: the first vehicle heard).
    #[arg(long)]
    sysid: Option<u8>,
    #[command(flatten)]
    link: LinkArgs,
}

pub fn run(args: Args) -> Outcome {
    fleet::check_endpoint(&args.connect).map_err(|e| Failure::input(anyhow!("--connect {e}")))?;
    let opts = args.link.options(false).map_err(Failure::input)?;
    let rt = runtime().map_err(Failure::work)?;
    let retries = rt
        .block_on(sortie::link::fleet::clear(&args.connect, args.sysid, &opts))
        .map_err(|e| Failure::work(anyhow!("clear on {}: {e}", args.connect)))?;
    println!("mission cleared ({retries} retries)");
    Ok(())
}
