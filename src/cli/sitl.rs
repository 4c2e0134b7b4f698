//! `sortie sitl up --fleet FLEET.toml [--plan DIR] [--detach]`, `sortie sitl down --fleet
//! FLEET.toml`: one simulated autopilot per fleet vehicle (the Python mock in `sitl/`), so the
//! whole flow can be tried on one machine.
//!
//! A thin wrapper round `sitl/fleet_up.py`: it provisions `sitl/.venv` with `sitl/setup.sh`,
//! then runs the launcher. With `--plan DIR` every vehicle flying a sortie of that plan starts
//! where its mission takes off (item 0 of `DIR/<sortie>.waypoints`) and with the limits its
//! airframe type needs (its cruise and highest speed, the bank its turn radius takes), unless
//! the fleet file sets them: the simulated vehicles are configured as the scenario's airframes,
//! as an operator configures real ones. `--detach` returns once every vehicle is serving and
//! leaves them running until `sitl down`.

use super::{Failure, Outcome};
use anyhow::anyhow;
use sortie::flight::bank::bank_for_turn;
use sortie::formats::{self, flight_files::file_stem, wpl};
use sortie::units::KmPerHour;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Sub,
}

#[derive(clap::Subcommand)]
enum Sub {
    /// Start one mock per vehicle of the fleet file and keep them running (Ctrl-C stops them;
    /// with --detach, `sortie sitl down`).
    Up {
        /// The fleet file: [[vehicle]] id, connect, sysid, and optionally home = [lat, lon,
        /// alt_m], autopilot = "ardupilot" | "px4", params = { NAME = value }.
        #[arg(long, value_name = "FLEET.toml")]
        fleet: PathBuf,
        /// A plan directory: each vehicle flying one of its sorties starts at that sortie's
        /// take-off, with its airframe's speed and bank limits (the fleet file's own keys win).
        #[arg(long, value_name = "DIR")]
        plan: Option<PathBuf>,
        /// Return once every vehicle is serving, leaving them running in the background.
        #[arg(long)]
        detach: bool,
        /// The sitl directory of a sortie checkout.
        #[arg(long, default_value = "sitl")]
        sitl_dir: PathBuf,
        /// Further options passed to every mock (e.g. --drop 0.2 --fly).
        #[arg(last = true)]
        mock_args: Vec<String>,
    },
    /// Stop the vehicles `sitl up --detach` started for this fleet file.
    Down {
        /// The fleet file given to `sitl up --detach` (its vehicles' pid and log files are
        /// found from it).
        #[arg(long, value_name = "FLEET.toml")]
        fleet: PathBuf,
    },
}

pub fn run(args: Args) -> Outcome {
    match args.command {
        Sub::Up {
            fleet,
            plan,
            detach,
            sitl_dir,
            mock_args,
        } => up(&fleet, plan.as_deref(), detach, &sitl_dir, &mock_args),
        Sub::Down { fleet } => down(&fleet),
    }
}

/// Where a detached fleet's pid and log live: one pair per fleet file.
fn state_files(fleet: &Path) -> Result<(PathBuf, PathBuf), Failure> {
    let canonical = fleet
        .canonicalize()
        .map_err(|e| Failure::input(anyhow!("{}: {e}", fleet.display())))?;
    // FNV-1a of the path: a stable name without a hashing crate.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in canonical.to_string_lossy().bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    let base = std::env::temp_dir().join(format!("sortie-sitl-{h:016x}"));
    Ok((base.with_extension("pid"), base.with_extension("log")))
}

