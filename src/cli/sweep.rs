//! `cardiomech sweep`: the `(beta, Gs)` stability map (Fig. 7), resumable and shardable;
//! `cardiomech sweep merge`: joins shard outputs. See `docs/sweep.md`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use cardiomech::real::Precision;
use cardiomech::sweep::{
    self, report, ParamRange, RecomputeReason, Shard, Sweep, SweepAxis, SweepEvent, SweepOptions,
    SweepPlan, SweepReport,
};
use cardiomech::Error;

/// Arguments of `cardiomech sweep`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(clap::Subcommand)]
enum Command {
    /// Join the output directories of shards (or any sweeps of the same plan).
    Merge(MergeArgs),
}

/// Arguments of a sweep run.
#[derive(clap::Args)]
struct RunArgs {
    /// Values of beta, inclusive `start:stop:step` or one value.
    #[arg(long, default_value = "0.05:0.45:0.05")]
    beta: ParamRange,
    /// Values of Gs, inclusive `start:stop:step` or one value.
    #[arg(long, default_value = "0:0.5:0.05")]
    gs: ParamRange,
    /// Sweep any one or two numeric configuration keys instead of beta and Gs:
    /// `KEY=start:stop:step` (e.g. `--over ionic.eps=0.001:0.003:0.001 --over
    /// sac.gs=0:0.3:0.1`; `beta` and `gs` name the paper's two; the keys are those of
    /// `cardiomech config --print-default`); sweep.csv starts with the keys' columns.
    #[arg(long, value_name = "KEY=RANGE", conflicts_with_all = ["beta", "gs"])]
    over: Vec<SweepAxis>,
    /// Length of each coupled run (default: the configuration's, 600).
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
    /// Output directory.
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    /// Points computed at the same time (default: the number of cores); each point
    /// gets max(1, cores / jobs) threads.
    #[arg(long)]
    jobs: Option<usize>,
    /// Compute only shard K of N (1 <= K <= N): points n with n mod N = K - 1.
    #[arg(long, default_value = "1/1")]
    shard: Shard,
    /// Directory of the cached initial condition (made if missing; the initial conditions
    /// of other configurations are kept in DIR/by-config/<digest>/, never overwritten).
    #[arg(long, default_value = "out/init")]
    init: PathBuf,
    /// Also write each point's pictures, probes, tips, ECG and VTK file into cases/<point>/ (without it the ECG is not computed).
    #[arg(long)]
    pictures: bool,
    /// Stop after computing this many points (a rerun continues).
    #[arg(long)]
    max_points: Option<usize>,
}

/// Arguments of `cardiomech sweep merge`.
#[derive(clap::Args)]
struct MergeArgs {
    /// Sweep directories to join.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
}

/// Runs the sweep or the merge.
pub fn run(args: Args) -> cardiomech::Result<()> {
    match args.command {
        Some(Command::Merge(merge)) => run_merge(merge),
        None => run_sweep(args.run),
    }
}

fn run_sweep(args: RunArgs) -> cardiomech::Result<()> {
    let mut config = super::load_config(args.config.as_deref())?;
    if let Some(t_end) = args.t_end {
        config.coupling.t_end = t_end;
    }
    if let Some(precision) = args.precision {
        config.coupling.precision = precision;
    }
    args.kernel.apply(&mut config);
    let defaults = SweepOptions::default();
    let options = SweepOptions {
        shard: args.shard,
        jobs: args.jobs.unwrap_or(defaults.jobs),
        pictures: args.pictures,
        max_points: args.max_points,
        ..defaults
    };
    let plan = if args.over.is_empty() {
        SweepPlan::new(config, args.beta, args.gs)
    } else {
        SweepPlan::over(config, args.over)?
    };
    let sweep = Sweep::new(plan, &args.out);
    let bar = super::progress_bar("sweep");
    let finished = AtomicUsize::new(0);
    let events = |event: SweepEvent<'_>| match event {
        SweepEvent::Planned {
            to_compute,
            intervals_per_point,
            ..
        } => bar.set_length(to_compute as u64 * intervals_per_point),
        SweepEvent::Progress { intervals } => bar.inc(intervals),
        SweepEvent::Recompute { point, reason } => bar.suspend(|| {
            let why = match reason {
                RecomputeReason::Stale => "it was computed with another configuration".into(),
                RecomputeReason::Corrupt(e) => format!("its record is corrupt ({e})"),
            };
            note!(
                "sweep: recomputing {}: {why}",
                sweep.plan().point_name(&point)
            );
        }),
        SweepEvent::Finished { .. } => {
            let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
            bar.set_message(format!("sweep ({n} points done)"));
        }
        SweepEvent::Failed { point, error } => {
            bar.suspend(|| note!("sweep: {} failed: {error}", sweep.plan().point_name(&point)));
        }
    };
    let report = sweep.run(&args.init, &options, &events)?;
    bar.finish_and_clear();
    print_summary(&sweep, &options, &report)?;
    match report.failed.len() {
        0 => Ok(()),
        n => Err(Error::Config(format!(
            "{n} point(s) failed (see above); rerun to retry them"
        ))),
    }
}

fn print_summary(
    sweep: &Sweep,
    options: &SweepOptions,
    report: &SweepReport,
) -> cardiomech::Result<()> {
    let per_point = |total: f64| total / report.computed.max(1) as f64;
    say!(
        "sweep {} (shard {}): {} computed, {} reused, {} left, {} failed in {:.1} s wall \
         ({:.2} s wall per point, {:.2} s per point on its own threads, jobs {})",
        sweep.dir().display(),
        options.shard,
        report.computed,
        report.reused,
        report.remaining,
        report.failed.len(),
        report.seconds,
        per_point(report.seconds),
        per_point(report.point_seconds),
        options.jobs
    )?;
    print_table(sweep)
}

fn print_table(sweep: &Sweep) -> cardiomech::Result<()> {
    let finished = sweep.finished()?;
    let results: Vec<_> = finished.iter().map(|(p, r)| (*p, &r.summary)).collect();
    super::write_stdout(format_args!(
        "{}",
        report::classification_table(sweep.plan(), &results)
    ))?;
    Ok(())
}

fn run_merge(args: MergeArgs) -> cardiomech::Result<()> {
    let merged = sweep::merge(&args.dirs, &args.out)?;
    say!(
        "merge: {} of {} points -> {}",
        merged.found,
        merged.sweep.plan().len(),
        args.out.display()
    )?;
    for (point, state) in &merged.missing {
        note!(
            "merge: {}: {}",
            merged.sweep.plan().point_name(point),
            state.describe()
        );
    }
    print_table(&merged.sweep)
}
