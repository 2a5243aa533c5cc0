//! The band-parallel region of the tissue stepper against a plain serial loop: the same
//! bits on any thread count and band layout, blow-ups stopped at the right step, panics
//! propagated, no deadlock when the pool's other threads are busy.

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use cardiomech::electrics::protocol::{Literal, Protocol, Region, Segments};
use cardiomech::electrics::{Source, TissueState, TissueStepper};
use cardiomech::fd::{ConstantDiagonal, DiffusionOperator, StencilRows};
use cardiomech::ionic::cell::sac_source;
use cardiomech::ionic::{AlievPanfilov, IonicModel, Kernel, Scheme};
use cardiomech::{Error, Grid};
use common::in_pool;

const DT: f64 = 0.02;

/// A SAC-like source that varies in space and, at angular frequency `omega`, in time,
/// so that a wrong row index or time shows in the result.
struct Varying {
    nx: usize,
    omega: f64,
}

impl Source for Varying {
    fn add_row(&self, t: f64, j: usize, v_row: &[f64], out: &mut [f64]) {
        for (i, (o, &v)) in out.iter_mut().zip(v_row).enumerate() {
            let phase = (i as f64 / self.nx as f64) * std::f64::consts::TAU;
            let ic = 1.0 + 0.1 * (phase + self.omega * t).sin() * (j as f64 * 0.05).cos();
            *o += sac_source(0.2, ic, v);
        }
    }
}

/// A stepper with 4 bands per thread (the default is 1), so that every participant has
/// several bands and takes over another's.
fn stepper(grid: Grid) -> TissueStepper<AlievPanfilov, ConstantDiagonal> {
    let d = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
    TissueStepper::try_new(AlievPanfilov::default(), d, Scheme::SemiImplicit, DT)
        .and_then(|s| s.with_bands_per_thread(4))
        .unwrap()
}

fn start(grid: &Grid) -> TissueState {
    let protocol = Protocol::Literal(Literal {
        segments: Segments {
            excited: Region {
                x: [-20.0, 20.0],
                y: [0.0, 4.0],
            },
            refractory: Region {
                x: [-20.0, 20.0],
                y: [-2.0, 1.0],
            },
            w_r: 1.0,
        },
    });
    protocol
        .initial_state(grid, &AlievPanfilov::default())
        .unwrap()
}

/// `n` steps by a plain serial loop over the whole field: the operator on the rows of
/// the old field, the source, the model's kernel, then the new field replaces the old.
fn serial_reference(
    grid: &Grid,
    state: &TissueState,
    n: usize,
    source: &impl Source,
) -> TissueState {
    serial_reference_of(AlievPanfilov::default(), grid, state, n, source)
}

/// [`serial_reference`] of `model`.
fn serial_reference_of(
    model: AlievPanfilov,
    grid: &Grid,
    state: &TissueState,
    n: usize,
    source: &impl Source,
) -> TissueState {
    let op = ConstantDiagonal::try_new(*grid, 2.0, 1.0).unwrap();
    let (nx, ns) = (grid.nx(), model.n_states());
    let mut v = state.v().to_vec();
    let mut states = state.states().to_vec();
    let mut scratch = vec![0.0; nx];
    for k in 0..n {
        let t = state.t() + k as f64 * DT;
        let mut v_new = vec![0.0; v.len()];
        for j in 0..grid.ny() {
            let rows = j * nx..(j + 1) * nx;
            op.apply_row(j, StencilRows::of(grid, &v, j), &mut scratch);
            source.add_row(t, j, &v[rows.clone()], &mut scratch);
            model.step(
                Scheme::SemiImplicit,
                DT,
                &v[rows.clone()],
                &scratch,
                &mut states[j * nx * ns..(j + 1) * nx * ns],
                &mut v_new[rows],
            );
        }
        v = v_new;
    }
    let t = state.t() + n as f64 * DT;
    TissueState::from_fields(grid, &model, t, v, states).unwrap()
}

#[test]
fn the_default_band_layout_gives_the_serial_loop_bit_for_bit_and_zero_bands_are_refused() {
    // one band per thread by default: 200 x 120 is one band of 120 rows on 1 thread, two
    // of 60 on 2, three of 40 on 3
    let (nx, ny) = (200, 120);
    let grid = Grid::try_new(nx, ny, 1.0, [-100.0, -60.0]).unwrap();
    let default = || {
        let d = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
        TissueStepper::try_new(AlievPanfilov::default(), d, Scheme::SemiImplicit, DT).unwrap()
    };
    let source = Varying { nx, omega: 0.3 };
    let s0 = start(&grid);
    let reference = serial_reference(&grid, &s0, 37, &source);
    for (threads, layout) in [(1, (120, 1)), (2, (60, 2)), (3, (40, 3))] {
        let (got, state) = in_pool(threads, || {
            let mut s = s0.clone();
            let mut stepper = default();
            let got = stepper.band_layout();
            stepper.run(&mut s, 37, &source).unwrap();
            (got, s)
        });
        assert_eq!(got, layout, "{threads} threads");
        assert!(state == reference, "{threads} threads");
    }
    match default().with_bands_per_thread(0) {
        Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "bands_per_thread"),
        other => panic!(
            "expected an error, got {:?}",
            other.map(|s| s.band_layout())
        ),
    }
}

