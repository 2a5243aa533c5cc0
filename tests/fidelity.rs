//! The coupled physics against independent truths (issue 20, item 6): each test checks
//! the machinery of the coupled run — mechanics, transfer, deformed conduction, the
//! stretch-activated current — against a result that does not come from the code under
//! test: the rigid run, an exact solution, the closed form of SPEC §6.2, a single cell.
//!
//! (The conduction velocity on a uniformly stretched tissue against the deformed
//! tensor's prediction is `tests/activation.rs`; the manufactured mechanics solution
//! with an independently written stress is `tests/mechanics.rs`.)

mod common;

use cardiomech::constitutive::PaperMaterial;
use cardiomech::coupled::{CoupledStepper, SacForm, SacSource, StretchActivatedCurrent};
use cardiomech::electrics::tissue::{TissueState, TissueStepper};
use cardiomech::ionic::cell::{CellRun, HeldStretch};
use cardiomech::ionic::{AlievPanfilov, Scheme};
use cardiomech::kinematics::LinearActivation;
use cardiomech::study::{coupled_stepper, prerun_state, Config};
use cardiomech::Grid;

fn max_abs_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
}

fn paper_stepper(
    config: &Config,
    beta: f64,
    gs: f64,
) -> CoupledStepper<AlievPanfilov, PaperMaterial, LinearActivation> {
    let mut config = config.clone();
    config.sac.gs = gs;
    coupled_stepper(
        &config,
        AlievPanfilov::default(),
        PaperMaterial::paper(),
        LinearActivation { beta },
    )
    .unwrap()
}

/// Guards the coupling's "off" state: with `beta = 0` the tissue does not move
/// (`gamma = 0` gives `u = 0`), so `F = I`, the pulled-back conductivity is `D` and
/// with `Gs = 0` there is no current: the coupled electrics must be the rigid pre-run's
/// stepper, to round-off (the tensor stencil at `F = I` against the five-point one).
/// Fails if the coupling leaks into the electrics when it should not (a wrong
/// pull-back, a SAC without stretch, a transfer that is not the identity).
#[test]
fn a_coupled_run_without_contraction_or_sac_is_the_rigid_run() {
    let config = common::small_config();
    let init = prerun_state(&config).unwrap();
    let intervals = 20;
    let mut coupled = paper_stepper(&config, 0.0, 0.0);
    let mut state = coupled.state_from(init.clone());
    coupled.run(&mut state, intervals, &mut []).unwrap();
    assert!(state.displacement.iter().all(|&u| u == 0.0));
    assert!(coupled.deformation().jacobian().iter().all(|&j| j == 1.0));

    let mut rigid = config.tissue.paper_stepper_in::<f64>().unwrap();
    let mut rigid_state = init;
    let steps = intervals * config.coupling.mechanics_interval as u64;
    for _ in 0..steps {
        rigid.step(&mut rigid_state).unwrap();
    }
    assert!((rigid_state.t() - state.tissue.t()).abs() < 1e-9);
    let dv = max_abs_difference(rigid_state.v(), state.tissue.v());
    let dw = max_abs_difference(rigid_state.states(), state.tissue.states());
    // the waves moved: the comparison is not between two resting tissues
    let moved = max_abs_difference(prerun_state(&config).unwrap().v(), rigid_state.v());
    assert!(moved > 0.5, "the waves must move: {moved}");
    assert!(dv <= 1e-12 && dw <= 1e-12, "dv {dv:e}, dw {dw:e}");
}

