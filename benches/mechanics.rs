//! Mechanics benchmarks: assembly, Cholesky factorisation and solve, FFT-preconditioned
//! CG, and whole warm-started Newton solves for a spiral-like activation (beta = 0.2),
//! at 50², 100² and 200² mechanics nodes (spacing 4, as the paper's 50² grid), and
//! solves along a rotating spiral with and without the extrapolating predictor.
//!
//! `cargo bench --bench mechanics`; compare with `peers/spsolve_peer.py` (same machine,
//! same session).

mod aligned;

use std::f64::consts::TAU;

use cardiomech::constitutive::PaperMaterial;
use cardiomech::mechanics::assembly::Assembler;
use cardiomech::mechanics::linear::{PinnedCholesky, SpectralCg};
use cardiomech::mechanics::synthetic::spiral_potential;
use cardiomech::mechanics::{FibreField, LinearSolverKind, NewtonOptions, QuasiStatic};
use cardiomech::Grid;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

const BETA: f64 = 0.2;
const SIZES: [usize; 3] = [50, 100, 200];
/// Spiral rotation between two mechanics solves of a coupled run: one solve per time
/// unit and a rotation period of about 35 (`init` measures 34.4, the coupled runs of
/// `docs/results.md` 34.6–37).
const STEP_PHASE: f64 = TAU / 35.0;

fn grid(n: usize) -> Grid {
    Grid::try_new(n, n, 4.0, [-2.0 * n as f64, -2.0 * n as f64]).unwrap()
}

fn gamma(g: &Grid, phase: f64) -> Vec<f64> {
    spiral_potential(g, 0.4 * g.extent()[0], phase)
        .iter()
        .map(|v| -BETA * v)
        .collect()
}

fn solver(n: usize, kind: LinearSolverKind) -> QuasiStatic<PaperMaterial> {
    let options = NewtonOptions {
        linear_solver: kind,
        ..NewtonOptions::default()
    };
    let mut mech = QuasiStatic::try_new(
        grid(n),
        PaperMaterial::paper(),
        FibreField::paper(),
        options,
    )
    .unwrap();
    mech.set_activation(&gamma(&grid(n), 0.0)).unwrap();
    mech.solve().unwrap();
    mech
}

fn kernels(c: &mut Criterion) {
    let mut group = c.benchmark_group("mechanics_kernels");
    group.sample_size(20);
    for n in SIZES {
        let mech = solver(n, LinearSolverKind::FftCg);
        let (problem, u) = (mech.problem(), mech.displacement());
        let mut asm = Assembler::try_new(problem.lattice()).unwrap();
        asm.assemble(problem, u).unwrap();
        group.bench_function(BenchmarkId::new("assembly_residual", n), |b| {
            b.iter(|| asm.assemble_residual(problem, u).unwrap())
        });
        group.bench_function(BenchmarkId::new("assembly_linearisation", n), |b| {
            b.iter(|| asm.assemble_linearisation(problem, u).unwrap())
        });
        group.bench_function(BenchmarkId::new("assembly_with_matrix", n), |b| {
            b.iter(|| asm.assemble(problem, u).unwrap())
        });
        let rhs: Vec<f64> = (0..u.len())
            .map(|k| ((k * 7919) % 101) as f64 - 50.0)
            .collect();
        let mut rhs = rhs;
        cardiomech::mechanics::linear::remove_mean(&mut rhs);
        let mut y = vec![0.0; rhs.len()];
        group.bench_function(BenchmarkId::new("matrix_free_product", n), |b| {
            b.iter(|| asm.apply_tangent(&rhs, &mut y))
        });
        let mut chol = PinnedCholesky::try_new(&asm).unwrap();
        group.bench_function(BenchmarkId::new("cholesky_factorise", n), |b| {
            b.iter(|| chol.factorise(&mut asm).unwrap())
        });
        let mut x = rhs.clone();
        group.bench_function(BenchmarkId::new("cholesky_solve", n), |b| {
            b.iter(|| {
                x.copy_from_slice(&rhs);
                chol.solve(&mut x)
            })
        });
        let mut active = solver(n, LinearSolverKind::FftCg);
        let spiral = gamma(&grid(n), STEP_PHASE);
        group.bench_function(BenchmarkId::new("set_activation", n), |b| {
            b.iter(|| active.set_activation(&spiral).unwrap())
        });
        let mut cg = SpectralCg::new(problem.lattice());
        group.bench_function(BenchmarkId::new("fft_cg_solve_rtol1e-8", n), |b| {
            b.iter(|| {
                x.copy_from_slice(&rhs);
                cg.solve(&mut asm, &mut x, 1e-8).unwrap()
            })
        });
    }
    group.finish();
}

/// Whole warm-started solves. Each runs inside a rayon pool (`install`), as in the CLI
/// and the coupled stepper, so its parallel loops fork from a worker thread instead of
/// waking the pool from outside at every loop.
fn newton(c: &mut Criterion) {
    let mut group = c.benchmark_group("mechanics_newton");
    group.sample_size(20);
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    for n in SIZES {
        let g = grid(n);
        let maps = [gamma(&g, 0.0), gamma(&g, STEP_PHASE)];
        for kind in [LinearSolverKind::FftCg, LinearSolverKind::Cholesky] {
            if kind == LinearSolverKind::Cholesky && n > 100 {
                continue;
            }
            let mut mech = solver(n, kind);
            let mut step = 0;
            let name = format!("warm_{kind:?}");
            group.bench_function(BenchmarkId::new(name, n), |b| {
                b.iter(|| {
                    step += 1;
                    pool.install(|| {
                        mech.set_activation(&maps[step % 2]).unwrap();
                        mech.solve().unwrap().iterations
                    })
                })
            });
        }
    }
    group.finish();
}

/// Solves along a steadily rotating spiral (one full turn of 35 maps, repeated), as in
/// a coupled run: from the last displacement, and from the extrapolation of the last
/// two (`QuasiStatic::solve_extrapolated`, the coupled stepper's predictor).
fn rotating(c: &mut Criterion) {
    let mut group = c.benchmark_group("mechanics_rotating");
    group.sample_size(20);
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    for n in [50, 100] {
        let g = grid(n);
        let maps: Vec<Vec<f64>> = (0..35).map(|k| gamma(&g, k as f64 * STEP_PHASE)).collect();
        for extrapolate in [false, true] {
            let mut mech = solver(n, LinearSolverKind::FftCg);
            let mut previous = mech.displacement().to_vec();
            let mut step = 0;
            let name = if extrapolate { "extrapolated" } else { "warm" };
            group.bench_function(BenchmarkId::new(name, n), |b| {
                b.iter(|| {
                    step += 1;
                    pool.install(|| {
                        mech.set_activation(&maps[step % maps.len()]).unwrap();
                        let last = mech.displacement().to_vec();
                        let iterations = if extrapolate {
                            mech.solve_extrapolated(&previous).unwrap().iterations
                        } else {
                            mech.solve().unwrap().iterations
                        };
                        previous = last;
                        iterations
                    })
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, kernels, newton, rotating);
criterion_main!(benches);