#[test]
fn any_thread_count_and_band_layout_gives_the_serial_loop_bit_for_bit() {
    // bands of at least MIN_BAND_CELLS = 4096 cells, 4 per thread (`stepper`):
    // 512 x 64 makes 4 bands of 16 rows on 1 thread and 8 of 8 rows on 2, 3 (uneven
    // shares) and 4 threads; 64 x 40 is one band, its own neighbour; 200 x 120 makes 4
    // bands of 30 rows on 1 thread and 6 of 21 (the last 15) on 2 to 4. The stepper
    // calls the kernel on about 800 cells of a band at a time: one row at 512 columns,
    // 4 rows at 200 (30 = 7 x 4 + 2, 21 = 5 x 4 + 1: short last calls), 12 at 64
    // (40 = 3 x 12 + 4). An odd and an even number of steps.
    for (nx, ny) in [(512, 64), (64, 40), (200, 120)] {
        let grid = Grid::try_new(nx, ny, 1.0, [-(nx as f64) / 2.0, -(ny as f64) / 2.0]).unwrap();
        let source = Varying { nx, omega: 0.3 };
        let s0 = start(&grid);
        let layouts: Vec<_> = (1..=4)
            .map(|threads| in_pool(threads, || stepper(grid).band_layout()))
            .collect();
        match nx {
            512 => assert_eq!((layouts[0], layouts[1]), ((16, 4), (8, 8)), "{layouts:?}"),
            200 => assert!(
                layouts[0] == (30, 4) && layouts[1..].iter().all(|&l| l == (21, 6)),
                "{layouts:?}"
            ),
            _ => assert!(layouts.iter().all(|&l| l == (40, 1)), "{layouts:?}"),
        }
        for n in [1, 2, 37] {
            let reference = serial_reference(&grid, &s0, n, &source);
            assert!(reference.v().iter().any(|&v| v > 0.5), "a wave is present");
            for threads in 1..=4 {
                let state = in_pool(threads, || {
                    let mut s = s0.clone();
                    stepper(grid).run(&mut s, n, &source).unwrap();
                    s
                });
                assert!(
                    state == reference,
                    "{nx} x {ny}, {threads} threads, {n} steps"
                );
            }
        }
    }
    // a run of n steps is n runs of one step (a source constant in time: `step_with`
    // keeps time as a running sum)
    let grid = Grid::try_new(512, 64, 1.0, [-256.0, -32.0]).unwrap();
    let source = Varying {
        nx: 512,
        omega: 0.0,
    };
    let s0 = start(&grid);
    let stepped = in_pool(2, || {
        let (mut st, mut s) = (stepper(grid), s0.clone());
        for _ in 0..37 {
            st.step_with(&mut s, &source).unwrap();
        }
        s
    });
    assert!(stepped.v() == serial_reference(&grid, &s0, 37, &source).v());
}

/// The 5-point operator without its [`DiffusionOperator::five_point`] form: the stepper
/// then computes every row's terms with `apply_row` instead of beside the kernel.
struct RowByRow(ConstantDiagonal);

impl DiffusionOperator for RowByRow {
    fn grid(&self) -> &Grid {
        self.0.grid()
    }
    fn apply_row(&self, j: usize, rows: StencilRows<'_, f64>, out: &mut [f64]) {
        self.0.apply_row(j, rows, out);
    }
    fn spectral_radius_bound(&self) -> f64 {
        self.0.spectral_radius_bound()
    }
}

