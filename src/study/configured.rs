//! The case of a [`Config`]: its models ([`with_stepper`]) in the precision of
//! `[coupling] precision` — by default the paper's (Aliev–Panfilov, the neo-Hookean
//! active-strain material, `gamma = -beta v`, the SAC of SPEC §3).

use std::path::Path;

use crate::constitutive::{ActiveStrain, PaperMaterial, StrainEnergy};
use crate::coupled::{CoupledStepper, Observer};
use crate::electrics::tissue::TissueState;
use crate::error::{Error, Result};
use crate::host;
use crate::io::FolderLock;
use crate::ionic::{AlievPanfilov, IonicModel};
use crate::kinematics::{ActivationLaw, LinearActivation};
use crate::real::Real;

use super::models::{
    coupled_stepper, with_stepper, ActivationChoice, IonicChoice, MaterialChoice, StepperVisitor,
};
use super::restart::{another_case, run_case_locked};
use super::{Case, CaseSettings, Config, Restart, RunEvent, RunSummary, Simulation};

/// Memory estimate of one coupled run per electrical node (bytes; mechanics, transfer,
/// analysis and the maps kept at the `Cmax` peaks included), checked like
/// [`super::INIT_BYTES_PER_NODE`]: measured 900 bytes per node at 200² (peak resident set of
/// `cardiomech run`, 42 MB), doubled.
pub const RUN_BYTES_PER_NODE: u64 = 2048;

/// Refuses a coupled run of `config` whose memory estimate ([`RUN_BYTES_PER_NODE`] per
/// electrical node) exceeds the available memory; callers check it before they compute
/// the initial condition, so that a run that cannot fit fails at once.
///
/// # Errors
/// As [`host::ensure_memory`].
pub fn ensure_run_fits(config: &Config) -> Result<()> {
    let nodes = config.tissue.grid.len() as u64;
    host::ensure_memory("run: [tissue.grid] nx x ny", nodes, RUN_BYTES_PER_NODE)?;
    let intervals = CaseSettings::from_config(config).intervals(config.mechanics_dt());
    host::ensure_memory(
        "run: the recorded mechanics intervals, [coupling] t_end / (dt x mechanics_interval)",
        intervals,
        RUN_BYTES_PER_INTERVAL,
    )
}

/// Memory estimate of the recording per mechanics interval of a run (bytes), checked
/// like [`RUN_BYTES_PER_NODE`] so that an endless `t_end` is refused instead of running
/// until memory runs out: what is kept per interval at the default outputs (the `Cmax`
/// sample, the probe and ECG rows, two tips' rows: about 250 bytes), doubled for the
/// copy a checkpoint makes and rounded up.
pub const RUN_BYTES_PER_INTERVAL: u64 = 1024;

/// The paper's coupled stepper, with the electrical fields in `T` (`f64` by default).
pub type PaperStepper<T = f64> =
    CoupledStepper<AlievPanfilov<T>, PaperMaterial, LinearActivation, T>;

/// The coupled stepper of `config` in `f64` (whatever `[coupling] precision`; see
/// [`paper_stepper_in`]) when it configures the paper's models.
///
/// # Errors
/// As [`paper_stepper_in`].
pub fn paper_stepper(config: &Config) -> Result<PaperStepper> {
    paper_stepper_in(config)
}

/// As [`paper_stepper`], with the electrical fields in `T`: Aliev–Panfilov of
/// `[ionic]` with `[tissue] kernel`, the neo-Hookean `[material]`, the linear
/// `[activation]`, the `[sac]`.
///
/// # Errors
/// [`Error::Config`] if `config` chooses other models; as [`coupled_stepper`].
pub fn paper_stepper_in<T: Real>(config: &Config) -> Result<PaperStepper<T>> {
    let (
        IonicChoice::AlievPanfilov(model),
        MaterialChoice::NeoHookeanPenalty {
            passive,
            volumetric,
        },
        ActivationChoice::Linear(law),
    ) = (&config.ionic, config.material, config.activation)
    else {
        return Err(Error::Config(format!(
            "the paper's stepper needs [ionic] aliev-panfilov, [material] neo-hookean-penalty and [activation] linear, not {}, {} and {}",
            config.ionic.name(),
            config.material.name(),
            config.activation.name()
        )));
    };
    let model = model.configured_in::<T>(config.tissue.kernel);
    coupled_stepper(config, model, ActiveStrain::new(passive, volumetric), law)
}

/// The case of `config` ([`super::run_case_with`] of its models, [`with_stepper`], and
/// [`CaseSettings::from_config`]): runs it from `init` and writes its outputs into
/// `out`, with the complete configuration as `config.toml` ([`RUN_CONFIG`]), resuming
/// from a checkpoint of the same case there unless `restart` is [`Restart::Fresh`].
///
/// # Errors
/// Invalid configuration; as [`super::run_case_with`].
pub fn run_case(
    config: &Config,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
) -> Result<RunSummary> {
    run_case_observed(config, init, out, restart, events, &mut []).map(Simulation::into_summary)
}

