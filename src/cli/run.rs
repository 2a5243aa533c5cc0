//! `cardiomech run`: one coupled case (the paper's Figs. 1–6).

use std::path::{Path, PathBuf};

use cardiomech::error::Short;
use cardiomech::real::Precision;
use cardiomech::study::{ensure_run_fits, load_or_run_init, run_case, Origin, Restart, RunEvent};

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
    /// Float type of the electrical fields, f64 or f32 (default: the configuration's
    /// `[coupling] precision`, f64); the mechanics and the analysis stay f64.
    #[arg(long)]
    precision: Option<Precision>,
    #[command(flatten)]
    kernel: super::KernelFlag,
    /// TOML configuration (defaults: `cardiomech config --print-default`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output directory (default: out/run_beta<B>_gs<G>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Directory of the cached initial condition (made if missing; the initial conditions
    /// of other configurations are kept in DIR/by-config/<digest>/, never overwritten).
    #[arg(long, default_value = "out/init")]
    init: PathBuf,
    /// Start from the initial condition even if OUT/checkpoint.chk holds an interrupted
    /// run of the same case (by default the run resumes from it).
    #[arg(long)]
    fresh: bool,
    /// Start from the initial condition and replace whatever OUT holds, the results of
    /// another case included (without it, a folder of another case is refused).
    #[arg(long)]
    force: bool,
}

/// Runs the case and prints the classification.
pub fn run(args: Args) -> cardiomech::Result<()> {
    let mut config = super::load_config(args.config.as_deref())?;
    if let Some(beta) = args.beta {
        config.set_beta(beta)?;
    }
    if let Some(gs) = args.gs {
        config.set_gs(gs);
    }
    if let Some(t_end) = args.t_end {
        config.coupling.t_end = t_end;
    }
    if let Some(precision) = args.precision {
        config.coupling.precision = precision;
    }
    args.kernel.apply(&mut config);
    let out = args.out.unwrap_or_else(|| {
        PathBuf::from(format!(
            "out/run_beta{}_gs{}",
            Short(config.beta()),
            Short(config.gs())
        ))
    });
    ensure_run_fits(&config)?;
    let init = load_or_run_init(&config, &args.init)?;
    let bar = super::progress_bar("coupled run");
    let restart = match (args.force, args.fresh) {
        (true, _) => Restart::Replace,
        (false, true) => Restart::Fresh,
        (false, false) => Restart::Resume,
    };
    let summary = run_case(&config, init, &out, restart, &mut |event| match event {
        RunEvent::Started { checkpoint, origin } => report_origin(&bar, checkpoint, origin),
        RunEvent::Progress { done, total } => {
            bar.set_length(total);
            bar.set_position(done);
        }
    })?;
    bar.finish_and_clear();
    let ind = &summary.analysis.indicators;
    if summary.stopped_early {
        say!(
            "run: the activity died out at t = {}; stopped at t = {} ([coupling] stop_after_extinction = {})",
            ind.vanish_time.unwrap_or(f64::NAN),
            summary.intervals as f64 * config.tissue.dt * config.coupling.mechanics_interval as f64,
            config.coupling.stop_after_extinction
        )?;
    }
    say!(
        "run: beta = {}, Gs = {}: {} (cycles {}, mean period {}, trend {}, max|J-1| {:.4}, mean|J-1| {:.4}, {:.1} s) -> {}",
        Short(summary.beta),
        Short(summary.gs),
        ind.classification.label(),
        ind.cycles,
        ind.mean_period.map_or("none".into(), |p| format!("{p:.2}")),
        ind.trend.map_or("none".into(), |p| format!("{p:.2e}")),
        summary.max_abs_j_minus_1,
        summary.mean_abs_j_minus_1,
        summary.seconds,
        out.display()
    )?;
    Ok(())
}

/// Says on stderr whether the run resumes from its checkpoint, and why not.
fn report_origin(bar: &indicatif::ProgressBar, checkpoint: &Path, origin: &Origin) {
    let message = match origin {
        Origin::Initial => return,
        Origin::Resumed { intervals, t } => format!(
            "resuming from {} at t = {t:.2} ({intervals} mechanics intervals done)",
            checkpoint.display()
        ),
        Origin::Discarded(reason) => format!(
            "not resuming from {}: {reason}; starting over",
            checkpoint.display()
        ),
    };
    bar.suspend(|| note!("{message}"));
}
