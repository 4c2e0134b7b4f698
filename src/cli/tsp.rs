//! `sortie tsp FILE.tsp`: solve a TSPLIB instance with the route engine, print the length.

use super::{Failure, Outcome};
use anyhow::Context;
use sortie::formats::tsplib;
use sortie::plan::aco::{self, Budget, Construction, Params, Shape, StopReason, Variant};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum VariantArg {
    /// The paper's colony: Ant System trails with the fuzzy deposit of Table 3.
    PaperFuzzy,
    /// Ant System trails with a fixed deposit Q.
    Plain,
    /// MAX-MIN Ant System (bounded trails, restarts on stagnation).
    Mmas,
    /// MAX-MIN trails with the paper's fuzzy deposit (the default).
    FuzzyMmas,
}

impl From<VariantArg> for Variant {
    fn from(v: VariantArg) -> Self {
        match v {
            VariantArg::PaperFuzzy => Variant::PaperFuzzy,
            VariantArg::Plain => Variant::Plain,
            VariantArg::Mmas => Variant::Mmas,
            VariantArg::FuzzyMmas => Variant::FuzzyMmas,
        }
    }
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ConstructionArg {
    /// Eq. 13 over every unvisited node (the paper).
    Paper,
    /// Eq. 13 over the nearest-neighbour candidates.
    Candidates,
    /// Rebuild part of the best tour (the default).
    Focused,
}

/// Solve a TSPLIB instance (EUC_2D, CEIL_2D, ATT, GEO, MAN_2D, MAX_2D, EUC_3D, EXPLICIT).
#[derive(clap::Args)]
pub struct Args {
    /// The instance (.tsp).
    file: PathBuf,
    #[command(flatten)]
    engine: EngineArgs,
    /// Print name, n, length, tour (1-based ids), seconds and iterations as JSON.
    #[arg(long)]
    json: bool,
}

/// The engine's settings, shared with `sortie bench tsp`.
#[derive(clap::Args, Clone)]
pub struct EngineArgs {
    /// Seed of the colony's random draws: the same seed, iteration limit and instance give the
    /// same tour whatever --threads.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop after this many seconds (then the iteration limit is off unless given).
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Stop after this many colony iterations (default 200; none with --time-limit). Without
    /// --time-limit the search also ends once 50 iterations in a row find no shorter tour.
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Ants (tours built) per iteration (default 30).
    #[arg(long)]
    pub ants: Option<usize>,
    /// Which colony updates the trails.
    #[arg(long, value_enum, default_value = "fuzzy-mmas")]
    pub variant: VariantArg,
    /// How ants build tours (default: focused).
    #[arg(long, value_enum)]
    pub construction: Option<ConstructionArg>,
    /// Ants only: no 2-opt / Or-opt.
    #[arg(long)]
    pub no_local_search: bool,
    /// Candidate list length (nearest neighbours per city).
    #[arg(long)]
    pub candidates: Option<usize>,
    /// Worker threads (the result does not depend on it).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

impl EngineArgs {
    pub fn params(&self) -> Result<Params, Failure> {
        let mut p = Params {
            variant: self.variant.into(),
            local_search: !self.no_local_search,
            seed: self.seed,
            threads: self.threads.max(1),
            ..Params::default()
        };
        if let Some(c) = self.construction {
            p.construction = match c {
                ConstructionArg::Paper => Construction::Paper,
                ConstructionArg::Candidates => Construction::Candidates,
                ConstructionArg::Focused => Params::default().construction,
            };
        }
        if let Some(t) = self.time_limit {
            if !(t.is_finite() && t > 0.0) {
                return Err(Failure::input(anyhow::anyhow!(
                    "--time-limit must be a positive number of seconds, got {t}"
                )));
            }
            // A time budget is meant to be used: no iteration or stagnation stop unless asked.
            p.iterations = usize::MAX;
            p.stall_limit = None;
        }
        if let Some(i) = self.iterations {
            p.iterations = i;
        }
        if let Some(k) = self.candidates {
            p.candidates = k;
        }
        if let Some(a) = self.ants {
            if a == 0 {
                return Err(Failure::input(anyhow::anyhow!("--ants must be at least 1")));
            }
            p.ants = a;
        }
        Ok(p)
    }
}

/// A wall-clock deadline, the CLI's side of the engine's [`Budget`].
pub struct Deadline {
    start: Instant,
    limit: Option<Duration>,
    /// When the last improvement came, in seconds from the start.
    last_improvement: std::cell::Cell<f64>,
}

impl Deadline {
    pub fn new(limit_seconds: Option<f64>) -> Self {
        Deadline {
            start: Instant::now(),
            limit: limit_seconds.map(Duration::from_secs_f64),
            last_improvement: std::cell::Cell::new(0.0),
        }
    }

