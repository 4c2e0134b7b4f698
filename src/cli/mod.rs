//! The command line: one file per subcommand. Exit codes: 0 success, 1 the work failed
//! (an infeasible plan, a failed upload), 2 bad input or usage.

mod airframe_args;
mod bench;
mod check;
mod clear;
mod download;
mod export;
mod fleet_view;
mod fly;
mod link_args;
mod plan;
mod scenario;
mod sitl;
mod tsp;
mod tui;
mod upload;
mod utc;
mod validate;
mod watch;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Plan cooperative missions for fleets of fixed-wing UAVs and fly them onto autopilots.
#[derive(Parser)]
#[command(name = "sortie", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Check(check::Args),
    /// Upload each vehicle's mission (DIR/<id>.waypoints) to the fleet, all at once.
    Upload(upload::Args),
    /// Read a vehicle's mission into a .waypoints file.
    Download(download::Args),
    /// Start every vehicle at its planned take-off time and watch the fleet against the plan.
    Fly(fly::Args),
    /// Watch the fleet against the plan: items, timeline, relay range, links.
    Watch(watch::Args),
    /// Erase a vehicle's mission.
    Clear(clear::Args),
    /// Mock autopilots for trying the flow on one machine.
    Sitl(sitl::Args),
    Plan(plan::Args),
    Scenario(scenario::Args),
    Tsp(tsp::Args),
    /// Benchmarks that print tables.
    Bench(bench::Args),
    /// Rebuild the flight files (.plan, .waypoints, GeoJSON, SVG) of a saved plan.
    Export(export::Args),
    /// Check missions against endurance and turn radius before takeoff.
    Validate(validate::Args),
}

/// A failure, the exit code it deserves and, where one helps, what to do about it.
pub struct Failure {
    code: u8,
    error: anyhow::Error,
    hint: Option<String>,
}

impl Failure {
    /// The user's input is wrong (exit 2).
    pub fn input(error: impl Into<anyhow::Error>) -> Self {
        Failure {
            code: 2,
            error: error.into(),
            hint: None,
        }
    }

    /// The input was fine but the work could not be done (exit 1).
    pub fn work(error: impl Into<anyhow::Error>) -> Self {
        Failure {
            code: 1,
            error: error.into(),
            hint: None,
        }
    }

    /// What the user can do about it, printed on a line of its own.
    pub fn hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }
}

/// The error and its causes as one line. A cause whose words the message already holds (an
/// error that prints its source, as most of ours do) is not said twice.
fn chain_text(error: &anyhow::Error) -> String {
    let mut text = error.to_string();
    for cause in error.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    text
}

/// Whether the command line asks for JSON (before any `--`): then errors are JSON too.
fn wants_json() -> bool {
    std::env::args_os()
        .skip(1)
        .take_while(|a| a != "--")
        .any(|a| a == "--json")
}

/// Say what failed: `error: ...` and `hint: ...` on stderr, or with `--json` one JSON object
/// `{"error": ..., "hint": ..., "exit_code": ...}` on stdout, where the summary would be.
fn report(code: u8, message: &str, hint: Option<&str>) -> ExitCode {
    if wants_json() {
        println!(
            "{}",
            serde_json::json!({ "error": message, "hint": hint, "exit_code": code })
        );
    } else {
        eprintln!("error: {message}");
        if let Some(h) = hint {
            eprintln!("hint: {h}");
        }
    }
    ExitCode::from(code)
}

pub type Outcome = Result<(), Failure>;

/// Parse the command line. A flag that takes a value other than a path takes whatever follows
/// it, so that `--heartbeat-s -1`, `--reserve -inf` or `--objective --quiet` is refused by the
/// flag's own parser or range, naming the flag, rather than taken for an unknown flag `-1` or
/// `-i`; a path flag keeps clap's reading (`--out --quiet` is a forgotten directory), and
/// negative numbers are values there too (no sortie flag has a short name that is a digit).
fn parse() -> Result<Cli, clap::Error> {
    use clap::FromArgMatches;
    let matches = command().try_get_matches()?;
    Cli::from_arg_matches(&matches)
}

/// The command tree as [`parse`] reads it.
fn command() -> clap::Command {
    use clap::CommandFactory;
    use std::any::TypeId;
    fn takes_any(a: &clap::Arg) -> bool {
        a.get_long().is_some()
            && a.get_action().takes_values()
            && a.get_value_parser().type_id() != TypeId::of::<std::path::PathBuf>()
    }
    fn negatives(c: clap::Command) -> clap::Command {
        c.allow_negative_numbers(true)
            .mut_args(|a| {
                if takes_any(&a) {
                    a.allow_hyphen_values(true)
                } else {
                    a
                }
            })
            .mut_subcommands(negatives)
    }
    negatives(Cli::command())
}

