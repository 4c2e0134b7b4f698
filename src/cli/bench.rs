//! `sortie bench tsp DIR`: the route engine on every TSPLIB instance listed in DIR/optima.csv,
//! printed as Markdown tables of gaps to the optimum — the default engine first, then (with
//! `--ablation`) the paper's colony against the plain colony, MMAS and fuzzy MMAS, with and
//! without local search, all at the same time budget.

use super::tsp::{self, ConstructionArg, EngineArgs, VariantArg};
use super::{Failure, Outcome};
use anyhow::{Context, anyhow};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// Gaps to the TSPLIB optima.
    Tsp(TspArgs),
}

#[derive(clap::Args)]
struct TspArgs {
    /// A folder with NAME.tsp files and optima.csv (name,n,optimal_length).
    dir: PathBuf,
    /// Seconds per run.
    #[arg(long, default_value_t = 10.0)]
    time_limit: f64,
    /// Seeds 1..=N per instance.
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// Seeds per instance above --big-n nodes.
    #[arg(long, default_value_t = 1)]
    big_seeds: u64,
    /// Instances with more nodes than this are "big": they run --big-seeds seeds instead of
    /// --seeds.
    #[arg(long, value_name = "NODES", default_value_t = 300)]
    big_n: usize,
    /// Also run the ablation: every variant, with and without local search, and the paper's
    /// own construction.
    #[arg(long)]
    ablation: bool,
    /// Skip the default-engine table (with --ablation).
    #[arg(long)]
    no_main: bool,
    /// Only these instances (comma-separated names).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Worker threads per run (a seeded run with an iteration limit gives the same tour
    /// whatever the count; a time-limited run does more iterations with more).
    #[arg(long, default_value_t = 2)]
    threads: usize,
}

struct Entry {
    name: String,
    optimum: f64,
    file: PathBuf,
}

fn read_optima(dir: &Path) -> Result<Vec<Entry>, Failure> {
    let path = dir.join("optima.csv");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: cannot read", path.display()))
        .map_err(Failure::input)?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if line.trim().is_empty() {
            continue;
        }
        let bad = || {
            Failure::input(anyhow!(
                "{}: line {}: expected name,n,optimal_length",
                path.display(),
                i + 1
            ))
        };
        if f.len() != 3 {
            return Err(bad());
        }
        let optimum: f64 = f[2].parse().map_err(|_| bad())?;
        out.push(Entry {
            name: f[0].to_string(),
            optimum,
            file: dir.join(format!("{}.tsp", f[0])),
        });
    }
    Ok(out)
}

/// One configuration of the engine.
struct Config {
    label: String,
    variant: VariantArg,
    construction: Option<ConstructionArg>,
    local_search: bool,
}

struct Row {
    n: usize,
    lengths: Vec<f64>,
    seconds_to_best: Vec<f64>,
    seconds: Vec<f64>,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

pub fn run(args: Args) -> Outcome {
    let What::Tsp(a) = args.what;
    let mut entries = read_optima(&a.dir)?;
    if !a.only.is_empty() {
        entries.retain(|e| a.only.contains(&e.name));
    }
    let main = Config {
        label: "default (fuzzy-mmas, focused, 2-opt+Or-opt)".into(),
        variant: VariantArg::FuzzyMmas,
        construction: None,
        local_search: true,
    };
    let mut configs: Vec<Config> = Vec::new();
    if !a.no_main {
        configs.push(main);
    }
    if a.ablation {
        for (variant, name) in [
            (VariantArg::PaperFuzzy, "paper-fuzzy"),
            (VariantArg::Plain, "plain"),
            (VariantArg::Mmas, "mmas"),
            (VariantArg::FuzzyMmas, "fuzzy-mmas"),
        ] {
            for ls in [true, false] {
                configs.push(Config {
                    label: format!("{name}, focused, {}", if ls { "LS" } else { "no LS" }),
                    variant,
                    construction: None,
                    local_search: ls,
                });
            }
        }
        configs.push(Config {
            label: "paper-fuzzy as published (Eq. 13 over all nodes, no LS)".into(),
            variant: VariantArg::PaperFuzzy,
            construction: Some(ConstructionArg::Paper),
            local_search: false,
        });
        configs.push(Config {
            label: "plain as published (Eq. 13 over all nodes, no LS)".into(),
            variant: VariantArg::Plain,
            construction: Some(ConstructionArg::Paper),
            local_search: false,
        });
    }
    let mut out = String::new();
    let mut summary = String::new();
    let _ = writeln!(
        summary,
        "| configuration | instances | mean gap % | max gap % |\n|---|---|---|---|"
    );
    for cfg in &configs {
        let mut rows = Vec::new();
        for e in &entries {
            let inst = tsp::load(&e.file)?;
            let n = inst.dimension;
            let seeds = if n > a.big_n { a.big_seeds } else { a.seeds };
            let mut row = Row {
                n,
                lengths: vec![],
                seconds_to_best: vec![],
                seconds: vec![],
            };
            for seed in 1..=seeds.max(1) {
                let engine = EngineArgs {
                    seed,
                    time_limit: Some(a.time_limit),
                    iterations: None,
                    ants: None,
                    variant: cfg.variant,
                    construction: cfg.construction,
                    no_local_search: !cfg.local_search,
                    candidates: None,
                    threads: a.threads,
                };
                let r = tsp::solve(&inst, &engine)?;
                let len = inst.tour_length(&r.solution.order);
                if (len - r.solution.cost).abs() > 1e-6 {
                    return Err(Failure::work(anyhow!(
                        "{}: reported {} but the tour is {len} long",
                        e.name,
                        r.solution.cost
                    )));
                }
                eprintln!(
                    "{} seed {seed} [{}]: {len} ({:.3} %) best at {:.2} s",
                    e.name,
                    cfg.label,
                    100.0 * (len / e.optimum - 1.0),
                    r.seconds_to_best
                );
                row.lengths.push(len);
                row.seconds_to_best.push(r.seconds_to_best);
                row.seconds.push(r.seconds);
            }
            rows.push((e, row));
        }
        let _ = writeln!(out, "\n### {} — {} s per run\n", cfg.label, a.time_limit);
        let _ = writeln!(
            out,
            "| instance | n | optimum | seeds | best | mean | mean gap % | max gap % | s to best (mean) | s total (mean) |\n|---|---|---|---|---|---|---|---|---|---|"
        );
        let mut gaps = Vec::new();
        let mut max_gap: f64 = 0.0;
        for (e, r) in &rows {
            let g: Vec<f64> = r
                .lengths
                .iter()
                .map(|l| 100.0 * (l / e.optimum - 1.0))
                .collect();
            let mg = g.iter().cloned().fold(0.0, f64::max);
            max_gap = max_gap.max(mg);
            gaps.push(mean(&g));
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {:.1} | {:.3} | {:.3} | {:.2} | {:.2} |",
                e.name,
                r.n,
                e.optimum,
                r.lengths.len(),
                r.lengths.iter().cloned().fold(f64::INFINITY, f64::min),
                mean(&r.lengths),
                mean(&g),
                mg,
                mean(&r.seconds_to_best),
                mean(&r.seconds)
            );
        }
        let _ = writeln!(out, "\nmean gap over instances: {:.3} %", mean(&gaps));
        let _ = writeln!(
            summary,
            "| {} | {} | {:.3} | {:.3} |",
            cfg.label,
            rows.len(),
            mean(&gaps),
            max_gap
        );
    }
    println!("{out}");
    println!("\n### Summary — {} s per run\n\n{summary}", a.time_limit);
    Ok(())
}
