//! The `(beta, Gs)` stability map of the paper's Fig. 7 as a resumable, parallel,
//! shardable sweep (`cardiomech sweep`; `docs/sweep.md`).
//!
//! A [`SweepPlan`] is a base [`Config`](crate::study::Config) and one or two swept keys ([`SweepAxis`]: the
//! paper's `beta` and `Gs`, or any numbers of the configuration); its points are
//! sorted by the first key, then the second. [`Sweep::run`] computes the points of one [`Shard`] that a
//! sweep directory does not hold yet, every one from the same initial condition
//! ([`load_or_run_init`], once), `jobs` at a time, each in its own rayon pool of
//! `max(1, threads / jobs)` threads. Every finished point is one file
//! `points/beta<B>_gs<G>.json` (named by the swept keys, [`PointRecord`]: the [`RunSummary`], the point's full
//! configuration, the crate version), written atomically, so a sweep killed at any
//! moment loses only the points in flight. A rerun skips the finished points whose
//! configuration equals the current one and recomputes the others (a corrupt or stale
//! record is reported through [`SweepEvent::Recompute`]). [`merge`] joins the
//! directories of several shards. Every directory gets `sweep.csv` and the figures of
//! [`report`] from the records it holds.
//!
//! Results do not depend on `jobs` or `threads`: each point is a deterministic
//! computation whose result is independent of its pool's size.

mod axis;
mod plan;
mod range;
pub mod report;
pub mod store;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

pub use axis::{SweepAxis, SweepKey};
pub use plan::{Point, SweepPlan};
pub use range::{ParamRange, Shard, MAX_RANGE_LEN};
pub use store::{PointRecord, PointState};

use crate::coupled::{Observer, Sample};
use crate::electrics::tissue::TissueState;
use crate::error::{Error, Result};
use crate::host;
use crate::io::FolderLock;
use crate::study::{
    load_or_run_init, simulate_observed, RunSummary, SimulateOptions, RUN_BYTES_PER_NODE,
};

/// The initial conditions of a sweep's points by their pre-run ([`Config::init_key`](crate::study::Config::init_key)).
type Inits = std::collections::BTreeMap<String, TissueState>;

/// How [`Sweep::run`] works.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SweepOptions {
    /// Which part of the plan to compute.
    pub shard: Shard,
    /// Points computed at the same time.
    pub jobs: usize,
    /// The thread budget: each point runs on `max(1, threads / min(jobs, points to
    /// compute))` threads.
    pub threads: usize,
    /// Also write each point's pictures, probes, measurements (tips, ECG, activation
    /// maps, as `run` writes them) and VTK file into `cases/<name>/`; without it the
    /// ECG, which no record holds, is not computed.
    pub pictures: bool,
    /// Stop after computing this many points (the rest stays for a rerun).
    pub max_points: Option<usize>,
}

impl Default for SweepOptions {
    /// The whole plan, one job per core, no pictures, no limit.
    fn default() -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self {
            shard: Shard::ALL,
            jobs: cores,
            threads: cores,
            pictures: false,
            max_points: None,
        }
    }
}

/// Why a point is computed again.
#[derive(Clone, Debug, PartialEq)]
pub enum RecomputeReason {
    /// Its record was computed with another configuration.
    Stale,
    /// Its record cannot be read (the reason).
    Corrupt(String),
}

/// What [`Sweep::run`] reports while it works (from any worker thread).
#[derive(Debug)]
pub enum SweepEvent<'a> {
    /// The work is planned: `to_compute` points of `intervals_per_point` mechanics
    /// intervals each, `finished` points reused, `remaining` left for a rerun by
    /// [`SweepOptions::max_points`].
    Planned {
        /// Points to compute now.
        to_compute: usize,
        /// Points already finished.
        finished: usize,
        /// Points of the shard left out by the point limit.
        remaining: usize,
        /// Mechanics intervals of each point.
        intervals_per_point: u64,
    },
    /// A record is not reused.
    Recompute {
        /// The point.
        point: Point,
        /// Why.
        reason: RecomputeReason,
    },
    /// `intervals` more mechanics intervals are done (summed over the workers).
    Progress {
        /// Intervals completed since the last event of this point.
        intervals: u64,
    },
    /// A point is finished and stored.
    Finished {
        /// The point.
        point: Point,
        /// Its summary.
        summary: &'a RunSummary,
    },
    /// A point failed (it has no record and is retried by a rerun).
    Failed {
        /// The point.
        point: Point,
        /// The error.
        error: &'a Error,
    },
}

