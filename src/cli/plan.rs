//! `sortie plan SCENARIO --out DIR`: plan a scenario (reconnaissance sorties and their relays),
//! fly every sortie into its MAVLink mission, check the missions before takeoff, and write
//! `plan.json`, `report.md`, `<sortie>.plan`, `<sortie>.waypoints`, `plan.geojson`, `map.svg`.
//!
//! Planning and the checks happen entirely before anything is written; the files are then
//! written into a fresh sibling directory and moved into DIR, so a failed plan, a mission that
//! fails its checks, or a failed write leaves DIR as it was.
//!
//! DIR is the plan's: it must be missing, empty, or hold a previous plan of sortie's and
//! nothing else ([`sortie::formats::out_dir`]); the previous plan's files that the new plan
//! does not replace are removed after it is in, so DIR never mixes two plans.
//!
//! A plan whose missions fail their checks is written, with the failures in report.md, into
//! `--keep-rejected DIR2` (default `DIR.rejected`), where it can be looked at; DIR is left as
//! it was.

use super::{Failure, Outcome};
use anyhow::Context;
use sortie::formats::{out_dir, report};
use sortie::plan::{self, Objective, PlanError, PlanOptions, Progress};
use sortie::scenario::WarningKind;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ObjectiveArg {
    /// Least total flight time (Eq. 11, t1 + t2), then least time in radar range.
    Time,
    /// Least time inside radar range (t1), then least flight time.
    Exposure,
    /// Least time until the last airframe lands.
    Makespan,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum SplitArg {
    /// Single linkage, then a local search over which subgroups each sortie flies, by what
    /// the sorties cost to fly (merge, relocate, exchange, split; each from its best base).
    Cost,
    /// Single linkage only, as the paper's Algorithm 1: the fewest groups that fit, each
    /// split at its longest link.
    Linkage,
}

/// Plan a mission: clusters, routes, bases and airframes, sensor geometry, exposure.
#[derive(clap::Args)]
pub struct Args {
    /// The scenario (TOML).
    scenario: PathBuf,
    /// Directory to write the plan into: plan.json, report.md, map.svg, plan.geojson and, per
    /// sortie, <sortie>.plan (QGroundControl) and <sortie>.waypoints (QGC WPL 110). Created if
    /// missing; else empty, or holding a previous plan (which the new one replaces).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Where a plan whose missions fail their checks is written for a look (default:
    /// OUT.rejected).
    #[arg(long, value_name = "DIR")]
    keep_rejected: Option<PathBuf>,
    /// Seed for the route engine (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Force the number of target groups K (default: the fewest whose sorties fit).
    #[arg(long)]
    clusters: Option<usize>,
    /// What to minimise.
    #[arg(long, value_enum, default_value_t = ObjectiveArg::Time)]
    objective: ObjectiveArg,
    /// Bound the planning to this many seconds: every search (the search for the number of
    /// target groups, route search and improvement, the relays' search for later take-offs, the
    /// bounds in the report) ends at the limit with the best it has, and what is left is the
    /// plan's construction, bounded by its size; the stage lines and report.md say which
    /// search the limit cut short. The
    /// missions and their pre-takeoff checks are then built and written as always.
    #[arg(long, value_name = "SECONDS")]
    time_limit: Option<f64>,
    /// Reproduce the paper as written: Table 4's clusters, Table 5's bases, one route shared
    /// by S-1 and S-2, capacity not enforced.
    #[arg(long)]
    paper: bool,
    /// How target subgroups are split into sorties (level 1); `linkage` is the paper's.
    #[arg(long, value_enum, default_value_t = SplitArg::Cost)]
    split: SplitArg,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
    /// No progress bar and no summary.
    #[arg(long)]
    quiet: bool,
    /// Plan no communication relays.
    #[arg(long)]
    no_relays: bool,
    /// Plan a scenario larger than plan takes otherwise (a group of more than 2 000 targets,
    /// more than 20 000 in all); the refusal estimates the time and memory it would take.
    #[arg(long)]
    force: bool,
    /// The most a reconnaissance take-off may be delayed so that fewer relays serve (0: never).
    #[arg(long, value_name = "HOURS", default_value_t = 4.0)]
    relay_delay_max: f64,
    /// Fly given routes instead of planning them: a JSON file of sorties, each a base, a
    /// sensor and its targets in order (docs/plan-json.md). sortie builds the sensor geometry,
    /// airframes, take-offs, relays and checks as for a plan of its own. For comparing other
    /// solvers' routes (bench/plan_quality.py).
    #[arg(long, value_name = "FILE.json", hide = true, conflicts_with_all = ["paper", "clusters"])]
    routes: Option<PathBuf>,
    #[command(flatten)]
    flight: super::export::FlightArgs,
}

pub fn run(args: Args) -> Outcome {
    let loaded = sortie::scenario::load_with_warnings(&args.scenario).map_err(Failure::input)?;
    let too_large: Vec<String> = loaded
        .warnings
        .iter()
        .filter(|w| w.kind == WarningKind::Size)
        .map(|w| format!("\n  {}", w.at.in_file(&args.scenario)))
        .collect();
    if !too_large.is_empty() && !args.force {
        return Err(Failure::input(anyhow::anyhow!(
            "{}: larger than plan takes without --force; nothing was planned or written:{}",
            args.scenario.display(),
            too_large.concat()
        )));
    }
    // The bank warning comes back per sortie from the mission checks, at the speed each flies.
    super::check::print_warnings(
        &args.scenario,
        loaded
            .warnings
            .iter()
            .filter(|w| w.kind != WarningKind::Bank),
    );
    let scenario = loaded.scenario;
    let opts = PlanOptions {
        seed: args.seed,
        clusters: args.clusters,
        objective: match args.objective {
            ObjectiveArg::Time => Objective::FlightTime,
            ObjectiveArg::Exposure => Objective::Exposure,
            ObjectiveArg::Makespan => Objective::Makespan,
        },
        paper: args.paper,
        split: match args.split {
            SplitArg::Cost => plan::Split::Cost,
            SplitArg::Linkage => plan::Split::Linkage,
        },
        relays: !args.no_relays,
        relay_max_delay: sortie::units::Hours(args.relay_delay_max),
        ..PlanOptions::default()
    };
    use sortie::limits::{PLAN_TIME_LIMIT_S, RELAY_DELAY_H, show};
    if !RELAY_DELAY_H.contains(args.relay_delay_max) {
        return Err(Failure::input(anyhow::anyhow!(
            "--relay-delay-max {}: a delay in hours must be {}",
            show(args.relay_delay_max),
            RELAY_DELAY_H.describe()
        )));
    }
    let flight = args.flight.options()?;
    let deadline = match args.time_limit {
        Some(s) if PLAN_TIME_LIMIT_S.contains(s) => {
            Some(Instant::now() + Duration::from_secs_f64(s))
        }
        Some(s) => {
            return Err(Failure::input(anyhow::anyhow!(
                "--time-limit {}: a time limit must be {}",
                show(s),
                PLAN_TIME_LIMIT_S.describe()
            )));
        }
        None => None,
    };
    // Before the planning time is spent: is --out ours to write?
    let out = out_dir::claim(&args.out).map_err(super::export::out_dir_failure)?;
    if let Some(keep) = &args.keep_rejected
        && same_place(keep, &args.out)
    {
        return Err(Failure::input(anyhow::anyhow!(
            "--keep-rejected {}: must not be --out, which only ever gets a plan that passes its checks",
            keep.display()
        )));
    }
    let stop = move || deadline.is_some_and(|d| Instant::now() >= d);
    let given = match &args.routes {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))
                .map_err(Failure::input)?;
            let routes: plan::fixed::Routes = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a routes file", path.display()))
                .map_err(Failure::input)?;
            Some((path, routes))
        }
        None => None,
    };
    let started = Instant::now();
    let stages = Stages::new(args.quiet, started);
    let progress = |p: Progress| stages.heard(p);
    let result = match &given {
        Some((path, routes)) => match plan::fixed::plan_routes(&scenario, &opts, routes) {
            Ok(p) => Ok(p),
            Err(plan::fixed::RoutesError::Plan(e)) => Err(e),
            Err(e) => {
                return Err(Failure::input(anyhow::anyhow!(
                    "{}: cannot fly the routes on {}: {e}",
                    path.display(),
                    args.scenario.display()
                )));
            }
        },
        None => plan::plan(&scenario, &opts, &progress, &stop),
    };
    let mut plan = result.map_err(|e| {
        let what = anyhow::anyhow!("{}: cannot plan: {e}", args.scenario.display());
        match e {
            PlanError::BadClusterCount { .. }
            | PlanError::UnknownSensor(_)
            | PlanError::Paper(_) => Failure::input(what),
            PlanError::NoTargets
            | PlanError::NoRecon
            | PlanError::Endurance(_)
            | PlanError::Relay(_) => Failure::work(what),
        }
    })?;
    // Hour 0: the scenario's [mission] start, else now (to the second).
    if plan.start_utc.is_none() {
        let now = time::OffsetDateTime::now_utc();
        plan.start_utc = Some(now.replace_nanosecond(0).unwrap_or(now));
    }
    stages.step("missions and pre-takeoff checks");
    let (flight_files, checks) = sortie::formats::flight_files::flight_files_and_checks(
        &mut plan, &flight,
    )
    .map_err(|e| {
        Failure::work(anyhow::anyhow!(
            "{}: the plan's missions cannot be written: {e}",
            args.scenario.display()
        ))
    })?;
    for w in checks.warnings() {
        eprintln!("warning: {w}");
    }
    let json = serde_json::to_vec_pretty(&plan)
        .context("serialising the plan")
        .map_err(Failure::work)?;
    let report = if checks.passes() {
        report::render(&plan)
    } else {
        report::render_rejected(&plan, &checks)
    };
    let mut files: Vec<(String, Vec<u8>)> = vec![
        ("plan.json".into(), json),
        ("report.md".into(), report.into_bytes()),
    ];
    files.extend(flight_files.into_iter().map(|(n, t)| (n, t.into_bytes())));
    if !checks.passes() {
        return Err(rejected(&args, &files, &checks));
    }
    stages.step("writing files");
    write_plan(&out, &files).map_err(Failure::work)?;
    stages.finish();
    let elapsed = started.elapsed().as_secs_f64();
    use sortie::scenario::Role;
    use sortie::words::of;
    let flown = |s: &&sortie::plan::Sortie| {
        s.flown
            .as_ref()
            .map_or((s.length_km.0, s.time_h.0), |f| (f.length_km.0, f.time_h.0))
    };
    let relays: Vec<_> = plan
        .sorties
        .iter()
        .filter(|s| s.role == Role::Relay)
        .collect();
    let relay_km: f64 = relays.iter().map(|s| flown(s).0).sum();
    let relay_h: f64 = relays.iter().map(|s| flown(s).1).sum();
    let recon = plan.sorties.len() - relays.len();
    if args.json {
        let summary = serde_json::json!({
            "scenario": args.scenario.display().to_string(),
            "out": args.out.display().to_string(),
            "seed": plan.seed,
            "clusters": plan.clusters.len(),
            "sorties": plan.sorties.len(),
            "reconnaissance_sorties": recon,
            "relay_sorties": relays.len(),
            "totals": plan.totals,
            "relay_km": relay_km,
            "relay_airframes": plan.relays.as_ref().map_or(0, |r| r.airframes),
            "bounds": sortie::plan::bounds::sensor_bounds(&plan.scenario, &plan.sorties),
            "seconds": elapsed,
        });
        println!("{summary}");
    } else if !args.quiet {
        let t = &plan.totals;
        println!(
            "{}: {} of {} ({} targets); {}: {:.1} km, {:.2} h flown ({:.2} h in radar range), the last landing at {:.2} h",
            args.scenario.display(),
            of(plan.clusters.len(), "target group"),
            of(scenario.groups.len(), "target subgroup"),
            scenario.target_count(),
            of(recon, "reconnaissance sortie"),
            t.flown_km.unwrap_or(t.distance_km).0,
            t.flown_time_h.unwrap_or(t.flight_time_h).0,
            t.exposure_h.0,
            t.makespan_h.0
        );
        if let Some(r) = &plan.relays {
            println!(
                "relays: {} by {} (lower bound {}): {relay_km:.1} km, {relay_h:.2} h flown",
                of(relays.len(), "relay sortie"),
                of(r.airframes as usize, "airframe"),
                r.lower_bound
            );
        }
        println!(
            "pre-takeoff checks: {} {}",
            of(checks.missions.len(), "mission"),
            if checks.missions.len() == 1 {
                "passes"
            } else {
                "pass"
            }
        );
        println!(
            "wrote {} into {}: plan.json, report.md, map.svg, plan.geojson, a .plan and a .waypoints per sortie",
            of(files.len(), "file"),
            args.out.display()
        );
    }
    Ok(())
}

