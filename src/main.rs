//! The `cardiomech` command-line program.

use clap::{Parser, Subcommand};

mod cli;

/// Cardiac electromechanics: spiral waves on a contractile tissue.
#[derive(Parser)]
#[command(name = "cardiomech", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Quasi-static deformation of the tissue for one potential map.
    Mech(cli::mech::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: cardiomech::Result<()> = match cli.command {
        Command::Mech(args) => cli::mech::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