/// [`run_case`] with the caller's `observers` called after every interval
/// ([`super::run_case_observed_with`]); returns the finished simulation, its outputs written.
///
/// # Errors
/// As [`run_case`], and the observers' errors: the run then stops, leaving the last
/// periodic checkpoint in `out`, or, for [`crate::Error::Interrupted`], a checkpoint of
/// the interval it stopped at.
pub fn run_case_observed(
    config: &Config,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
    observers: &mut [&mut dyn Observer],
) -> Result<Simulation> {
    struct RunCase<'a, 'o> {
        settings: CaseSettings,
        init: TissueState,
        out: &'a Path,
        restart: Restart,
        events: &'a mut dyn FnMut(RunEvent<'_>),
        observers: &'a mut [&'o mut dyn Observer],
    }
    impl StepperVisitor for RunCase<'_, '_> {
        type Output = Simulation;
        fn visit<T: Real, M: IonicModel<T>, E: StrainEnergy, A: ActivationLaw>(
            self,
            build: &mut dyn FnMut() -> Result<CoupledStepper<M, E, A, T>>,
        ) -> Result<Simulation> {
            let (settings, out, restart) = (&self.settings, self.out, self.restart);
            run_case_locked(
                build,
                settings,
                self.init,
                out,
                restart,
                self.events,
                self.observers,
            )
        }
    }
    let settings = checked_settings(config)?;
    let _lock = FolderLock::try_acquire(out)?;
    // the configuration beside the results, so that the folder can be reproduced
    let text = config.resolved().to_toml_complete();
    let file = out.join(RUN_CONFIG);
    if restart != Restart::Replace && file.exists() {
        let existing = std::fs::read_to_string(&file).map_err(|e| Error::io(&file, e))?;
        // the same configuration, however written: a file of an earlier version that
        // lacks a key added since (at its default) is the same case
        let same = Config::from_toml_str(&existing).is_ok_and(|c| c.to_toml_complete() == text);
        if !same {
            return Err(another_case(&file));
        }
    }
    crate::io::write_atomic(&file, text.as_bytes())?;
    with_stepper(
        config,
        RunCase {
            settings,
            init,
            out,
            restart,
            events,
            observers,
        },
    )
}

/// The settings of the case of `config`, after checking that it is valid and fits in
/// memory ([`Config::validate`], [`ensure_run_fits`]).
fn checked_settings(config: &Config) -> Result<CaseSettings> {
    config.validate()?;
    ensure_run_fits(config)?;
    Ok(CaseSettings::from_config(config))
}

/// Name of the complete configuration [`run_case`] writes beside its results (the
/// configuration with the kernel resolved, every key written).
pub const RUN_CONFIG: &str = "config.toml";

/// What [`simulate`] keeps or writes besides the summary and the `Cmax` trace.
#[derive(Clone, Copy, Debug, Default)]
pub struct SimulateOptions<'a> {
    /// Where the periodic restart checkpoint goes (every `[output] checkpoint_every`
    /// intervals); `None`: no checkpoints.
    pub checkpoint: Option<&'a Path>,
    /// Keep the potential maps at the local maxima of `Cmax`, which
    /// [`Simulation::write_pictures`] draws (`v_peak_*.png`).
    pub peak_frames: bool,
    /// Do not record the pseudo-ECG of `[output] electrodes`: nothing in the summary
    /// or the `Cmax` trace depends on it, so a caller that writes no `ecg.csv` (a
    /// sweep without pictures) saves its cost (a few per cent of a run: the potentials
    /// of every node at every electrode, and the displacement prolonged for the
    /// deformed configuration, every `[output] ecg_every` intervals).
    pub skip_ecg: bool,
}

/// Runs the case of `config` from `init` (its time is reset to 0) to `[coupling]
/// t_end`, recording `Cmax(t)`, the probes and the area change; `progress(done, total)`
/// is called after every mechanics interval. Nothing is written except the checkpoints
/// of `options` (it never resumes from one: see [`run_case`]).
///
/// # Errors
/// As [`run_case`].
pub fn simulate(
    config: &Config,
    init: TissueState,
    options: SimulateOptions<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Simulation> {
    simulate_observed(config, init, options, progress, &mut [])
}

/// [`simulate`] with the caller's `observers` called after every interval, as in
/// [`Case::run_observed`].
///
/// # Errors
/// As [`simulate`], and the observers' errors (which stop the run).
pub fn simulate_observed(
    config: &Config,
    init: TissueState,
    options: SimulateOptions<'_>,
    progress: &mut dyn FnMut(u64, u64),
    observers: &mut [&mut dyn Observer],
) -> Result<Simulation> {
    struct Simulate<'a, 'o> {
        settings: CaseSettings,
        init: TissueState,
        options: SimulateOptions<'a>,
        progress: &'a mut dyn FnMut(u64, u64),
        observers: &'a mut [&'o mut dyn Observer],
    }
    impl StepperVisitor for Simulate<'_, '_> {
        type Output = Simulation;
        fn visit<T: Real, M: IonicModel<T>, E: StrainEnergy, A: ActivationLaw>(
            self,
            build: &mut dyn FnMut() -> Result<CoupledStepper<M, E, A, T>>,
        ) -> Result<Simulation> {
            let (checkpoint, peak_frames) = (self.options.checkpoint, self.options.peak_frames);
            Case::new(build()?, self.init, self.settings, peak_frames)?.run_observed(
                checkpoint,
                self.progress,
                self.observers,
            )
        }
    }
    let mut settings = checked_settings(config)?;
    if options.skip_ecg {
        settings.output.electrodes.clear();
    }
    with_stepper(
        config,
        Simulate {
            settings,
            init,
            options,
            progress,
            observers,
        },
    )
}
