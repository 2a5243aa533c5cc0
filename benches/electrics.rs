//! Rigid-tissue electrical step and bare Aliev–Panfilov kernel, in cell-updates/s.
//!
//! `cargo bench --bench electrics`. Each grid starts from the default broken-wave
//! protocol run to `t = 40` (past the break), so fronts, refractory tails and resting
//! tissue are all present, as in the paper's runs.

use std::hint::black_box;

use cardiomech::electrics::protocol::Prerun;
use cardiomech::electrics::NoSource;
use cardiomech::ionic::{AlievPanfilov, IonicModel, Scheme};
use cardiomech::Grid;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn rigid_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("rigid_step");
    for scheme in [Scheme::SemiImplicit, Scheme::ExplicitEuler] {
        for n in [200usize, 400, 800] {
            if scheme == Scheme::ExplicitEuler && n != 200 {
                continue;
            }
            let half = n as f64 / 2.0;
            let prerun = Prerun {
                grid: Grid::try_new(n, n, 1.0, [-half, -half]).unwrap(),
                scheme,
                t_end: 40.0,
                ..Prerun::default()
            };
            let mut state = prerun.run().unwrap();
            let mut stepper = prerun.stepper().unwrap();
            group.throughput(Throughput::Elements((n * n) as u64));
            group.bench_function(BenchmarkId::new(scheme.name(), n), |b| {
                b.iter(|| stepper.step_with(black_box(&mut state), &NoSource).unwrap())
            });
        }
    }
    group.finish();
}

fn ap_kernel(c: &mut Criterion) {
    let n = 4096;
    let model = AlievPanfilov::default();
    let v: Vec<f64> = (0..n).map(|i| 1.1 * i as f64 / n as f64).collect();
    let source = vec![0.0; n];
    let mut w: Vec<f64> = (0..n)
        .map(|i| 2.0 * ((i * 37) % n) as f64 / n as f64)
        .collect();
    let mut v_new = vec![0.0; n];
    let mut group = c.benchmark_group("ap_kernel_row");
    group.throughput(Throughput::Elements(n as u64));
    for scheme in [Scheme::SemiImplicit, Scheme::ExplicitEuler] {
        group.bench_function(scheme.name(), |b| {
            b.iter(|| model.step(scheme, 0.02, black_box(&v), &source, &mut w, &mut v_new))
        });
    }
    group.finish();
}

// criterion's HTML plots need plotters backends this crate does not enable (it builds
// plotters with the bitmap backend only), so plots are off; the numbers are printed.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = rigid_step, ap_kernel
}
criterion_main!(benches);
