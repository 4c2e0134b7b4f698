//! The `sortie` command: parse the command line, run the library, map failures to exit codes.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