/// Whether two paths name one directory (as written, or once both exist).
fn same_place(a: &Path, b: &Path) -> bool {
    a == b
        || matches!(
            (std::fs::canonicalize(a), std::fs::canonicalize(b)),
            (Ok(x), Ok(y)) if x == y
        )
}

/// `dir` with `suffix` added to its name: `out/paper` → `out/paper.rejected`.
fn sibling(dir: &Path, suffix: &str) -> PathBuf {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .or_else(|| {
            std::fs::canonicalize(dir)
                .ok()?
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "plan".into());
    dir.with_file_name(format!("{name}{suffix}"))
}

/// Write the plan into the directory claimed for it, then remove the previous plan's files it
/// did not replace.
fn write_plan(dir: &out_dir::PlanDir, files: &[(String, Vec<u8>)]) -> anyhow::Result<()> {
    write_all_or_nothing(&dir.dir, files)?;
    let written: Vec<String> = files.iter().map(|(n, _)| n.clone()).collect();
    dir.remove_previous(&written)?;
    Ok(())
}

/// The failure of a plan whose missions fail their checks, after writing it where it can be
/// looked at (`--keep-rejected`, else `<out>.rejected`).
fn rejected(
    args: &Args,
    files: &[(String, Vec<u8>)],
    checks: &sortie::flight::endurance::Report,
) -> Failure {
    let keep = args
        .keep_rejected
        .clone()
        .unwrap_or_else(|| sibling(&args.out, ".rejected"));
    let kept = out_dir::claim(&keep)
        .map_err(anyhow::Error::from)
        .and_then(|d| write_plan(&d, files));
    let n = checks.failures().count();
    let head = format!(
        "{}: {n} of {} missions fail the pre-takeoff checks; nothing was written to {}",
        args.scenario.display(),
        checks.missions.len(),
        args.out.display()
    );
    let kept = match kept {
        Ok(()) => format!(
            "the rejected plan (plan.json, report.md listing the failures, the missions) is in {} for a look",
            keep.display()
        ),
        Err(e) => format!("the rejected plan could not be kept either: {e:#}"),
    };
    Failure::work(anyhow::anyhow!("{head}; {kept}:\n{}", checks.table(false)))
}

/// Write `files` into `dir` so that either all of them land or none does: they are written
/// into a fresh sibling directory first, then moved in.
fn write_all_or_nothing(dir: &Path, files: &[(String, Vec<u8>)]) -> anyhow::Result<()> {
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)
        .with_context(|| format!("cannot create {}", parent.display()))?;
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let staging = parent.join(format!(".{name}.partial-{}", std::process::id()));
    // The staging directory is ours, not the user's: errors name the files as they will be
    // in `dir`.
    let result = (|| -> anyhow::Result<()> {
        std::fs::create_dir(&staging)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        for (f, bytes) in files {
            std::fs::write(staging.join(f), bytes)
                .with_context(|| format!("writing {}", dir.join(f).display()))?;
        }
        if !dir.exists() {
            std::fs::rename(&staging, dir)
                .with_context(|| format!("creating {}", dir.display()))?;
        } else {
            if !dir.is_dir() {
                anyhow::bail!("{} exists and is not a directory", dir.display());
            }
            for (f, _) in files {
                std::fs::rename(staging.join(f), dir.join(f))
                    .with_context(|| format!("writing {}", dir.join(f).display()))?;
            }
            std::fs::remove_dir(&staging).ok();
        }
        Ok(())
    })();
    if result.is_err() {
        std::fs::remove_dir_all(&staging).ok();
    }
    result
}