/// clap says only "invalid UTF-8 was detected in one or more arguments": which argument, and
/// where in it. Arguments whose flag takes a path accept any bytes, so the one refused is the
/// first that is not UTF-8.
fn not_utf8_argument() -> Option<String> {
    let args: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    let (i, arg) = args
        .iter()
        .enumerate()
        .find(|(_, a)| a.to_str().is_none())?;
    let bytes = arg.as_encoded_bytes();
    let bad = std::str::from_utf8(bytes).err()?.valid_up_to();
    let (whose, value) = match bytes.iter().position(|&b| b == b'=') {
        Some(eq) if bytes.starts_with(b"--") && eq < bad => (
            String::from_utf8_lossy(&bytes[..eq]).into_owned(),
            &bytes[eq + 1..],
        ),
        _ => match i.checked_sub(1).and_then(|p| args[p].to_str()) {
            Some(flag) if flag.starts_with("--") && !flag.contains('=') => (flag.to_owned(), bytes),
            _ => (format!("argument {}", i + 1), bytes),
        },
    };
    let at = bad - (bytes.len() - value.len());
    let shown: String = String::from_utf8_lossy(value)
        .escape_debug()
        .take(60)
        .collect();
    Some(format!(
        "{whose}: `{shown}` is not UTF-8 (byte {at} of the value is {:#04x}); give it as UTF-8 text",
        bytes[bad]
    ))
}

pub fn main() -> ExitCode {
    let cli = match parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(), // --help, --version
        Err(e) if e.kind() == clap::error::ErrorKind::InvalidUtf8 => {
            let what =
                not_utf8_argument().unwrap_or_else(|| "an argument is not UTF-8 text".to_owned());
            return report(2, &what, Some("see `sortie <command> --help`"));
        }
        Err(e) if wants_json() => {
            // clap's text is "error: WHAT\n\nUsage...\n\nFor more information, try '--help'.".
            let text = e.render().to_string();
            let what: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            let what = what.join(" ");
            let what = what.strip_prefix("error: ").unwrap_or(&what);
            return report(2, what, Some("see `sortie <command> --help`"));
        }
        Err(e) => e.exit(),
    };
    let outcome = match cli.command {
        Command::Check(args) => check::run(args),
        Command::Upload(args) => upload::run(args),
        Command::Download(args) => download::run(args),
        Command::Clear(args) => clear::run(args),
        Command::Fly(args) => fly::run(args),
        Command::Watch(args) => watch::run(args),
        Command::Sitl(args) => sitl::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Scenario(args) => scenario::run(args),
        Command::Tsp(args) => tsp::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Export(args) => export::run(args),
        Command::Validate(args) => validate::run(args),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => report(
            failure.code,
            &chain_text(&failure.error),
            failure.hint.as_deref(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::CommandFactory;

    /// Every argument of every subcommand, as `sortie a b --flag`, that has no help text.
    fn undocumented(cmd: &clap::Command, path: &str, out: &mut Vec<String>) {
        for arg in cmd.get_arguments() {
            let builtin = matches!(arg.get_id().as_str(), "help" | "version");
            if !builtin && arg.get_help().is_none() && arg.get_long_help().is_none() {
                let name = arg
                    .get_long()
                    .map(|l| format!("--{l}"))
                    .unwrap_or_else(|| arg.get_id().as_str().to_uppercase());
                out.push(format!("{path} {name}"));
            }
        }
        for sub in cmd.get_subcommands() {
            if sub.get_about().is_none() && sub.get_long_about().is_none() {
                out.push(format!("{path} {} (the command itself)", sub.get_name()));
            }
            undocumented(sub, &format!("{path} {}", sub.get_name()), out);
        }
    }

    #[test]
    fn every_argument_of_every_subcommand_has_help() {
        let cmd = Cli::command();
        let mut missing = Vec::new();
        undocumented(&cmd, "sortie", &mut missing);
        assert!(
            missing.is_empty(),
            "arguments without help text:\n  {}",
            missing.join("\n  ")
        );
    }

    #[test]
    fn a_cause_the_message_already_says_is_not_said_twice() {
        #[derive(Debug, thiserror::Error)]
        #[error("out/paper: {0}")]
        struct Prints(#[source] std::io::Error);
        let io = || std::io::Error::new(std::io::ErrorKind::IsADirectory, "Is a directory");
        let e = anyhow::Error::new(Prints(io()));
        assert_eq!(super::chain_text(&e), "out/paper: Is a directory");
        let e = anyhow::Error::new(io()).context("reading out/paper");
        assert_eq!(super::chain_text(&e), "reading out/paper: Is a directory");
    }

    #[test]
    fn the_command_tree_is_consistent() {
        Cli::command().debug_assert();
        super::command().debug_assert();
    }
}