/// Guards SPEC §1's "uniform activation gives u = 0 exactly" through the whole coupled
/// run: an excited, spatially uniform tissue contracts uniformly, and on a periodic
/// tissue a uniform active strain is absorbed by the elastic part (`F = I`): no
/// displacement, `J = 1`, and the potential stays uniform (no flux, no SAC) and equals
/// the single cell's. Fails on any spurious force (an assembly that does not cancel a
/// constant activation), any stretch the transfer invents, any non-uniformity.
#[test]
fn a_uniform_activation_leaves_the_tissue_undeformed() {
    let config = common::small_config();
    let grid = config.tissue.grid;
    let model = AlievPanfilov::default();
    let (v0, w0) = (0.9, 0.1);
    let init = TissueState::from_fields(
        &grid,
        &model,
        0.0,
        vec![v0; grid.len()],
        vec![w0; grid.len()],
    )
    .unwrap();
    let mut coupled = paper_stepper(&config, 0.3, 0.5);
    let mut state = coupled.state_from(init);
    let intervals = 10;
    coupled.run(&mut state, intervals, &mut []).unwrap();
    assert!(
        state.displacement.iter().all(|&u| u.abs() <= 1e-12),
        "max |u| {:e}",
        state
            .displacement
            .iter()
            .fold(0.0_f64, |m, u| m.max(u.abs()))
    );
    let j = coupled.deformation().jacobian();
    assert!(j.iter().all(|&j| (j - 1.0).abs() <= 1e-12));
    let v = state.tissue.v();
    assert!(
        v.iter().all(|&x| x == v[0]),
        "the potential must stay uniform"
    );
    let cell = CellRun {
        dt: config.tissue.dt,
        t_end: state.tissue.t(),
        scheme: config.tissue.scheme,
        stretch: HeldStretch::NONE,
    }
    .run(&model, v0, &[w0])
    .unwrap();
    let last = *cell.v.last().unwrap();
    assert!(
        (v[0] - last).abs() <= 1e-12,
        "tissue {} vs cell {last}",
        v[0]
    );
    // the tissue is still excited (contracting), not back at rest
    assert!(v[0] > 0.1, "v = {}", v[0]);
}

/// A rigid tissue uniformly deformed by `F = diag(lambda, 1)` (fibres along X, so
/// `Ic = lambda^2`) with the paper's SAC `Gs (Ic - 1)(v - 1)` as its source, stepped by
/// forward Euler (so that one step reads the right-hand side exactly).
struct StretchedTissue {
    stepper: TissueStepper<AlievPanfilov, cardiomech::fd::ConstantDiagonal<f64>>,
    sac: SacSource<f64>,
    grid: Grid,
}

const GS: f64 = 0.5;
/// The paper's `k` and `a1` (SPEC §2), the parameters of `AlievPanfilov::default()`.
const K: f64 = 8.0;
const A1: f64 = 0.15;
const DT: f64 = 0.01;

impl StretchedTissue {
    fn new(lambda: f64) -> Self {
        let grid = Grid::try_new(16, 12, 1.0, [0.0, 0.0]).unwrap();
        let deformation = common::uniform_deformation(grid, [lambda, 0.0, 0.0, 1.0]);
        let sac = StretchActivatedCurrent::try_new(GS, SacForm::Invariant).unwrap();
        let mut source = SacSource::new(sac, &grid);
        source.update(deformation.fibre_invariant());
        let diffusion = cardiomech::fd::ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
        let stepper = TissueStepper::try_new(
            AlievPanfilov::default(),
            diffusion,
            Scheme::ExplicitEuler,
            DT,
        )
        .unwrap();
        Self {
            stepper,
            sac: source,
            grid,
        }
    }

    fn uniform(&self, v: f64, w: f64) -> TissueState {
        TissueState::from_fields(
            &self.grid,
            self.stepper.model(),
            0.0,
            vec![v; self.grid.len()],
            vec![w; self.grid.len()],
        )
        .unwrap()
    }

    fn run(&mut self, state: &mut TissueState, steps: usize) {
        self.stepper.run(state, steps, &self.sac).unwrap();
    }
}

/// The lower root `v-` of the right-hand side at `w = 0` with a SAC of conductance
/// `g = Gs (Ic - 1)`, SPEC §6.2 (paper eq. (A.1) with `k a1^2` for the misprinted
/// `a1 k`): `v- = a1/2 (1 - sqrt(1 - 4 g / (k a1^2)))`; `None` beyond the merge.
fn lower_root(g: f64) -> Option<f64> {
    let disc = 1.0 - 4.0 * g / (K * A1 * A1);
    (disc >= 0.0).then(|| A1 / 2.0 * (1.0 - disc.sqrt()))
}

