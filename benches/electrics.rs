//! Electrical steps and the bare Aliev–Panfilov kernel, in cell-updates/s.
//!
//! `cargo bench --bench electrics -- --noplot`. Each grid starts from the default
//! broken-wave protocol run to `t = 40` (past the break), so fronts, refractory tails and
//! resting tissue are all present, as in the paper's runs.
//!
//! - `rigid_step`: one step of the rigid pre-run (5-point diffusion, no source), in
//!   `f64` and (`semi-implicit-f32/200`) in `f32` from the same start rounded;
//! - `tensor_step`: one step as in a coupled run, the 9-point `TensorDiffusion` of a
//!   deformed tissue (`K = J F^-1 D F^-T` for a uniform stretch plus a smooth
//!   perturbation) and the stretch-activated current `SacSource` of the same
//!   deformation; also the refill of that operator (`update_from_nodal`), done once per
//!   mechanics interval;
//! - `ap_kernel_row`: the batched kernel alone on one 4096-cell row, `f64` and `f32`;
//! - `kernel_variants`: each Aliev–Panfilov [`Kernel`] variant by name, whatever `auto`
//!   picks on this CPU: the rigid 200² step (`-run50`) in `f64` and `f32` and the
//!   kernel alone on a 200-cell row (a row of the paper's grid).
//!
//! - `ionic_models`: every model of `ionic` (Aliev–Panfilov's `auto` kernel, one
//!   parameter set of each other model) stepped over a 4096-cell row, `f64`, with each
//!   scheme it supports: the cost of a cell-step per model, for choosing one.
//!
//! The ids without a kernel name run the kernel `auto` picks; the bench prints the CPU
//! and that kernel first (`cardiomech::host::Cpu`).
//!
//! The ids ending in `-run50` time 50 steps in one `run` call at 200² (one parallel
//! region for all of them, as the CLI and a coupled mechanics interval step them),
//! throughput per cell-update; the others call one step at a time, so each pays the start
//! of a region (the wake-up of a helper thread).

mod aligned;

use std::hint::black_box;

mod common;

use cardiomech::coupled::{SacForm, SacSource, StretchActivatedCurrent};
use cardiomech::electrics::{NoSource, Source, TissueState, TissueStepper};
use cardiomech::electrics::{Prerun, Tissue};
use cardiomech::fd::{DiffusionOperator, TensorDiffusion};
use cardiomech::host::Cpu;
use cardiomech::ionic::{
    AlievPanfilov, BuenoOrovio, FentonKarma, IonicModel, Kernel, LuoRudy1991, MitchellSchaeffer,
    Scheme,
};
use cardiomech::{Grid, Real};
use criterion::measurement::WallTime;
use criterion::{
    criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, Throughput,
};

/// Steps per call of the `-run50` benchmarks (a paper mechanics interval).
const RUN_STEPS: usize = 50;

/// Benchmarks `RUN_STEPS` steps of `stepper` with `source` in one `run` call, as id
/// `{name}-run50`, then restores the group's per-step throughput.
fn bench_run<T: Real, M: IonicModel<T>, D: DiffusionOperator<T>, S: Source<T>>(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    stepper: &mut TissueStepper<M, D, T>,
    state: &mut TissueState<T>,
    source: &S,
) {
    let cells = stepper.grid().len();
    group.throughput(Throughput::Elements((RUN_STEPS * cells) as u64));
    group.bench_function(
        BenchmarkId::new(format!("{name}-run50"), stepper.grid().nx()),
        |b| b.iter(|| stepper.run(black_box(state), RUN_STEPS, source).unwrap()),
    );
    group.throughput(Throughput::Elements(cells as u64));
}

