//! `sortie scenario generate`: write a synthetic scenario of any size (for benchmarks).

use super::{Failure, Outcome};
use anyhow::Context;
use sortie::scenario::generate::{GenerateParams, generate, to_toml};
use std::path::PathBuf;

/// Work with scenario files.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Sub,
}

#[derive(clap::Subcommand)]
enum Sub {
    /// Generate a synthetic scenario: a front of target groups on a grid 40 km apart (at most
    /// six rows), radars at 70 km, bases along its near side outside radar range, the paper's
    /// airframes and sensors.
    Generate(GenerateArgs),
}

#[derive(clap::Args)]
struct GenerateArgs {
    /// Number of targets.
    #[arg(long)]
    targets: usize,
    /// Number of target groups (radar stations); default about 7 targets a group.
    #[arg(long)]
    groups: Option<usize>,
    /// Number of bases; default one per 4 reconnaissance airframes.
    #[arg(long)]
    bases: Option<usize>,
    /// Number of reconnaissance airframes (FY-1); default one per 50 targets, at least 8.
    #[arg(long)]
    airframes: Option<usize>,
    /// Number of relay airframes (FY-2); default two per reconnaissance airframe.
    #[arg(long)]
    relays: Option<usize>,
    /// Seed of the layout.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write here instead of stdout (refuses to overwrite unless --force).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overwrite --out if it exists, and generate more targets than `sortie plan` takes
    /// without its own --force (20 000).
    #[arg(long)]
    force: bool,
}

pub fn run(args: Args) -> Outcome {
    let Sub::Generate(a) = args.command;
    let most = sortie::scenario::limits::PLAN_TARGETS;
    if a.targets > most && !a.force {
        // A target is about 70 bytes of TOML, and the whole text is built in memory.
        return Err(Failure::input(anyhow::anyhow!(
            "--targets {}: more than the {most} sortie plan takes without --force; planning them would take {}, and the file would be some {}; pass --force to generate it anyway",
            a.targets,
            sortie::scenario::plan_estimate(a.targets),
            sortie::scenario::bytes(a.targets as f64 * 70.0)
        )));
    }
    let mut p = GenerateParams::for_targets(a.targets, a.seed);
    if let Some(g) = a.groups {
        p.groups = g;
    }
    if let Some(n) = a.airframes {
        p.airframes = n;
        p.bases = n.div_ceil(4).max(1);
        p.relays = 2 * n;
    }
    if let Some(n) = a.relays {
        p.relays = n;
    }
    if let Some(b) = a.bases {
        p.bases = b;
    }
    let sc = generate(&p).map_err(Failure::input)?;
    let text = to_toml(&sc);
    match a.out {
        None => print!("{text}"),
        Some(path) => {
            if path.exists() && !a.force {
                return Err(Failure::input(anyhow::anyhow!(
                    "{} exists; pass --force to overwrite",
                    path.display()
                )));
            }
            let tmp = path.with_extension("toml.partial");
            std::fs::write(&tmp, text)
                .and_then(|_| std::fs::rename(&tmp, &path))
                .with_context(|| format!("writing {}", path.display()))
                .map_err(|e| {
                    std::fs::remove_file(&tmp).ok();
                    Failure::work(e)
                })?;
        }
    }
    Ok(())
}