    pub fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}

impl Budget for Deadline {
    fn stop(&self) -> bool {
        self.limit.is_some_and(|l| self.start.elapsed() >= l)
    }
    fn used(&self) -> Option<f64> {
        self.limit
            .map(|l| self.start.elapsed().as_secs_f64() / l.as_secs_f64())
    }
    fn improved(&self, _cost: f64) {
        self.last_improvement.set(self.elapsed());
    }
}

pub fn load(path: &Path) -> Result<tsplib::Instance, Failure> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))
        .map_err(Failure::input)?;
    tsplib::parse(&text)
        .with_context(|| format!("{}: not a TSPLIB instance this tool reads", path.display()))
        .map_err(Failure::input)
}

pub struct Run {
    pub solution: aco::Solution,
    pub seconds: f64,
    /// When the returned order was found.
    pub seconds_to_best: f64,
}

/// Solve with a deadline measured from the call (parsing is not counted).
pub fn solve(inst: &tsplib::Instance, engine: &EngineArgs) -> Result<Run, Failure> {
    let params = engine.params()?;
    let clock = Deadline::new(engine.time_limit);
    let solution = aco::solve_with_budget(inst, Shape::Closed, &params, &clock)
        .map_err(|e| Failure::input(anyhow::Error::new(e)))?;
    Ok(Run {
        solution,
        seconds: clock.elapsed(),
        seconds_to_best: clock.last_improvement.get(),
    })
}

pub fn run(args: Args) -> Outcome {
    let inst = load(&args.file)?;
    let run = solve(&inst, &args.engine)?;
    let sol = &run.solution;
    if args.json {
        let out = serde_json::json!({
            "name": inst.name,
            "n": inst.dimension,
            "length": sol.cost,
            "tour": sol.order.iter().map(|&v| v + 1).collect::<Vec<_>>(),
            "seconds": run.seconds,
            "seconds_to_best": run.seconds_to_best,
            "iterations": sol.iterations,
            "variant": Variant::from(args.engine.variant).name(),
            "seed": args.engine.seed,
            "stop": stop_key(sol.reason),
        });
        println!("{out}");
    } else {
        println!(
            "{}: n = {}, length {} after {} iterations in {:.2} s ({})",
            inst.name,
            inst.dimension,
            sol.cost,
            sol.iterations,
            run.seconds,
            stop_text(sol.reason, &args.engine.params()?)
        );
    }
    Ok(())
}

/// Why the search ended, for `--json`: a fixed word a script can match.
pub fn stop_key(reason: StopReason) -> &'static str {
    match reason {
        StopReason::Exact => "exact",
        StopReason::IterationLimit => "iteration-limit",
        StopReason::Stopped => "time-limit",
        StopReason::Degenerated => "no-improvement",
    }
}

/// Why the search ended, in words.
pub fn stop_text(reason: StopReason, params: &Params) -> String {
    match reason {
        StopReason::Exact => "solved exactly: small enough for Held-Karp".into(),
        StopReason::IterationLimit => {
            format!("stopped at the limit of {} iterations", params.iterations)
        }
        StopReason::Stopped => "stopped at the time limit".into(),
        StopReason::Degenerated => match params.stall_limit {
            Some(n) => format!("stopped: no shorter tour in the last {n} iterations"),
            None => "stopped: no shorter tour for many iterations".into(),
        },
    }
}