fn rigid_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("rigid_step");
    for scheme in [Scheme::SemiImplicit, Scheme::ExplicitEuler] {
        for n in [200usize, 400, 800] {
            if scheme == Scheme::ExplicitEuler && n != 200 {
                continue;
            }
            let half = n as f64 / 2.0;
            let tissue = Tissue {
                grid: Grid::try_new(n, n, 1.0, [-half, -half]).unwrap(),
                scheme,
                ..Tissue::default()
            };
            let prerun = Prerun {
                t_end: 40.0,
                ..Prerun::default()
            };
            let mut state = prerun.run_paper_in::<f64>(&tissue).unwrap();
            let mut stepper = tissue.paper_stepper_in::<f64>().unwrap();
            group.throughput(Throughput::Elements((n * n) as u64));
            if scheme == Scheme::SemiImplicit && n == 200 {
                let mut state = state.to_precision::<f32>().unwrap();
                let model = AlievPanfilov::default().to_precision::<f32>();
                let diffusion = stepper.diffusion().to_precision::<f32>();
                let mut stepper = TissueStepper::try_new(model, diffusion, scheme, 0.02).unwrap();
                group.bench_function(BenchmarkId::new("semi-implicit-f32", n), |b| {
                    b.iter(|| stepper.step_with(black_box(&mut state), &NoSource).unwrap())
                });
                let name = "semi-implicit-f32";
                bench_run(&mut group, name, &mut stepper, &mut state, &NoSource);
            }
            group.bench_function(BenchmarkId::new(scheme.name(), n), |b| {
                b.iter(|| stepper.step_with(black_box(&mut state), &NoSource).unwrap())
            });
            if scheme == Scheme::SemiImplicit && n == 200 {
                bench_run(
                    &mut group,
                    scheme.name(),
                    &mut stepper,
                    &mut state,
                    &NoSource,
                );
            }
        }
    }
    group.finish();
}

/// `RUN_STEPS` steps of the rigid 200² tissue (semi-implicit, `f64` and `f32`) at 1, 2 and
/// 4 bands per thread of the parallel region (`TissueStepper::with_bands_per_thread`;
/// the default is `BANDS_PER_THREAD`): the measurement behind that default, to repeat on
/// another CPU (`cargo bench --bench electrics -- rigid_bands`).
fn rigid_bands(c: &mut Criterion) {
    let mut group = c.benchmark_group("rigid_bands");
    let (tissue, start) = common::paper_tissue_at_40();
    for bands in [1, 2, 4] {
        bands_run::<f64>(&mut group, &tissue, &start, bands);
        bands_run::<f32>(&mut group, &tissue, &start, bands);
    }
    group.finish();
}

/// One `rigid_bands` benchmark: `RUN_STEPS` steps from `start` in `T` at `bands` bands
/// per thread.
fn bands_run<T: Real>(
    group: &mut BenchmarkGroup<'_, WallTime>,
    tissue: &Tissue,
    start: &TissueState,
    bands: usize,
) {
    let mut state = start.to_precision::<T>().unwrap();
    let mut stepper = tissue
        .paper_stepper_in::<T>()
        .and_then(|s| s.with_bands_per_thread(bands))
        .unwrap();
    let name = format!("{}-{bands}-per-thread", T::NAME);
    bench_run(group, &name, &mut stepper, &mut state, &NoSource);
}

/// Nodal deformation gradient `F` (row-major) of a uniform stretch `diag(1.1, 0.95)`
/// plus a smooth periodic perturbation of a few per cent.
fn deformation_gradient(grid: &Grid, x: f64, y: f64) -> [f64; 4] {
    let [lx, ly] = grid.extent();
    let (kx, ky) = (std::f64::consts::TAU / lx, std::f64::consts::TAU / ly);
    [
        1.1 + 0.05 * (kx * x).sin() * (ky * y).cos(),
        0.03 * (kx * x + ky * y).sin(),
        0.02 * (kx * x).cos(),
        0.95 + 0.04 * (2.0 * ky * y).cos(),
    ]
}

/// `K = J F^-1 D F^-T` for `D = diag(2, 1)`: `(Kxx, Kyy, Kxy)`.
fn pulled_back(f: [f64; 4]) -> (f64, f64, f64) {
    let j = f[0] * f[3] - f[1] * f[2];
    // F^-1 = adj(F) / J, so J F^-1 D F^-T = adj D adj^T / J
    let adj = [f[3], -f[1], -f[2], f[0]];
    let (d0, d1) = (2.0, 1.0);
    let kxx = (adj[0] * adj[0] * d0 + adj[1] * adj[1] * d1) / j;
    let kyy = (adj[2] * adj[2] * d0 + adj[3] * adj[3] * d1) / j;
    let kxy = (adj[0] * adj[2] * d0 + adj[1] * adj[3] * d1) / j;
    (kxx, kyy, kxy)
}

