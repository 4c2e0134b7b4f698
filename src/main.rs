//! The `sortie` command: parse the command line, run the library, map failures to exit codes.
//! Diagnostics (the link's per-message traces, for one) go to stderr when `SORTIE_LOG` asks for
//! them, e.g. `SORTIE_LOG=sortie::link=trace`.

mod cli;

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_env("SORTIE_LOG"))
        .with_writer(std::io::stderr)
        .without_time()
        .init();
    cli::main()
}