/// What [`Sweep::run`] did.
#[derive(Debug, Default)]
pub struct SweepReport {
    /// Points computed now.
    pub computed: usize,
    /// Points of the shard already finished.
    pub reused: usize,
    /// Points of the shard left by the point limit, or by a stop
    /// ([`Sweep::run_stoppable`]).
    pub remaining: usize,
    /// Points whose computation failed, with the error.
    pub failed: Vec<(Point, Error)>,
    /// Sum over the computed points of their simulation wall time (seconds).
    pub point_seconds: f64,
    /// Wall time of the run (seconds).
    pub seconds: f64,
}

/// A sweep directory and the plan it holds.
///
/// Layout: `sweep.json` (the plan), `points/<name>.json` (one record per finished
/// point), `cases/<name>/cmax.csv` (and the pictures with
/// [`SweepOptions::pictures`]), `sweep.csv` and the figures of [`report`].
#[derive(Clone, Debug)]
pub struct Sweep {
    plan: SweepPlan,
    dir: PathBuf,
}

impl Sweep {
    /// The sweep of `plan` in the directory `dir`.
    pub fn new(plan: SweepPlan, dir: impl Into<PathBuf>) -> Self {
        Self {
            plan,
            dir: dir.into(),
        }
    }

    /// The sweep stored in `dir` (its `sweep.json`).
    ///
    /// # Errors
    /// As [`store::read_plan`].
    pub fn open(dir: impl Into<PathBuf>) -> Result<Self> {
        let dir = dir.into();
        Ok(Self::new(store::read_plan(&dir)?, dir))
    }

