//! The `cardiomech` command-line program.

use clap::{Parser, Subcommand};

#[macro_use]
mod cli;

/// Large blocks (the fields) on cache-line boundaries: the same bits, faster kernels
/// (`cardiomech::host::CacheLineAligned`).
#[global_allocator]
static ALLOCATOR: cardiomech::host::CacheLineAligned = cardiomech::host::CacheLineAligned;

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
    ///
    /// `v` is restricted to the mechanics grid by the same full weighting as in `run`
    /// (not sampled at the nodes), `gamma = law(v)` with the configuration's
    /// `[activation]` law and `--beta`, and the `[material]` and `[mechanics]` of the
    /// configuration.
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
    // Run the command on a worker of a rayon pool (sized by RAYON_NUM_THREADS or the
    // cores): every parallel loop of the steppers is then a cheap fork-join on a worker
    // instead of an injection from the outside that waits for a sleeping thread to wake.
    let result = rayon_threads().and_then(|()| match rayon::ThreadPoolBuilder::new().build() {
        Ok(pool) => pool.install(|| dispatch(cli.command)),
        Err(e) => Err(cardiomech::Error::Config(format!("thread pool: {e}"))),
    });
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            note!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Refuses a `RAYON_NUM_THREADS` beyond [`cardiomech::host::MAX_THREADS`] (rayon would
/// try to start that many threads); values rayon ignores (unset, `0`, not a number) pass.
fn rayon_threads() -> cardiomech::Result<()> {
    let n = std::env::var("RAYON_NUM_THREADS").ok();
    match n.and_then(|n| n.trim().parse::<usize>().ok()) {
        Some(n) if n > 0 => cardiomech::host::ensure_threads("RAYON_NUM_THREADS", n),
        _ => Ok(()),
    }
}

fn dispatch(command: Command) -> cardiomech::Result<()> {
    match command {
        Command::Cell(args) => cli::cell::run(args),
        Command::Rigid(args) => cli::rigid::run(args),
        Command::Mech(args) => cli::mech::run(args),
        Command::Analyze(args) => cli::analyze::run(args),
        Command::Init(args) => cli::init::run(args),
        Command::Run(args) => cli::run::run(args),
        Command::Sweep(args) => cli::sweep::run(args),
        Command::Config(args) => cli::config::run(args),
    }
}