/// Guards the SAC's sign and threshold as the tissue sees them under a prescribed
/// uniform stretch (deformation -> `Ic` -> conductance -> source): no current when the
/// fibres are compressed or unstretched (`Ic <= 1`), a depolarising current
/// `Gs (Ic - 1)` at rest when stretched; at `w = 0` the closed-form root `v-` of SPEC
/// §6.2 is a rest state of the stretched tissue, and beyond the merge
/// `Gs (Ic - 1) = k a1^2 / 4` there is none (the tissue depolarises from every
/// `v < 1`). Fails on a wrong sign, a current in compression, a wrong `Ic`, or a
/// misprinted root.
#[test]
fn the_sac_under_a_uniform_stretch_has_the_sign_and_roots_of_appendix_a() {
    // compressed and unstretched fibres: no current, the resting tissue stays at rest
    for lambda in [0.9, 1.0] {
        let mut tissue = StretchedTissue::new(lambda);
        let mut state = tissue.uniform(0.0, 0.0);
        tissue.run(&mut state, 1000);
        assert!(state.v().iter().all(|&v| v == 0.0), "lambda {lambda}");
    }
    let critical = K * A1 * A1 / 4.0;
    // a stretch below the merge: one step from rest adds dt Gs (Ic - 1) > 0
    let lambda: f64 = 1.02;
    let g = GS * (lambda * lambda - 1.0);
    assert!(g < critical);
    let mut tissue = StretchedTissue::new(lambda);
    let mut state = tissue.uniform(0.0, 0.0);
    tissue.run(&mut state, 1);
    let expected = DT * g;
    assert!(state
        .v()
        .iter()
        .all(|&v| (v - expected).abs() <= 1e-15 * expected.max(1.0)));
    // ... and the closed-form root v- is its rest state at w = 0 (one step: dv = 0)
    let root = lower_root(g).unwrap();
    assert!(root > 0.0);
    let mut state = tissue.uniform(root, 0.0);
    tissue.run(&mut state, 1);
    let dv = state.v()[0] - root;
    assert!(dv.abs() <= 1e-15, "dv at v- = {dv:e}");
    // a root shifted by 1 % is not at rest: the test can tell
    let mut state = tissue.uniform(1.01 * root, 0.0);
    tissue.run(&mut state, 1);
    assert!((state.v()[0] - 1.01 * root).abs() > 1e-7);
    // beyond the merge: no rest state at w = 0, the right-hand side is positive on [0, 1)
    let lambda = (1.0 + 1.05 * critical / GS).sqrt();
    assert!(lower_root(GS * (lambda * lambda - 1.0)).is_none());
    let mut tissue = StretchedTissue::new(lambda);
    for k in 0..100 {
        let v = k as f64 / 100.0;
        let mut state = tissue.uniform(v, 0.0);
        tissue.run(&mut state, 1);
        assert!(state.v()[0] > v, "no depolarisation from v = {v}");
    }
}

/// Guards the tissue's SAC over a whole action potential against the single-cell
/// runner (`ionic::cell`, itself checked against the closed form and a high-order
/// reference in `tests/ionic_cell.rs`): a uniformly stretched tissue is a cell held at
/// that stretch, step for step; above the simulated threshold it fires, below it does
/// not.
#[test]
fn a_uniformly_stretched_tissue_is_a_cell_held_at_that_stretch() {
    let m = AlievPanfilov::default();
    let critical = K * A1 * A1 / 4.0;
    // 0.9 and 3 times the algebraic threshold: below it the resting state survives,
    // at 3x the tissue fires (the simulated threshold lies between, tests/ionic_cell.rs)
    for (factor, fires) in [(0.9, false), (3.0, true)] {
        let lambda = (1.0 + factor * critical / GS).sqrt();
        let mut tissue = StretchedTissue::new(lambda);
        let mut state = tissue.uniform(0.0, 0.0);
        let steps = 10_000;
        tissue.run(&mut state, steps);
        let cell = CellRun {
            dt: DT,
            t_end: steps as f64 * DT,
            scheme: Scheme::ExplicitEuler,
            stretch: HeldStretch {
                gs: GS,
                ic: lambda * lambda,
            },
        }
        .run(&m, 0.0, &[0.0])
        .unwrap();
        assert_eq!(cell.v.len(), steps + 1);
        let (v_cell, w_cell) = (*cell.v.last().unwrap(), *cell.states.last().unwrap());
        assert!((state.v()[0] - v_cell).abs() <= 1e-12);
        assert!((state.states()[0] - w_cell).abs() <= 1e-12);
        let peak = cell.v.iter().fold(0.0_f64, |a, &b| a.max(b));
        assert_eq!(peak > 0.9, fires, "factor {factor}: peak {peak}");
    }
}
