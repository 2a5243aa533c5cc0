//! Running a case in its output folder ([`run_case_with`]): the restart checkpoint and
//! what becomes of it ([`Restart`], [`Origin`]), the events of a run ([`RunEvent`]), and
//! the refusal to write over the results of another case.

use std::path::Path;

use crate::constitutive::StrainEnergy;
use crate::coupled::{CoupledStepper, Observer};
use crate::electrics::tissue::TissueState;
use crate::error::{Error, Result};
use crate::io::{Checkpoint, FolderLock};
use crate::ionic::IonicModel;
use crate::kinematics::ActivationLaw;
use crate::real::Real;

use super::outputs::{create_dir, VtkSeries};
use super::{Case, CaseSettings, Config, RunSummary, Simulation};

/// Name of the restart checkpoint of a run in its output directory.
pub const RUN_CHECKPOINT: &str = "checkpoint.chk";

/// How [`run_case_with`] treats a checkpoint left in its output directory by an
/// earlier, interrupted run of the same case.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Restart {
    /// Continue from `checkpoint.chk` if it was written for the same configuration and
    /// initial condition and reads back intact; otherwise start over.
    #[default]
    Resume,
    /// Start from the initial condition even if `checkpoint.chk` holds an interrupted
    /// run of the same case.
    Fresh,
    /// Start from the initial condition and replace whatever the folder holds, the
    /// results of another case included (which the other two refuse to overwrite).
    Replace,
}

/// Where [`run_case_with`] started from.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// From the initial condition: no checkpoint.
    Initial,
    /// From the checkpoint, at time `t` after `intervals` mechanics intervals.
    Resumed {
        /// Mechanics intervals already done.
        intervals: u64,
        /// Time of the checkpoint.
        t: f64,
    },
    /// From the initial condition: a checkpoint was there but not used, for the reason
    /// given (another configuration or initial condition, a corrupt file, or
    /// [`Restart::Fresh`]).
    Discarded(String),
}

/// What [`run_case_with`] reports while it runs.
#[derive(Clone, Copy, Debug)]
pub enum RunEvent<'a> {
    /// Before the first interval: where the run starts from.
    Started {
        /// The restart checkpoint.
        checkpoint: &'a Path,
        /// Whether it was used.
        origin: &'a Origin,
    },
    /// After each mechanics interval.
    Progress {
        /// Intervals done.
        done: u64,
        /// Intervals of the whole run.
        total: u64,
    },
}

/// Runs one coupled case of the stepper that `build` makes, from `init` (its time is
/// reset to 0), and writes into `out`: `cmax.csv`, `summary.json`, `probes.csv`,
/// `cmax.png`, `v_peak_*.png`, `v_end.png`, `w_end.png` (the first ionic state),
/// `deformed_grid.png`, `fields_end.vts`, and every `[output] checkpoint_every`
/// intervals the restart checkpoint `checkpoint.chk` ([`RUN_CHECKPOINT`]).
///
/// With [`Restart::Resume`] a checkpoint of the same case (same
/// [`CaseSettings::identity`], initial condition and ionic model) is continued from,
/// and the outputs are bitwise those of an uninterrupted run (wall times aside): the
/// checkpoint holds the coupled state and everything recorded so far (the `Cmax`
/// series, the probe rows, the `|J - 1|` and Newton statistics, the maps at the `Cmax`
/// peaks, the time spent). `build` is called once, or twice when a checkpoint is found
/// unusable. `events` first gets [`RunEvent::Started`], then a [`RunEvent::Progress`]
/// per interval.
///
/// # Errors
/// Invalid settings; errors of `build`; numerical errors of the coupled stepper
/// (blow-up, non-convergence, inverted elements); I/O errors.
pub fn run_case_with<T, M, E, A>(
    build: &mut dyn FnMut() -> Result<CoupledStepper<M, E, A, T>>,
    settings: &CaseSettings,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
) -> Result<RunSummary>
where
    T: Real,
    M: IonicModel<T>,
    E: StrainEnergy,
    A: ActivationLaw,
{
    run_case_observed_with(build, settings, init, out, restart, events, &mut [])
        .map(Simulation::into_summary)
}

/// [`run_case_with`], with the caller's `observers`
/// called after every interval as in [`Case::run_observed`] (an observer's error stops
/// the run, leaving the last periodic checkpoint in `out`); returns the finished
/// simulation, its outputs written.
///
/// # Errors
/// As [`run_case_with`], and the observers' errors.
pub fn run_case_observed_with<T, M, E, A>(
    build: &mut dyn FnMut() -> Result<CoupledStepper<M, E, A, T>>,
    settings: &CaseSettings,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
    observers: &mut [&mut dyn Observer],
) -> Result<Simulation>
where
    T: Real,
    M: IonicModel<T>,
    E: StrainEnergy,
    A: ActivationLaw,
{
    let _lock = FolderLock::try_acquire(out)?;
    run_case_locked(build, settings, init, out, restart, events, observers)
}

