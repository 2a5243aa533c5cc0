//! `cardiomech run`: one coupled case (the paper's Figs. 1–6).

use std::path::PathBuf;

use cardiomech::study::{load_or_run_init, run_case};

/// Arguments of `cardiomech run`.
#[derive(clap::Args)]
pub struct Args {
    /// Contraction ratio beta (default: the configuration's, 0.15).
    #[arg(long)]
    beta: Option<f64>,
    /// SAC conductance Gs (default: the configuration's, 0.15).
    #[arg(long)]
    gs: Option<f64>,
    /// Length of the coupled run (default: the configuration's, 600).
    #[arg(long)]
    t_end: Option<f64>,
    /// TOML configuration (defaults: `cardiomech config --print-default`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output directory (default: out/run_beta<B>_gs<G>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Directory of the cached initial condition (made by `init` if missing or stale).
    #[arg(long, default_value = "out/init")]
    init: PathBuf,
}

/// Runs the case and prints the classification.
pub fn run(args: Args) -> cardiomech::Result<()> {
    let mut config = super::load_config(args.config.as_deref())?;
    if let Some(beta) = args.beta {
        config.coupling.beta = beta;
    }
    if let Some(gs) = args.gs {
        config.coupling.gs = gs;
    }
    if let Some(t_end) = args.t_end {
        config.coupling.t_end = t_end;
    }
    let out = args.out.unwrap_or_else(|| {
        PathBuf::from(format!(
            "out/run_beta{}_gs{}",
            config.coupling.beta, config.coupling.gs
        ))
    });
    let init = load_or_run_init(&config, &args.init)?;
    let bar = super::progress_bar("coupled run");
    let summary = run_case(&config, init, &out, &mut |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    let ind = &summary.analysis.indicators;
    println!(
        "run: beta = {}, Gs = {}: {} (cycles {}, mean period {}, trend {}, max|J-1| {:.4}, mean|J-1| {:.4}, {:.1} s) -> {}",
        summary.beta,
        summary.gs,
        ind.classification.label(),
        ind.cycles,
        ind.mean_period.map_or("none".into(), |p| format!("{p:.2}")),
        ind.trend.map_or("none".into(), |p| format!("{p:.2e}")),
        summary.max_abs_j_minus_1,
        summary.mean_abs_j_minus_1,
        summary.seconds,
        out.display()
    );
    Ok(())
}
