//! The paper's case: Aliev–Panfilov, the neo-Hookean active-strain material,
//! `gamma = -beta v` and the SAC of SPEC §3, built from a [`Config`], in the precision
//! of `[coupling] precision`.

use std::path::Path;

use crate::constitutive::{PaperMaterial, Vec2};
use crate::coupled::{CoupledSetup, CoupledStepper, Stepping, StretchActivatedCurrent};
use crate::electrics::tissue::TissueState;
use crate::error::Result;
use crate::fibres::FibreField;
use crate::host;
use crate::ionic::AlievPanfilov;
use crate::kinematics::LinearActivation;
use crate::real::{Precision, Real};

use super::{run_case_with, Case, CaseSettings, Config, Restart, RunEvent, RunSummary, Simulation};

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
    let nodes = config.electrics.grid.len() as u64;
    host::ensure_memory("run: [electrics.grid] nx x ny", nodes, RUN_BYTES_PER_NODE)
}

/// The paper's coupled stepper as a [`Config`] builds it, with the electrical fields in
/// `T` (`f64` by default).
pub type PaperStepper<T = f64> =
    CoupledStepper<AlievPanfilov<T>, PaperMaterial, LinearActivation, T>;

/// The coupled stepper of `config` in `f64` (whatever `[coupling] precision`; see
/// [`paper_stepper_in`]): Aliev–Panfilov on `[electrics]`, the paper's material of
/// `[mechanics]`, `gamma = -beta v` and the SAC of `[coupling]`.
///
/// # Errors
/// As [`CoupledStepper::try_new`]; invalid moduli or SAC parameters.
pub fn paper_stepper(config: &Config) -> Result<PaperStepper> {
    paper_stepper_in(config)
}

/// As [`paper_stepper`], with the electrical fields in `T`.
///
/// # Errors
/// As [`paper_stepper`].
pub fn paper_stepper_in<T: Real>(config: &Config) -> Result<PaperStepper<T>> {
    let cfg = &config.coupling;
    let setup = CoupledSetup {
        grid: config.electrics.grid,
        spacing: config.mechanics.spacing,
        conductivity: cfg.conductivity,
        fibres: FibreField::uniform(Vec2::new(cfg.fibre[0], cfg.fibre[1]))?,
        stepping: Stepping {
            dt: config.electrics.dt,
            mechanics_interval: cfg.mechanics_interval,
            scheme: config.electrics.scheme,
        },
        newton: config.mechanics.newton_options(),
    };
    CoupledStepper::try_new(
        &setup,
        config.electrics.model_in(),
        config.mechanics.material()?,
        LinearActivation { beta: cfg.beta },
        StretchActivatedCurrent::try_new(cfg.gs, cfg.sac)?,
    )
}

/// The paper's case of `config` ([`run_case_with`] of [`paper_stepper_in`] and
/// [`CaseSettings::from_config`], in the precision of `[coupling] precision`): runs it
/// from `init` and writes its outputs into `out`, resuming from a checkpoint of the
/// same case there unless `restart` is [`Restart::Fresh`].
///
/// # Errors
/// Invalid configuration; as [`run_case_with`].
pub fn run_case(
    config: &Config,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
) -> Result<RunSummary> {
    fn run_in<T: Real>(
        config: &Config,
        init: TissueState,
        out: &Path,
        restart: Restart,
        events: &mut dyn FnMut(RunEvent<'_>),
    ) -> Result<RunSummary> {
        let settings = CaseSettings::from_config(config);
        run_case_with(
            &mut || paper_stepper_in::<T>(config),
            &settings,
            init,
            out,
            restart,
            events,
        )
    }
    config.validate()?;
    ensure_run_fits(config)?;
    match config.coupling.precision {
        Precision::F64 => run_in::<f64>(config, init, out, restart, events),
        Precision::F32 => run_in::<f32>(config, init, out, restart, events),
    }
}

/// What [`simulate`] keeps or writes besides the summary and the `Cmax` trace.
#[derive(Clone, Copy, Debug, Default)]
pub struct SimulateOptions<'a> {
    /// Where the periodic restart checkpoint goes (every `[output] checkpoint_every`
    /// intervals); `None`: no checkpoints.
    pub checkpoint: Option<&'a Path>,
    /// Keep the potential maps at the local maxima of `Cmax`, which
    /// [`Simulation::write_pictures`] draws (`v_peak_*.png`).
    pub peak_frames: bool,
}

/// Runs the paper's case of `config` from `init` (its time is reset to 0) to
/// `[coupling] t_end`, recording `Cmax(t)`, the probes and the area change;
/// `progress(done, total)` is called after every mechanics interval. Nothing is written
/// except the checkpoints of `options` (it never resumes from one: see [`run_case`]).
///
/// # Errors
/// As [`run_case`].
pub fn simulate(
    config: &Config,
    init: TissueState,
    options: SimulateOptions<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Simulation> {
    fn simulate_in<T: Real>(
        config: &Config,
        init: TissueState,
        options: SimulateOptions<'_>,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Simulation> {
        let settings = CaseSettings::from_config(config);
        Case::new(
            paper_stepper_in::<T>(config)?,
            init,
            settings,
            options.peak_frames,
        )?
        .run(options.checkpoint, progress)
    }
    config.validate()?;
    ensure_run_fits(config)?;
    match config.coupling.precision {
        Precision::F64 => simulate_in::<f64>(config, init, options, progress),
        Precision::F32 => simulate_in::<f32>(config, init, options, progress),
    }
}