fn up(
    fleet: &Path,
    plan: Option<&Path>,
    detach: bool,
    sitl_dir: &Path,
    mock_args: &[String],
) -> Outcome {
    if !fleet.is_file() {
        return Err(Failure::input(anyhow!(
            "{}: no such fleet file",
            fleet.display()
        )));
    }
    let setup = sitl_dir.join("setup.sh");
    let script = sitl_dir.join("fleet_up.py");
    if !setup.is_file() || !script.is_file() {
        return Err(Failure::input(anyhow!(
            "{}: not a sortie sitl directory (needs setup.sh and fleet_up.py); give --sitl-dir",
            sitl_dir.display()
        )));
    }
    let (fleet_arg, temporary) = match plan {
        Some(dir) => (fleet_for_plan(fleet, dir)?, true),
        None => (fleet.to_path_buf(), false),
    };
    eprintln!(
        "sitl: provisioning {} (first run: about 30 s)",
        sitl_dir.join(".venv").display()
    );
    let status = Command::new("bash")
        .arg(&setup)
        .status()
        .map_err(|e| Failure::work(anyhow!("{}: {e}", setup.display())))?;
    if !status.success() {
        return Err(Failure::work(anyhow!(
            "{} failed ({status})",
            setup.display()
        )));
    }
    let mut cmd = Command::new(sitl_dir.join(".venv/bin/python"));
    cmd.arg(&script).arg("--fleet").arg(&fleet_arg);
    if temporary {
        cmd.arg("--remove-fleet-file");
    }
    if detach {
        return start_detached(cmd, fleet, mock_args);
    }
    if !mock_args.is_empty() {
        cmd.arg("--").args(mock_args);
    }
    run_launcher(cmd, &script)
}

/// The fleet file with each planned vehicle's home and limits filled in, written to a file of
/// this run's (the launcher removes it once read).
fn fleet_for_plan(fleet: &Path, dir: &Path) -> Result<PathBuf, Failure> {
    let input = |e: String| Failure::input(anyhow!(e));
    // Bad UTF-8 is placed at its byte and line, as every other reader places it.
    let text = formats::flight_files::read_text(fleet).map_err(|e| input(e.to_string()))?;
    // Checked as `upload` checks it, then edited as TOML so that every other key stays.
    formats::fleet::parse(&text).map_err(|e| input(e.in_file(fleet)))?;
    let mut doc: toml::Table =
        toml::from_str(&text).map_err(|e| input(format!("{}: {e}", fleet.display())))?;
    let plan = formats::read_plan(&dir.join("plan.json")).map_err(Failure::input)?;
    let Some(toml::Value::Array(vehicles)) = doc.get_mut("vehicle") else {
        return Err(input(format!("{}: no [[vehicle]]", fleet.display())));
    };
    for v in vehicles.iter_mut() {
        let Some(t) = v.as_table_mut() else { continue };
        let Some(id) = t.get("id").and_then(|i| i.as_str()).map(str::to_owned) else {
            continue;
        };
        let Some(sortie) = plan.sorties.iter().find(|s| s.id == id) else {
            eprintln!(
                "sitl: vehicle `{id}` flies no sortie of {}: started at the default home",
                dir.display()
            );
            continue;
        };
        let file = dir.join(format!("{}.waypoints", file_stem(&sortie.id)));
        let items = formats::flight_files::read_text(&file)
            .map_err(|e| input(e.to_string()))
            .and_then(|s| wpl::parse(&s).map_err(|e| input(format!("{}: {e}", file.display()))))?;
        if let Some(home) = items.first()
            && !t.contains_key("home")
        {
            let lat = f64::from(home.x) / 1e7;
            let lon = f64::from(home.y) / 1e7;
            t.insert(
                "home".into(),
                toml::Value::Array(vec![lat.into(), lon.into(), f64::from(home.z).into()]),
            );
        }
        let Some(af) = plan
            .scenario
            .airframes
            .iter()
            .find(|a| a.name == sortie.airframe_type)
        else {
            continue;
        };
        let cruise = af.speed.to_metres_per_second();
        let fastest = items
            .iter()
            .filter(|i| i.command == mavlink::dialects::common::MavCmd::MAV_CMD_DO_CHANGE_SPEED)
            .map(|i| f64::from(i.param2))
            .fold(cruise, f64::max);
        // A little above what the mission asks, as an operator leaves headroom.
        let max = (fastest * 1.1).ceil();
        let bank = bank_for_turn(af.turn_radius, KmPerHour(fastest * 3.6))
            .angle
            .0;
        let roll = (bank.ceil() + 1.0).clamp(45.0, 85.0);
        let px4 = t.get("autopilot").and_then(|a| a.as_str()) == Some("px4");
        let (n_cruise, n_max, n_roll) = if px4 {
            ("FW_AIRSPD_TRIM", "FW_AIRSPD_MAX", "FW_R_LIM")
        } else {
            ("AIRSPEED_CRUISE", "AIRSPEED_MAX", "ROLL_LIMIT_DEG")
        };
        let params = t
            .entry("params")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let Some(p) = params.as_table_mut() {
            p.entry(n_cruise)
                .or_insert(toml::Value::Float(cruise.ceil()));
            // ArduPlane's AIRSPEED_MAX is an integer parameter.
            p.entry(n_max).or_insert(if px4 {
                toml::Value::Float(max)
            } else {
                toml::Value::Integer(max as i64)
            });
            p.entry(n_roll).or_insert(toml::Value::Float(roll));
        }
    }
    let out = std::env::temp_dir().join(format!("sortie-sitl-fleet-{}.toml", std::process::id()));
    let text = toml::to_string(&doc).map_err(|e| Failure::work(anyhow!("{e}")))?;
    std::fs::write(&out, text).map_err(|e| Failure::work(anyhow!("{}: {e}", out.display())))?;
    Ok(out)
}