/// [`run_case_observed_with`] for a caller that holds the lock of `out`.
pub(super) fn run_case_locked<T, M, E, A>(
    build: &mut dyn FnMut() -> Result<CoupledStepper<M, E, A, T>>,
    settings: &CaseSettings,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
    observers: &mut [&mut dyn Observer],
) -> Result<Simulation>
where
    T: Real,
    M: IonicModel<T>,
    E: StrainEnergy,
    A: ActivationLaw,
{
    create_dir(out)?;
    let checkpoint = out.join(RUN_CHECKPOINT);
    if restart != Restart::Replace {
        ensure_not_another_case(&checkpoint, &settings.identity)?;
    }
    let mut fresh = |init| Case::new(build()?, init, settings.clone(), true);
    let (case, origin) = match (restart, checkpoint.exists()) {
        (_, false) => (fresh(init)?, Origin::Initial),
        (Restart::Fresh, true) => (
            fresh(init)?,
            Origin::Discarded("a fresh start was asked for".into()),
        ),
        (Restart::Replace, true) => (
            fresh(init)?,
            Origin::Discarded("replacing the folder's results was asked for".into()),
        ),
        (Restart::Resume, true) => {
            let mut case = fresh(init.clone())?;
            match case.resume(&checkpoint) {
                Ok(()) => {
                    let origin = Origin::Resumed {
                        intervals: case.state().intervals,
                        t: case.state().tissue.t(),
                    };
                    (case, origin)
                }
                Err(reason) => (fresh(init)?, Origin::Discarded(reason)),
            }
        }
    };
    events(RunEvent::Started {
        checkpoint: &checkpoint,
        origin: &origin,
    });
    let progress = &mut |done, total| events(RunEvent::Progress { done, total });
    let mut series = VtkSeries::new(
        out,
        settings.output.vtk_every,
        case.stepper().stepping().mechanics_dt(),
        case.stepper().ionic().state_names(),
        case.stepper().grid(),
        case.stepper().mechanics_grid(),
    )?;
    let mut all: Vec<&mut dyn Observer> = Vec::new();
    if let Some(series) = series.as_mut() {
        all.push(series);
    }
    for observer in observers.iter_mut() {
        all.push(&mut **observer);
    }
    let mut simulation = case.run_observed(Some(&checkpoint), progress, &mut all)?;
    simulation.write_all(out)?;
    Ok(simulation)
}

/// Refuses to run over the results of another case: a readable `checkpoint` written
/// for a case of another identity. (An unreadable one is not evidence of anything and
/// is discarded as before.)
///
/// # Errors
/// [`Error::Config`] naming the folder and the way out.
fn ensure_not_another_case(checkpoint: &Path, identity: &str) -> Result<()> {
    match checkpoint.exists().then(|| Checkpoint::read(checkpoint)) {
        Some(Ok(chk)) if !same_identity(&chk.meta.config, identity) => {
            Err(another_case(checkpoint))
        }
        _ => Ok(()),
    }
}

/// Whether two identities ([`CaseSettings::identity`]) are one case's: the same text,
/// or two configurations that read as the same ([`Config::from_toml_str`]), so that a
/// checkpoint written in an older layout of the configuration (`[electrics]`) resumes.
pub(super) fn same_identity(a: &str, b: &str) -> bool {
    a == b
        || matches!(
            (Config::from_toml_str(a), Config::from_toml_str(b)),
            (Ok(x), Ok(y)) if x == y
        )
}

/// The error of a run whose folder holds the results of another case (`evidence`: the
/// file that says so).
pub(super) fn another_case(evidence: &Path) -> Error {
    let dir = evidence.parent().unwrap_or(evidence);
    Error::Config(format!(
        "{} holds the results of another case ({} differs from this run's configuration); give another --out, or --force to replace them",
        dir.display(),
        evidence.file_name().map_or("a file".into(), |n| n.to_string_lossy()),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ionic::Kernel;

    /// The identity of the run β = Gs = 0.15 that the version before the split of
    /// `[electrics]` wrote in its checkpoint (on a CPU whose `auto` kernel is `divide`).
    const BEFORE_THE_SPLIT: &str =
        include_str!("../../tests/data/electrics_layout/run_identity.toml");

    #[test]
    fn a_checkpoint_of_the_electrics_layout_is_of_the_same_case() {
        let mut config = Config::default();
        config.tissue.kernel = Kernel::Divide;
        let identity = CaseSettings::from_config(&config).identity;
        assert_ne!(identity, BEFORE_THE_SPLIT);
        assert!(same_identity(BEFORE_THE_SPLIT, &identity));
        config.set_gs(0.2);
        let other = CaseSettings::from_config(&config).identity;
        assert!(!same_identity(BEFORE_THE_SPLIT, &other));
        // identities that are not configurations compare as text
        assert!(same_identity("my case", "my case"));
        assert!(!same_identity("my case", "my case 2"));
    }
}
