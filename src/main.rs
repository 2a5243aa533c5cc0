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
    /// Correlation analysis and classification of a stack of potential maps (NPY).
    Analyze(cli::analyze::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: cardiomech::Result<()> = match cli.command {
        Command::Analyze(args) => cli::analyze::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
