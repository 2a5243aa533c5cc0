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
enum Command {}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: cardiomech::Result<()> = match cli.command {};
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