/// Start the launcher in its own process group, its output to a log, and wait until every
/// vehicle serves.
fn start_detached(mut cmd: Command, fleet: &Path, mock_args: &[String]) -> Outcome {
    let (pid_file, log_file) = state_files(fleet)?;
    if let Ok(pids) = std::fs::read_to_string(&pid_file)
        && let Some(pid) = pids.split_whitespace().find(|p| alive(p))
    {
        return Err(Failure::input(anyhow!(
            "{}: its vehicles are already up (pid {pid}); stop them with `sortie sitl down --fleet {}`",
            fleet.display(),
            fleet.display()
        )));
    }
    let ready = pid_file.with_extension("ready.json");
    let _ = std::fs::remove_file(&ready);
    let log = std::fs::File::create(&log_file)
        .map_err(|e| Failure::work(anyhow!("{}: {e}", log_file.display())))?;
    let err = log
        .try_clone()
        .map_err(|e| Failure::work(anyhow!("{}: {e}", log_file.display())))?;
    cmd.arg("--ready-file").arg(&ready);
    if !mock_args.is_empty() {
        cmd.arg("--").args(mock_args);
    }
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        cmd.process_group(0);
    }
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err)
        .spawn()
        .map_err(|e| Failure::work(anyhow!("fleet_up.py: {e}")))?;
    let t0 = Instant::now();
    while !ready.exists() {
        if let Ok(Some(status)) = child.try_wait() {
            let log = std::fs::read_to_string(&log_file).unwrap_or_default();
            return Err(Failure::work(anyhow!(
                "the simulated vehicles did not start ({status}):\n{log}"
            )));
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            return Err(Failure::work(anyhow!(
                "the simulated vehicles were not all serving within 60 s (log: {})",
                log_file.display()
            )));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let vehicles: Vec<serde_json::Value> = std::fs::read_to_string(&ready)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    // The launcher first, then each mock: the mocks run in sessions of their own, so a
    // launcher killed outright leaves them serving, and `sitl down` stops them by these.
    let pids: Vec<String> = std::iter::once(child.id().to_string())
        .chain(
            vehicles
                .iter()
                .filter_map(|v| v["pid"].as_u64())
                .map(|p| p.to_string()),
        )
        .collect();
    std::fs::write(&pid_file, pids.join("\n") + "\n")
        .map_err(|e| Failure::work(anyhow!("{}: {e}", pid_file.display())))?;
    let _ = std::fs::remove_file(&ready);
    for v in &vehicles {
        println!(
            "{}: sysid {}, {} on {}",
            v["id"].as_str().unwrap_or("?"),
            v["sysid"],
            v["autopilot"].as_str().unwrap_or("ardupilot"),
            v["connect"].as_str().unwrap_or("?")
        );
    }
    println!(
        "sitl: {} simulated vehicles ready (log {}); stop them with `sortie sitl down --fleet {}`",
        vehicles.len(),
        log_file.display(),
        fleet.display()
    );
    Ok(())
}

/// Whether the process `pid` (or, as `-PGID`, any process of that group) is still there.
fn alive(pid: &str) -> bool {
    if pid.is_empty() {
        return false;
    }
    Command::new("kill")
        .args(["-0", "--", pid])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Whether `pid` is still one of our simulated vehicles, not a process that took its number
/// since (Linux tells by its command line; elsewhere every live pid is taken for one).
#[cfg(target_os = "linux")]
fn is_mock(pid: &str) -> bool {
    std::fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|cmd| {
        let cmd = String::from_utf8_lossy(&cmd);
        cmd.contains("mock_autopilot.py") || cmd.contains("mavsdk_vehicle.py")
    })
}

#[cfg(not(target_os = "linux"))]
fn is_mock(pid: &str) -> bool {
    alive(pid)
}

fn wait_gone(pid: &str, at_most: Duration) {
    let t0 = Instant::now();
    while alive(pid) && t0.elapsed() < at_most {
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn down(fleet: &Path) -> Outcome {
    let (pid_file, log_file) = state_files(fleet)?;
    let Ok(pid) = std::fs::read_to_string(&pid_file) else {
        return Err(Failure::input(anyhow!(
            "{}: no vehicles of this fleet were started with `sitl up --detach`",
            fleet.display()
        )));
    };
    let mut pids = pid.split_whitespace().map(str::to_owned);
    let launcher = pids.next().unwrap_or_default();
    let mocks: Vec<String> = pids.filter(|p| is_mock(p)).collect();
    if alive(&launcher) {
        // The launcher stops its mocks on SIGTERM.
        let _ = Command::new("kill").args(["-TERM", &launcher]).status();
        wait_gone(&launcher, Duration::from_secs(10));
        if alive(&launcher) {
            let _ = Command::new("kill")
                .args(["-KILL", "--", &format!("-{launcher}")])
                .status();
        }
    }
    // A launcher killed outright (or one that ended first) leaves its mocks serving on the
    // fleet's ports: each runs in a session of its own.
    for m in mocks.iter().filter(|m| alive(m)) {
        let _ = Command::new("kill").args(["-TERM", m]).status();
        wait_gone(m, Duration::from_secs(5));
        if alive(m) {
            let _ = Command::new("kill").args(["-KILL", m]).status();
            wait_gone(m, Duration::from_secs(5));
        }
    }
    if let Some(m) = mocks.iter().find(|m| alive(m)) {
        return Err(Failure::work(anyhow!(
            "{}: simulated vehicle process {m} would not stop",
            fleet.display()
        )));
    }
    let _ = std::fs::remove_file(&pid_file);
    let _ = std::fs::remove_file(&log_file);
    println!("sitl: the vehicles of {} are stopped", fleet.display());
    Ok(())
}

/// Become the launcher (Unix), so signals meant for `sortie sitl up` reach it and its mocks.
#[cfg(unix)]
fn run_launcher(mut cmd: Command, script: &std::path::Path) -> Outcome {
    use std::os::unix::process::CommandExt;
    let e = cmd.exec();
    Err(Failure::work(anyhow!("{}: {e}", script.display())))
}

#[cfg(not(unix))]
fn run_launcher(mut cmd: Command, script: &std::path::Path) -> Outcome {
    let status = cmd
        .status()
        .map_err(|e| Failure::work(anyhow!("{}: {e}", script.display())))?;
    if status.success() {
        Ok(())
    } else {
        Err(Failure::work(anyhow!(
            "{} ended with {status}",
            script.display()
        )))
    }
}