fn tensor_step(c: &mut Criterion) {
    let n = 200;
    let half = n as f64 / 2.0;
    let tissue = Tissue {
        grid: Grid::try_new(n, n, 1.0, [-half, -half]).unwrap(),
        ..Tissue::default()
    };
    let prerun = Prerun {
        t_end: 40.0,
        ..Prerun::default()
    };
    let grid = tissue.grid;
    let mut state = prerun.run_paper_in::<f64>(&tissue).unwrap();
    let f: Vec<[f64; 4]> = (0..grid.len())
        .map(|c| {
            let (i, j) = grid.ij(c);
            let [x, y] = grid.coords(i, j);
            deformation_gradient(&grid, x, y)
        })
        .collect();
    let k: Vec<(f64, f64, f64)> = f.iter().map(|&f| pulled_back(f)).collect();
    let kxx: Vec<f64> = k.iter().map(|k| k.0).collect();
    let kyy: Vec<f64> = k.iter().map(|k| k.1).collect();
    let kxy: Vec<f64> = k.iter().map(|k| k.2).collect();
    let ic: Vec<f64> = f.iter().map(|f| f[0] * f[0] + f[2] * f[2]).collect();
    let tensor = TensorDiffusion::from_nodal(grid, &kxx, &kyy, &kxy).unwrap();
    let mut sac = SacSource::new(
        StretchActivatedCurrent::try_new(0.3, SacForm::Invariant).unwrap(),
        &grid,
    );
    sac.update(&ic);
    let model = AlievPanfilov::default();
    let mut stepper = TissueStepper::try_new(model, tensor, Scheme::SemiImplicit, 0.02).unwrap();
    let mut group = c.benchmark_group("tensor_step");
    group.throughput(Throughput::Elements(grid.len() as u64));
    group.bench_function(BenchmarkId::new("semi-implicit+sac", n), |b| {
        b.iter(|| stepper.step_with(black_box(&mut state), &sac).unwrap())
    });
    bench_run(
        &mut group,
        "semi-implicit+sac",
        &mut stepper,
        &mut state,
        &sac,
    );
    group.bench_function(BenchmarkId::new("update_from_nodal", n), |b| {
        b.iter(|| {
            stepper
                .update_diffusion(|op| op.update_from_nodal(black_box(&kxx), &kyy, &kxy))
                .unwrap()
        })
    });
    group.finish();
}

/// One row of `n` cells for the kernel alone: `v in [0, 1.1)` increasing, `w in [0, 2)`
/// scattered, no source; and the output row.
struct KernelRow<T> {
    v: Vec<T>,
    source: Vec<T>,
    w: Vec<T>,
    v_new: Vec<T>,
}

impl<T: Real> KernelRow<T> {
    fn new(n: usize) -> Self {
        let at = |x: f64| T::narrow(x);
        Self {
            v: (0..n).map(|i| at(1.1 * i as f64 / n as f64)).collect(),
            source: vec![T::zero(); n],
            w: (0..n)
                .map(|i| at(2.0 * ((i * 37) % n) as f64 / n as f64))
                .collect(),
            v_new: vec![T::zero(); n],
        }
    }

    /// One batched step of `model` with `scheme` and the paper's `dt`.
    fn step(&mut self, model: &AlievPanfilov<T>, scheme: Scheme) {
        let dt = T::narrow(0.02);
        model.step(
            scheme,
            dt,
            black_box(&self.v),
            &self.source,
            &mut self.w,
            &mut self.v_new,
        );
    }
}

/// The kernel alone in precision `T` on a 4096-cell [`KernelRow`]; the `f64` ids are the
/// plain scheme names.
fn ap_kernel_in<T: Real>(c: &mut Criterion) {
    let n = 4096;
    let model = AlievPanfilov::default().to_precision::<T>();
    let mut row = KernelRow::<T>::new(n);
    let mut group = c.benchmark_group("ap_kernel_row");
    group.throughput(Throughput::Elements(n as u64));
    let suffix = if T::NAME == "f64" {
        String::new()
    } else {
        format!("-{}", T::NAME)
    };
    for scheme in [Scheme::SemiImplicit, Scheme::ExplicitEuler] {
        group.bench_function(format!("{}{suffix}", scheme.name()), |b| {
            b.iter(|| row.step(&model, scheme))
        });
    }
    group.finish();
}

fn ap_kernel(c: &mut Criterion) {
    ap_kernel_in::<f64>(c);
    ap_kernel_in::<f32>(c);
}

