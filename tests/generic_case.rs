//! A coupled case of non-default models of every kind — Mitchell–Schaeffer, an
//! active-strain Holzapfel–Ogden material, the saturating activation law and the
//! fibre-stretch SAC — through the generic `study::Case` layer: it records, checkpoints, resumes to
//! bitwise the files of an uninterrupted run, and writes every output of the paper's
//! case. A checkpoint of another ionic model with the same number of states is not
//! resumed.

mod common;

use std::path::{Path, PathBuf};

use cardiomech::constitutive::{ActiveStrain, HolzapfelOgden, QuadraticPenalty, Vec2};
use cardiomech::coupled::{
    CoupledSetup, CoupledStepper, SacForm, Stepping, StretchActivatedCurrent,
};
use cardiomech::electrics::TissueState;
use cardiomech::fibres::FibreField;
use cardiomech::ionic::{IonicModel, MitchellSchaeffer, Scheme};
use cardiomech::kinematics::SaturatingActivation;
use cardiomech::study::{self, CaseSettings, Config, Origin, Restart, RunEvent, RunSummary};
use cardiomech::{Grid, Result};

type Material = ActiveStrain<HolzapfelOgden, QuadraticPenalty>;
type Stepper = CoupledStepper<MitchellSchaeffer, Material, SaturatingActivation>;

/// Mechanics every 25 steps of dt = 0.02: the run has `INTERVALS` intervals.
const INTERVALS: u64 = 25;

fn grid() -> Grid {
    common::small_config().tissue.grid
}

fn setup() -> CoupledSetup {
    CoupledSetup {
        grid: grid(),
        spacing: 4,
        conductivity: Default::default(),
        fibres: FibreField::uniform(Vec2::new(1.0, 0.0)).unwrap(),
        stepping: Stepping {
            dt: 0.02,
            mechanics_interval: 25,
            scheme: Scheme::ExplicitEuler,
        },
        newton: Default::default(),
    }
}

fn stepper() -> Result<Stepper> {
    let passive = HolzapfelOgden::MYOCARDIUM_2009.scaled(2000.0 / 0.059)?;
    CoupledStepper::try_new(
        &setup(),
        MitchellSchaeffer::default(),
        ActiveStrain::new(passive, QuadraticPenalty::try_new(1200.0)?),
        SaturatingActivation::try_new(0.3, 0.4)?,
        StretchActivatedCurrent::try_new(0.3, SacForm::Stretch)?,
    )
}

/// The paper's stepper on the same grid and stepping (Aliev–Panfilov also has one
/// state besides `v`, so only the model's name tells its checkpoints apart).
fn aliev_panfilov_stepper() -> Result<study::PaperStepper> {
    let mut config = common::small_config();
    config.mechanics.spacing = 4;
    config.coupling.mechanics_interval = 25;
    config.tissue.scheme = Scheme::ExplicitEuler;
    study::paper_stepper(&config)
}

