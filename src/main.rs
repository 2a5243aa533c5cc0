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
    /// Integrate a single Aliev-Panfilov cell (optionally stretched) and write its trace.
    Cell(cli::cell::Args),
    /// Time a rigid-tissue run from given NPY fields and write the final fields.
    Rigid(cli::rigid::Args),
    /// Quasi-static deformation of the tissue for one potential map.
    Mech(cli::mech::Args),
    /// Correlation analysis and classification of a stack of potential maps (NPY).
    Analyze(cli::analyze::Args),
    /// Rigid pre-run to T = 600: the spiral pair shared by every coupled run.
    Init(cli::init::Args),
    /// One coupled electromechanical run with its correlation analysis.
    Run(cli::run::Args),
    /// The (beta, Gs) stability map (Fig. 7): resumable, parallel, shardable; `sweep merge`
    /// joins shards.
    Sweep(cli::sweep::Args),
    /// Print the complete default configuration.
    Config(cli::config::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: cardiomech::Result<()> = match cli.command {
        Command::Cell(args) => cli::cell::run(args),
        Command::Rigid(args) => cli::rigid::run(args),
        Command::Mech(args) => cli::mech::run(args),
        Command::Analyze(args) => cli::analyze::run(args),
        Command::Init(args) => cli::init::run(args),
        Command::Run(args) => cli::run::run(args),
        Command::Sweep(args) => cli::sweep::run(args),
        Command::Config(args) => cli::config::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