    /// The plan.
    pub fn plan(&self) -> &SweepPlan {
        &self.plan
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The state of every point of `points` in the directory.
    ///
    /// # Errors
    /// [`Error::Io`] if a record exists but cannot be read.
    pub fn states(&self, points: &[Point]) -> Result<Vec<(Point, PointState)>> {
        points
            .iter()
            .map(|p| Ok((*p, store::point_state(&self.dir, &self.plan, p)?)))
            .collect()
    }

    /// Computes the points of `options.shard` that the directory does not hold (or
    /// holds stale or corrupt), the initial condition coming from the `init` directory
    /// ([`load_or_run_init`], only if a point is to be computed), then writes
    /// `sweep.csv` and the figures from all finished points of the plan.
    ///
    /// A failing point does not stop the others; it is reported in
    /// [`SweepReport::failed`] and left without record.
    ///
    /// # Errors
    /// Invalid options, the errors of [`load_or_run_init`], I/O errors.
    pub fn run(
        &self,
        init: &Path,
        options: &SweepOptions,
        events: &(dyn Fn(SweepEvent<'_>) + Sync),
    ) -> Result<SweepReport> {
        self.run_stoppable(init, options, events, &|| false)
    }

    /// [`Sweep::run`] that stops once `stop()` is true (asked after every mechanics
    /// interval of every point, e.g. a flag set on Ctrl-C): the points under way stop
    /// after their interval and, like the points not started, are left without record
    /// and counted in [`SweepReport::remaining`] (a rerun computes them); the outputs are
    /// written from the finished points.
    ///
    /// # Errors
    /// As [`Sweep::run`].
    pub fn run_stoppable(
        &self,
        init: &Path,
        options: &SweepOptions,
        events: &(dyn Fn(SweepEvent<'_>) + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<SweepReport> {
        let start = Instant::now();
        self.plan.config.validate()?;
        crate::study::ensure_run_fits(&self.plan.config)?;
        host::ensure_threads("jobs", options.jobs)?;
        host::ensure_threads("threads", options.threads)?;
        let jobs = options.jobs.min(self.plan.len()) as u64;
        let nodes = self.plan.config.tissue.grid.len() as u64;
        host::ensure_memory(
            "sweep: min(--jobs, points) runs of [tissue.grid] nx x ny at once",
            nodes.saturating_mul(jobs),
            RUN_BYTES_PER_NODE,
        )?;
        let _lock = FolderLock::try_acquire(&self.dir)?;
        create_dir(&self.dir.join(store::POINTS_DIR))?;
        store::write_plan(&self.dir, &self.plan)?;
        let mut todo = self.to_compute(options.shard, events)?;
        let finished = self.plan.shard_points(options.shard).len() - todo.len();
        let remaining = options
            .max_points
            .map_or(0, |max| todo.len().saturating_sub(max));
        todo.truncate(todo.len() - remaining);
        events(SweepEvent::Planned {
            to_compute: todo.len(),
            finished,
            remaining,
            intervals_per_point: self.intervals_per_point(),
        });
        let mut report = SweepReport {
            reused: finished,
            remaining,
            ..SweepReport::default()
        };
        if !todo.is_empty() {
            let inits = self.initial_conditions(&todo, init)?;
            self.compute(&todo, &inits, options, events, stop, &mut report)?;
        }
        self.write_outputs()?;
        report.seconds = start.elapsed().as_secs_f64();
        Ok(report)
    }

    /// The points of `shard` without a usable record; stale and corrupt ones reported.
    fn to_compute(
        &self,
        shard: Shard,
        events: &(dyn Fn(SweepEvent<'_>) + Sync),
    ) -> Result<Vec<Point>> {
        let mut todo = Vec::new();
        for (point, state) in self.states(&self.plan.shard_points(shard))? {
            let reason = match state {
                PointState::Finished(_) => continue,
                PointState::Missing => None,
                PointState::Stale => Some(RecomputeReason::Stale),
                PointState::Corrupt(why) => Some(RecomputeReason::Corrupt(why)),
            };
            if let Some(reason) = reason {
                events(SweepEvent::Recompute { point, reason });
            }
            todo.push(point);
        }
        Ok(todo)
    }

    fn intervals_per_point(&self) -> u64 {
        let c = &self.plan.config;
        let mechanics_dt = c.tissue.dt * c.coupling.mechanics_interval as f64;
        (c.coupling.t_end / mechanics_dt).round() as u64
    }

    /// The initial condition of every point of `todo`, cached in `dir`
    /// ([`load_or_run_init`]) and keyed by its pre-run ([`Config::init_key`](crate::study::Config::init_key)): one for
    /// the paper's map, one per value of a swept key of `[tissue]`, `[prerun]` or `[ionic]`.
    fn initial_conditions(&self, todo: &[Point], dir: &Path) -> Result<Inits> {
        let mut inits = Inits::new();
        for point in todo {
            let config = self.plan.point_config(point)?;
            if let std::collections::btree_map::Entry::Vacant(slot) = inits.entry(config.init_key())
            {
                slot.insert(load_or_run_init(&config, dir)?);
            }
        }
        Ok(inits)
    }

    /// Computes `todo` on `min(jobs, len)` workers pulling points in order.
    fn compute(
        &self,
        todo: &[Point],
        inits: &Inits,
        options: &SweepOptions,
        events: &(dyn Fn(SweepEvent<'_>) + Sync),
        stop: &(dyn Fn() -> bool + Sync),
        report: &mut SweepReport,
    ) -> Result<()> {
        let workers = options.jobs.min(todo.len());
        let threads = (options.threads / workers).max(1);
        let pools = (0..workers)
            .map(|_| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(|e| Error::Config(format!("cannot start a thread pool: {e}")))
            })
            .collect::<Result<Vec<_>>>()?;
        let next = AtomicUsize::new(0);
        let outcomes = Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for pool in &pools {
                scope.spawn(|| {
                    while let Some(point) = todo.get(next.fetch_add(1, Ordering::Relaxed)) {
                        if stop() {
                            break;
                        }
                        let outcome = pool
                            .install(|| self.compute_point(point, inits, options, events, stop));
                        match &outcome {
                            Ok(summary) => events(SweepEvent::Finished {
                                point: *point,
                                summary,
                            }),
                            Err(Error::Interrupted { .. }) => continue,
                            Err(error) => events(SweepEvent::Failed {
                                point: *point,
                                error,
                            }),
                        }
                        outcomes
                            .lock()
                            .expect("no worker panics while holding the lock")
                            .push((*point, outcome));
                    }
                });
            }
        });
        for (point, outcome) in outcomes.into_inner().expect("workers are done") {
            match outcome {
                Ok(summary) => {
                    report.computed += 1;
                    report.point_seconds += summary.seconds;
                }
                Err(error) => report.failed.push((point, error)),
            }
        }
        report.remaining += todo.len() - report.computed - report.failed.len();
        report.failed.sort_by_key(|(p, _)| (p.i, p.j));
        Ok(())
    }

    /// Simulates `point`, writes its `cmax.csv` (and pictures), then its record.
    fn compute_point(
        &self,
        point: &Point,
        inits: &Inits,
        options: &SweepOptions,
        events: &(dyn Fn(SweepEvent<'_>) + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<RunSummary> {
        let config = self.plan.point_config(point)?;
        let init = &inits[&config.init_key()];
        let mut reported = 0;
        let mut progress = |done: u64, _total: u64| {
            events(SweepEvent::Progress {
                intervals: done - reported,
            });
            reported = done;
        };
        let simulation = simulate_observed(
            &config,
            init.clone(),
            SimulateOptions {
                checkpoint: None,
                peak_frames: options.pictures,
                skip_ecg: !options.pictures,
            },
            &mut progress,
            &mut [&mut StopWhen(stop)],
        )?;
        // a run that ended early (extinct) skips the rest of its intervals
        let skipped = self.intervals_per_point().saturating_sub(reported);
        if skipped > 0 {
            events(SweepEvent::Progress { intervals: skipped });
        }
        let case = self.dir.join("cases").join(self.plan.point_name(point));
        create_dir(&case)?;
        simulation.write_cmax(&case)?;
        if options.pictures {
            simulation.write_probes(&case)?;
            simulation.write_pictures(&case)?;
            simulation.write_measurements(&case)?;
        }
        let record = PointRecord::new(&config, simulation.into_summary());
        store::write_point(&self.dir, &self.plan, point, &record)?;
        Ok(record.summary)
    }

    /// The finished records of the plan's points (any shard), in plan order.
    ///
    /// # Errors
    /// [`Error::Io`] if a record exists but cannot be read.
    pub fn finished(&self) -> Result<Vec<(Point, PointRecord)>> {
        Ok(self
            .states(&self.plan.points())?
            .into_iter()
            .filter_map(|(p, s)| match s {
                PointState::Finished(record) => Some((p, *record)),
                _ => None,
            })
            .collect())
    }

    /// Writes `sweep.csv` and the figures from the finished records.
    ///
    /// # Errors
    /// I/O or drawing errors.
    pub fn write_outputs(&self) -> Result<()> {
        let finished = self.finished()?;
        let results: Vec<(Point, &RunSummary)> =
            finished.iter().map(|(p, r)| (*p, &r.summary)).collect();
        report::write_csv(&self.dir, &self.plan, &results)?;
        report::write_figures(&self.dir, &self.plan, &results)
    }
}

/// What [`merge`] found.
#[derive(Debug)]
pub struct MergeReport {
    /// The merged sweep.
    pub sweep: Sweep,
    /// Points found finished in some directory.
    pub found: usize,
    /// Points of the plan without a usable record in any directory, with what the
    /// directories hold for them (missing, stale or corrupt: the first non-missing).
    pub missing: Vec<(Point, PointState)>,
}

/// Joins the sweep directories `dirs` (e.g. the shards of one plan) into `out`: checks
/// that their plans agree ([`SweepPlan::agrees_with`]), copies every finished record
/// into `out/points/`, and writes `out/sweep.json`, `out/sweep.csv` and the figures.
/// `out` may be one of `dirs`.
///
/// # Errors
/// [`Error::Config`] if no directory is given, the plans disagree, or `out` already
/// holds a sweep of another plan (it is left untouched); as [`store::read_plan`] for a
/// directory that is not a sweep; I/O or drawing errors.
///
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeReport> {
    let sweeps = dirs
        .iter()
        .map(|d| Sweep::open(d.clone()))
        .collect::<Result<Vec<_>>>()?;
    let first = sweeps
        .first()
        .ok_or_else(|| Error::Config("merge: no sweep directory given".into()))?;
    if let Some(other) = sweeps.iter().find(|s| !s.plan.agrees_with(&first.plan)) {
        return Err(Error::Config(format!(
            "merge: {} and {} hold different sweeps (ranges or configuration differ)",
            first.dir.display(),
            other.dir.display()
        )));
    }
    let _lock = FolderLock::try_acquire(out)?;
    // never write over the results of another plan
    if out.join(store::PLAN_FILE).exists() {
        let existing = store::read_plan(out)?;
        if !existing.agrees_with(&first.plan) {
            return Err(Error::Config(format!(
                "merge: {} holds another sweep (ranges or configuration differ); give a new or empty --out",
                out.display()
            )));
        }
    }
    let merged = Sweep::new(first.plan.clone(), out);
    create_dir(&out.join(store::POINTS_DIR))?;
    let mut found = 0;
    let mut missing = Vec::new();
    for point in merged.plan.points() {
        match best_state(&sweeps, &point)? {
            PointState::Finished(record) => {
                store::write_point(out, &merged.plan, &point, &record)?;
                found += 1;
            }
            state => missing.push((point, state)),
        }
    }
    store::write_plan(out, &merged.plan)?;
    merged.write_outputs()?;
    Ok(MergeReport {
        sweep: merged,
        found,
        missing,
    })
}

/// A finished record of `point` from the first directory that has one, otherwise the
/// first non-missing state.
fn best_state(sweeps: &[Sweep], point: &Point) -> Result<PointState> {
    let mut best = PointState::Missing;
    for sweep in sweeps {
        match store::point_state(&sweep.dir, &sweep.plan, point)? {
            finished @ PointState::Finished(_) => return Ok(finished),
            PointState::Missing => {}
            other => {
                if matches!(best, PointState::Missing) {
                    best = other;
                }
            }
        }
    }
    Ok(best)
}

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))
}

/// Stops a point's run ([`Error::Interrupted`]) once `stop()` is true.
struct StopWhen<'a>(&'a (dyn Fn() -> bool + Sync));

impl Observer for StopWhen<'_> {
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()> {
        if (self.0)() {
            return Err(Error::Interrupted {
                interval: sample.state.intervals,
                reason: "the sweep was asked to stop".into(),
            });
        }
        Ok(())
    }
}