/// Whichever kernel runs and whether the 5-point terms are computed inside the kernel's
/// loop (the `divide` kernel, `IonicModel::step_bounded_interleaved`), after it (the
/// other kernel) or row by row (an operator without the 5-point form), the stepper gives
/// the serial loop bit for bit, on one and two threads. 200 x 120 (bands of 30 and 21
/// rows, calls of 4 rows) and 512 x 64 (calls of one row, bands of 16 and 8).
#[test]
fn the_terms_beside_the_kernel_change_no_bit_for_any_kernel() {
    for (nx, ny) in [(200, 120), (512, 64)] {
        let grid = Grid::try_new(nx, ny, 1.0, [-(nx as f64) / 2.0, -(ny as f64) / 2.0]).unwrap();
        let source = Varying { nx, omega: 0.3 };
        let s0 = start(&grid);
        for kernel in [Kernel::Divide, Kernel::DivisionFree] {
            let model = AlievPanfilov::default().with_kernel(kernel);
            let reference = serial_reference_of(model, &grid, &s0, 37, &source);
            let op = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
            for threads in [1, 2] {
                let (fused, rows) = in_pool(threads, || {
                    let (mut a, mut b) = (s0.clone(), s0.clone());
                    TissueStepper::try_new(model, op, Scheme::SemiImplicit, DT)
                        .unwrap()
                        .run(&mut a, 37, &source)
                        .unwrap();
                    TissueStepper::try_new(model, RowByRow(op), Scheme::SemiImplicit, DT)
                        .unwrap()
                        .run(&mut b, 37, &source)
                        .unwrap();
                    (a, b)
                });
                let at = format!("{nx} x {ny}, {kernel}, {threads} threads");
                assert!(fused == reference, "{at}: 5-point form");
                assert!(rows == reference, "{at}: row by row");
            }
        }
    }
}

/// Adds `value` at one node from time `at` on.
struct KickFrom {
    node: (usize, usize),
    at: f64,
    value: f64,
}

impl Source for KickFrom {
    fn add_row(&self, t: f64, j: usize, _v: &[f64], out: &mut [f64]) {
        if j == self.node.1 && t >= self.at - 1e-9 {
            out[self.node.0] += self.value;
        }
    }
}

#[test]
fn a_blow_up_stops_the_run_at_its_step_with_the_state_of_the_step_before() {
    let grid = Grid::try_new(64, 200, 1.0, [-32.0, -100.0]).unwrap();
    let s0 = start(&grid);
    // the kick at step k (0-based) blows up the new v of step k; valid steps: k
    for (k, node) in [(6, (5, 170)), (9, (60, 3))] {
        let kick = KickFrom {
            node,
            at: k as f64 * DT,
            value: 1e7,
        };
        for threads in [1, 2] {
            let (result, state) = in_pool(threads, || {
                let mut s = s0.clone();
                let result = stepper(grid).run(&mut s, 20, &kick);
                (result, s)
            });
            match result {
                Err(Error::BlowUp {
                    field, time, i, j, ..
                }) => {
                    assert_eq!((field, (i, j)), ("v", node));
                    assert!((time - (k + 1) as f64 * DT).abs() < 1e-12);
                }
                other => panic!("expected a blow-up, got {other:?}"),
            }
            let before = serial_reference(&grid, &s0, k, &kick);
            assert!(state.v() == before.v(), "v of the last valid step");
            assert_eq!(state.t(), before.t());
        }
    }
}

/// Panics on one row of the band that the second thread owns.
struct PanicOnRow(usize);

impl Source for PanicOnRow {
    fn add_row(&self, _t: f64, j: usize, _v: &[f64], _out: &mut [f64]) {
        assert!(j != self.0, "a user's source failed on row {j}");
    }
}

#[test]
fn a_panicking_source_reaches_the_caller_instead_of_hanging_the_run() {
    let grid = Grid::try_new(64, 200, 1.0, [-32.0, -100.0]).unwrap();
    for row in [10, 150] {
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            in_pool(2, || {
                let mut s = start(&grid);
                stepper(grid).run(&mut s, 50, &PanicOnRow(row))
            })
        }));
        assert!(outcome.is_err(), "the panic on row {row} propagates");
    }
}

#[test]
fn the_run_completes_alone_when_the_other_thread_of_the_pool_is_busy() {
    let grid = Grid::try_new(64, 200, 1.0, [-32.0, -100.0]).unwrap();
    let source = Varying { nx: 64, omega: 0.3 };
    let s0 = start(&grid);
    let (busy, finished) = (AtomicBool::new(false), AtomicBool::new(false));
    let state = in_pool(2, || {
        let (state, ()) = rayon::join(
            || {
                // wait (at most a few seconds) until the other worker is occupied
                let deadline = Instant::now() + Duration::from_secs(5);
                while !busy.load(Ordering::Acquire) && Instant::now() < deadline {
                    std::thread::yield_now();
                }
                let mut s = s0.clone();
                stepper(grid).run(&mut s, 40, &source).unwrap();
                finished.store(true, Ordering::Release);
                s
            },
            || {
                // occupies a worker, outside rayon, until the run is over
                busy.store(true, Ordering::Release);
                while !finished.load(Ordering::Acquire) {
                    std::thread::sleep(Duration::from_millis(1));
                }
            },
        );
        state
    });
    assert!(state == serial_reference(&grid, &s0, 40, &source));
}
