//! The rigid 200² step with the 5-point terms computed beside the kernel against the same
//! step with them computed row by row, alternated run by run in one process.
//!
//! `cargo bench --bench terms_alternating -- [ROUNDS] [STEPS]` (default 60 rounds of 500
//! steps). The tissue stepper writes the 5-point terms of a kernel call's rows inside
//! the previous call's loop (`IonicModel::step_bounded_interleaved`, the `auto` kernel);
//! `RowByRow` is the same operator without its `DiffusionOperator::five_point` form, so
//! the stepper computes them row by row before each call, as it does for any other
//! operator. Both give the same bits (checked every round).
//!
//! On a virtual machine whose speed drifts by tens of per cent within a minute,
//! criterion's benchmarks of the two forms one after the other compare two phases of
//! the machine; alternating every half second and taking the median of the per-round
//! ratios (and the fastest round of each) does not. Prints, per precision and thread
//! count, the fastest and slowest cell-updates/s of each form and the median ratio
//! row-by-row time / beside time (above 1: computing the terms beside the kernel is
//! faster).

mod aligned;

use std::time::Instant;

use cardiomech::electrics::{NoSource, Tissue, TissueState, TissueStepper};
use cardiomech::fd::{ConstantDiagonal, DiffusionOperator, StencilRows};
use cardiomech::host::Cpu;
use cardiomech::ionic::Kernel;
use cardiomech::{Grid, Real};

mod common;

/// The 5-point operator without its `five_point` form.
struct RowByRow<T: Real>(ConstantDiagonal<T>);

impl<T: Real> DiffusionOperator<T> for RowByRow<T> {
    fn grid(&self) -> &Grid {
        self.0.grid()
    }
    fn apply_row(&self, j: usize, rows: StencilRows<'_, T>, out: &mut [T]) {
        self.0.apply_row(j, rows, out);
    }
    fn spectral_radius_bound(&self) -> f64 {
        self.0.spectral_radius_bound()
    }
}

/// Seconds of `steps` steps from `start`, and the state reached.
fn timed<T: Real, D: DiffusionOperator<T>>(
    stepper: &mut TissueStepper<cardiomech::ionic::AlievPanfilov<T>, D, T>,
    start: &TissueState,
    steps: usize,
) -> (f64, TissueState<T>) {
    let mut state = start.to_precision::<T>().unwrap();
    let clock = Instant::now();
    stepper.run(&mut state, steps, &NoSource).unwrap();
    (clock.elapsed().as_secs_f64(), state)
}

fn alternate<T: Real>(
    tissue: &Tissue,
    start: &TissueState,
    threads: usize,
    rounds: usize,
    steps: usize,
) {
    let mut beside = tissue.paper_stepper_in::<T>().unwrap();
    let (model, dt) = (*beside.model(), beside.dt());
    let [dxx, dyy] = tissue.conductivity;
    let op = ConstantDiagonal::try_new(tissue.grid, dxx, dyy).unwrap();
    let rows = RowByRow(op.to_precision::<T>());
    let mut row_by_row = TissueStepper::try_new(model, rows, tissue.scheme, dt).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    pool.install(|| {
        for _ in 0..rounds {
            let (ta, sa) = timed(&mut beside, start, steps);
            let (tb, sb) = timed(&mut row_by_row, start, steps);
            assert!(sa == sb, "the two forms gave different states");
            a.push(ta);
            b.push(tb);
        }
    });
    let mut ratios: Vec<f64> = a.iter().zip(&b).map(|(x, y)| y / x).collect();
    ratios.sort_by(f64::total_cmp);
    let rate = |t: &[f64], pick: fn(f64, f64) -> f64| {
        let best = t.iter().copied().reduce(pick).unwrap();
        (tissue.grid.len() * steps) as f64 / best
    };
    println!(
        "{} {threads} thread(s): beside {:.3e}-{:.3e}, row by row {:.3e}-{:.3e} cell-updates/s; \
         row-by-row / beside time: median {:.3} (range {:.3}-{:.3})",
        T::NAME,
        rate(&a, f64::max),
        rate(&a, f64::min),
        rate(&b, f64::max),
        rate(&b, f64::min),
        ratios[ratios.len() / 2],
        ratios[0],
        ratios[ratios.len() - 1],
    );
}

fn main() {
    let numbers: Vec<usize> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .map(|a| a.parse().expect("ROUNDS and STEPS are whole numbers"))
        .collect();
    let (rounds, steps) = (
        numbers.first().copied().unwrap_or(60),
        numbers.get(1).copied().unwrap_or(500),
    );
    println!(
        "CPU: {}; auto kernel: {}; {rounds} rounds of {steps} steps",
        Cpu::host().describe(),
        Kernel::Auto.resolve()
    );
    let (tissue, start) = common::paper_tissue_at_40();
    for threads in [1, 2] {
        alternate::<f64>(&tissue, &start, threads, rounds, steps);
        alternate::<f32>(&tissue, &start, threads, rounds, steps);
    }
}