/// Every kernel variant by name, in `f64` and `f32`: the rigid 200² step (`-run50`) and
/// the kernel alone on a 200-cell row.
fn kernel_variants(c: &mut Criterion) {
    let cpu = Cpu::host();
    eprintln!(
        "CPU: {}; auto kernel: {}",
        cpu.describe(),
        Kernel::Auto.resolve()
    );
    let (tissue, state) = common::paper_tissue_at_40();
    let mut group = c.benchmark_group("kernel_variants");
    for kernel in [Kernel::DivisionFree, Kernel::Divide] {
        let tissue = Tissue { kernel, ..tissue };
        let mut stepper = tissue.paper_stepper_in::<f64>().unwrap();
        let mut s = state.clone();
        bench_run(
            &mut group,
            &format!("{kernel}-f64"),
            &mut stepper,
            &mut s,
            &NoSource,
        );
        let mut stepper = tissue.paper_stepper_in::<f32>().unwrap();
        let mut s = state.to_precision::<f32>().unwrap();
        bench_run(
            &mut group,
            &format!("{kernel}-f32"),
            &mut stepper,
            &mut s,
            &NoSource,
        );
        row_kernel::<f64>(&mut group, kernel);
        row_kernel::<f32>(&mut group, kernel);
    }
    group.finish();
}

/// The kernel alone on a 200-cell [`KernelRow`] (a row of the paper's grid), in `T`.
fn row_kernel<T: Real>(group: &mut BenchmarkGroup<'_, WallTime>, kernel: Kernel) {
    let n = 200;
    let model = AlievPanfilov::default()
        .to_precision::<T>()
        .with_kernel(kernel);
    let mut row = KernelRow::<T>::new(n);
    group.throughput(Throughput::Elements(n as u64));
    let id = BenchmarkId::new(format!("row-{kernel}-{}", T::NAME), n);
    group.bench_function(id, |b| b.iter(|| row.step(&model, Scheme::SemiImplicit)));
}

// criterion's HTML plots need plotters backends this crate does not enable (it builds
// plotters with the bitmap backend only), so plots are off; the numbers are printed.
/// One model stepped over a 4096-cell row with `scheme` and time step `dt` (its units):
/// `v` spread from rest over 1.1 times its firing amplitude, the states from rest and
/// updated in place, no source.
fn model_row<M: IonicModel<f64>>(
    group: &mut BenchmarkGroup<'_, WallTime>,
    model: &M,
    scheme: Scheme,
    dt: f64,
) {
    let n = 4096;
    let (rest, states) = model.resting_state();
    let amplitude = model.firing_amplitude();
    let v: Vec<f64> = (0..n)
        .map(|i| rest + 1.1 * amplitude * i as f64 / n as f64)
        .collect();
    let mut states: Vec<f64> = (0..n).flat_map(|_| states.iter().copied()).collect();
    let (source, mut v_new) = (vec![0.0; n], vec![0.0; n]);
    group.throughput(Throughput::Elements(n as u64));
    let id = format!("{}/{}", model.name(), scheme.name());
    group.bench_function(id, |b| {
        b.iter(|| model.step(scheme, dt, black_box(&v), &source, &mut states, &mut v_new))
    });
}

fn ionic_models(c: &mut Criterion) {
    let mut group = c.benchmark_group("ionic_models");
    let ap = AlievPanfilov::default().with_kernel(Kernel::Auto.resolve());
    model_row(&mut group, &ap, Scheme::SemiImplicit, 0.02);
    model_row(&mut group, &ap, Scheme::ExplicitEuler, 0.02);
    // the ms models at a time step of 0.01 ms, within every one's stability limit
    let ms = MitchellSchaeffer::default();
    let fk = FentonKarma::BEELER_REUTER;
    let bocf = BuenoOrovio::EPI;
    let lr = LuoRudy1991::default();
    for scheme in [Scheme::ExplicitEuler, Scheme::RushLarsen] {
        model_row(&mut group, &ms, scheme, 0.01);
        model_row(&mut group, &fk, scheme, 0.01);
        model_row(&mut group, &bocf, scheme, 0.01);
        model_row(&mut group, &lr, scheme, 0.01);
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = rigid_step, rigid_bands, tensor_step, ap_kernel, kernel_variants, ionic_models
}
criterion_main!(benches);
