//! The paper's study — and any other composition of models — as library calls: one
//! configuration for everything, the cached rigid initial condition (`cardiomech init`),
//! and one coupled case with its standard outputs (`cardiomech run`). The CLI is a thin
//! layer over these functions, so a Rust program (or the sweep) gets exactly the same
//! results.
//!
//! | module | concept |
//! |---|---|
//! | `config` | [`Config`]: the TOML configuration of a study |
//! | `prerun` | the cached rigid initial condition: [`run_init`], [`load_or_run_init`] |
//! | `case` | one coupled case of any models, checkpointed and resumed bitwise: [`Case`] |
//! | `settings` | what a case runs with and reports: [`CaseSettings`], [`RunSummary`] |
//! | `restart` | a case in its output folder: [`run_case_with`], [`Restart`], [`Origin`], [`RunEvent`] |
//! | `recorder` | [`RunRecorder`]: the `Cmax`, probe and area-change recording, checkpointable |
//! | `measurements` | [`Measurements`]: the spiral tips, the pseudo-ECG and the activation maps of every case, checkpointable |
//! | `outputs` | the files: pictures, probes, VTK, JSON, state checkpoints |
//! | `models` | the models chosen in a [`Config`] and the one dispatch to their types: [`with_stepper`], [`with_ionic_model`] |
//! | `configured` | the case of a [`Config`]: [`run_case`], [`simulate`], the paper's stepper |
//! | `quasi_static` | the deformation of one potential map: [`solve_potential`] |
//! | `stepping` | [`SteppedCase`]: the case of a [`Config`] advanced by its caller, interval by interval, checkpointed and restored |
//!
//! A case of your own models: build a [`crate::coupled::CoupledStepper`] of them and
//! hand it to [`run_case_with`] (or [`Case::new`] and [`Case::run`]) with
//! [`CaseSettings`]; it records, checkpoints, resumes and writes exactly as the paper's
//! case does.

mod case;
mod config;
mod configured;
mod measurements;
mod models;
mod outputs;
mod prerun;
mod quasi_static;
mod recorder;
mod restart;
mod settings;
mod simulation;
mod stepping;

pub use case::Case;
pub use config::{
    current_path, Config, Coupling, Output, Resolution, ELECTRICS_KEYS, MOVED_KEYS, TABLE_COMMENTS,
};
pub use configured::{
    ensure_run_fits, paper_stepper, paper_stepper_in, run_case, run_case_observed, simulate,
    simulate_observed, PaperStepper, SimulateOptions, RUN_BYTES_PER_INTERVAL, RUN_BYTES_PER_NODE,
    RUN_CONFIG,
};
pub use measurements::{
    ActivationSummary, Measurements, TipsSummary, CV_ANGLE_TOLERANCE, CV_MAX_DELAY,
};
pub use models::{
    coupled_stepper, with_ionic_model, with_mechanics, with_stepper, ActivationChoice, IonicChoice,
    IonicVisitor, MaterialChoice, MechanicsVisitor, Preset, StepperVisitor,
};
pub use outputs::{nearest_node, plot_cmax, read_coupled_state, write_checkpoint};
pub use prerun::{
    load_or_run_init, prerun_state, run_init, InitSummary, INIT_BYTES_PER_NODE, INIT_STATE,
    OTHER_CONFIGURATIONS,
};
pub use quasi_static::{solve_potential, MechanicsSolution};
pub use recorder::RunRecorder;
pub use restart::{
    run_case_observed_with, run_case_with, Origin, Restart, RunEvent, RUN_CHECKPOINT,
};
pub use settings::{CaseSettings, RunSummary};
pub use simulation::Simulation;
pub use stepping::SteppedCase;