/// A Mitchell–Schaeffer tissue at rest with an excited band across it (`v = 1` for
/// `|Y| < 6`): a pair of planar fronts that contract the tissue as they travel.
fn initial_condition() -> TissueState {
    let grid = grid();
    let model = MitchellSchaeffer::default();
    let (_, rest): (f64, Vec<f64>) = model.resting_state();
    let v = (0..grid.len())
        .map(|p| {
            let [_, y] = grid.coords(p % grid.nx(), p / grid.nx());
            if y.abs() < 6.0 {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    TissueState::from_fields(&grid, &model, 0.0, v, rest.repeat(grid.len())).unwrap()
}

fn settings() -> CaseSettings {
    let mut settings = CaseSettings {
        t_end: INTERVALS as f64 * 0.5,
        beta: 0.3,
        gs: 0.3,
        identity: "mitchell-schaeffer + holzapfel-ogden, saturating 0.3/0.4, stretch SAC 0.3"
            .into(),
        kernel: None,
        ..CaseSettings::from_config(&Config::default())
    };
    settings.output.probes = vec![[0.0, 0.0], [-30.0, -30.0]];
    settings.output.checkpoint_every = 10;
    settings
}

/// A fresh directory for one test of this suite.
fn fresh_dir(name: &str) -> PathBuf {
    common::fresh_dir("generic-case-tests", name)
}

/// Runs the Mitchell–Schaeffer case into `out`: its summary and where it started from.
fn run_ms(out: &Path, restart: Restart) -> (RunSummary, Option<Origin>) {
    let mut origin = None;
    let summary = study::run_case_with(
        &mut stepper,
        &settings(),
        initial_condition(),
        out,
        restart,
        &mut |event| {
            if let RunEvent::Started { origin: o, .. } = event {
                origin = Some(o.clone());
            }
        },
    )
    .unwrap();
    (summary, origin)
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_case_of_other_models_records_resumes_bitwise_and_writes_every_output() {
    let whole = fresh_dir("whole");
    let (summary, origin) = run_ms(&whole, Restart::Fresh);
    assert_eq!(origin, Some(Origin::Initial));
    assert_eq!(summary.intervals, INTERVALS);
    assert_eq!(summary.kernel, None);
    // the fronts contract the tissue and the material answers
    assert!(summary.max_abs_j_minus_1 > 1e-3, "{summary:?}");
    assert!(summary.newton_iterations_mean >= 1.0);
    for file in [
        "cmax.csv",
        "probes.csv",
        "summary.json",
        "cmax.png",
        "v_end.png",
        "w_end.png",
        "deformed_grid.png",
        "fields_end.vts",
        "checkpoint.chk",
    ] {
        assert!(whole.join(file).is_file(), "{file} missing");
    }
    let cmax = String::from_utf8(read(&whole.join("cmax.csv"))).unwrap();
    assert_eq!(
        cmax.lines().count() as u64,
        1 + INTERVALS + 1,
        "header, t = 0, intervals"
    );

    // the checkpoint left by the whole run is at interval 20 of 25: resume from it
    let resumed = fresh_dir("resumed");
    std::fs::copy(whole.join("checkpoint.chk"), resumed.join("checkpoint.chk")).unwrap();
    let (again, origin) = run_ms(&resumed, Restart::Resume);
    assert_eq!(
        origin,
        Some(Origin::Resumed {
            intervals: 20,
            t: 10.0
        })
    );
    for file in ["cmax.csv", "probes.csv"] {
        assert_eq!(read(&whole.join(file)), read(&resumed.join(file)), "{file}");
    }
    assert_eq!(
        again.max_abs_j_minus_1.to_bits(),
        summary.max_abs_j_minus_1.to_bits()
    );
    assert_eq!(
        again.mean_abs_j_minus_1.to_bits(),
        summary.mean_abs_j_minus_1.to_bits()
    );
}

#[test]
fn a_checkpoint_of_another_ionic_model_is_not_resumed() {
    let whole = fresh_dir("other-model");
    run_ms(&whole, Restart::Fresh);
    let mut origin = None;
    // the same fields (w = 1 everywhere is an Aliev–Panfilov state too) and the same
    // identity: only the model's name tells the checkpoint apart
    let init = initial_condition();
    study::run_case_with(
        &mut aliev_panfilov_stepper,
        &settings(),
        init,
        &whole,
        Restart::Resume,
        &mut |event| {
            if let RunEvent::Started { origin: o, .. } = event {
                origin = Some(o.clone());
            }
        },
    )
    .unwrap();
    match origin {
        Some(Origin::Discarded(reason)) => assert!(reason.contains("ionic model"), "{reason}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_case_stepped_in_pieces_checkpoints_and_resumes_to_the_state_of_one_advance() {
    let new =
        || study::Case::new(stepper().unwrap(), initial_condition(), settings(), false).unwrap();
    let mut whole = new();
    whole.advance(INTERVALS + 5, &mut []).unwrap();
    let dir = fresh_dir("stepped");
    let path = dir.join("pieces.chk");
    let mut pieces = new();
    pieces.advance(7, &mut []).unwrap();
    pieces.advance(4, &mut []).unwrap();
    pieces.write_checkpoint(&path).unwrap();
    let mut resumed = new();
    resumed.resume(&path).unwrap();
    assert_eq!(resumed.state(), pieces.state());
    // past the run's t_end too: the recording grows
    resumed.advance(INTERVALS + 5 - 11, &mut []).unwrap();
    assert_eq!(resumed.state(), whole.state());
    assert_eq!(
        resumed.recorder().trace().samples(),
        whole.recorder().trace().samples()
    );
    assert_eq!(
        resumed.measurements().tips().unwrap().rows(),
        whole.measurements().tips().unwrap().rows()
    );
    // a checkpoint that cannot be used leaves the case as it was
    std::fs::write(&path, b"not a checkpoint").unwrap();
    let before = resumed.state().clone();
    assert!(resumed.resume(&path).is_err());
    assert_eq!(resumed.state(), &before);
    resumed.advance(1, &mut []).unwrap();
    whole.advance(1, &mut []).unwrap();
    assert_eq!(resumed.state(), whole.state());
}