/// What `plan` tells the user while it works: a bar on a terminal, one line per stage on a
/// pipe or file (so a log shows where the time went), and a debug trace either way
/// (`SORTIE_LOG=sortie=debug`). Nothing with `--quiet`, the trace aside.
struct Stages {
    bar: Option<indicatif::ProgressBar>,
    lines: bool,
    started: Instant,
}

impl Stages {
    fn new(quiet: bool, started: Instant) -> Self {
        let terminal = std::io::stderr().is_terminal();
        Stages {
            bar: (!quiet && terminal).then(|| indicatif::ProgressBar::new(0)),
            lines: !quiet && !terminal,
            started,
        }
    }

    fn heard(&self, p: Progress) {
        match p {
            Progress::Stage { name, total } => {
                tracing::debug!(stage = %name, routes = total, "planning stage");
                if let Some(b) = &self.bar {
                    if let Ok(style) = indicatif::ProgressStyle::with_template(
                        "{spinner} {msg:>16} [{bar:30}] {pos}/{len} routes {elapsed}",
                    ) {
                        b.set_style(style.progress_chars("=> "));
                    }
                    b.set_message(name);
                    b.set_length(total as u64);
                    b.set_position(0);
                } else if self.lines && total > 0 {
                    // A stage whose routes are all known already computes nothing to wait for.
                    self.line(&format!(
                        "{name}: {} to compute",
                        sortie::words::of(total, "route")
                    ));
                }
            }
            Progress::Routes { done } => {
                if let Some(b) = &self.bar {
                    // Never more done than the stage announced.
                    b.set_position((done as u64).min(b.length().unwrap_or(0)));
                }
            }
            Progress::Step { name } => self.step(&name),
        }
    }

    fn step(&self, name: &str) {
        tracing::debug!(stage = %name, "planning stage");
        if let Some(b) = &self.bar {
            if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} {msg} {elapsed}")
            {
                b.set_style(style);
            }
            b.set_message(name.to_owned());
            b.enable_steady_tick(Duration::from_millis(200));
        } else if self.lines {
            self.line(name);
        }
    }

    fn line(&self, what: &str) {
        eprintln!(
            "plan: {:7.1} s  {what}",
            self.started.elapsed().as_secs_f64()
        );
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Drop for Stages {
    fn drop(&mut self) {
        // A refusal's message must not land on a half-drawn bar.
        self.finish();
    }
}
