//! Cost of the diffusion operators on the paper's 200 x 200 grid, and of what the coupled
//! stepper does once per mechanics interval (transfer, conductivity refill).
//! `cargo bench --bench fd`.

mod aligned;

use std::hint::black_box;

use cardiomech::conduction::{Conductivity, DeformedConduction, FibreField};
use cardiomech::fd::{ConstantDiagonal, DiffusionOperator};
use cardiomech::transfer::{Deformation, Transfer};
use cardiomech::Grid;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

/// A smooth deformation of the paper's grids: coarse displacement and its prolongation.
fn deformed(grid: Grid) -> (Transfer, Vec<f64>, Vec<f64>, Deformation) {
    let transfer = Transfer::with_defaults(grid, 4).unwrap();
    let coarse = *transfer.coarse();
    let k = std::f64::consts::TAU / 200.0;
    let ux = coarse.sample(|x, y| 0.5 * (k * x).sin() * (2.0 * k * y).cos());
    let uy = coarse.sample(|x, y| 0.4 * (k * (x + y)).cos());
    (transfer, ux, uy, Deformation::identity(grid))
}

fn diffusion(c: &mut Criterion) {
    let grid = Grid::paper_electrical();
    let v = grid.sample(|x, y| (0.05 * x).sin() * (0.07 * y).cos());
    let mut out = grid.zeros();
    let five = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
    let (mut transfer, ux, uy, mut def) = deformed(grid);
    let fibres = FibreField::default();
    transfer
        .prolong_displacement(&ux, &uy, &fibres, &mut def)
        .unwrap();
    let cond = DeformedConduction::try_new(grid, Conductivity::default(), fibres.clone()).unwrap();
    let mut tensor = cond.operator(&def).unwrap();

    let mut g = c.benchmark_group("diffusion 200x200");
    g.throughput(Throughput::Elements(grid.len() as u64));
    g.bench_function("ConstantDiagonal::apply", |b| {
        b.iter(|| five.apply(black_box(&v), &mut out))
    });
    g.bench_function("TensorDiffusion::apply", |b| {
        b.iter(|| tensor.apply(black_box(&v), &mut out))
    });
    let (v32, mut out32): (Vec<f32>, Vec<f32>) =
        (v.iter().map(|&x| x as f32).collect(), vec![0.0; grid.len()]);
    let (five32, tensor32) = (five.to_precision::<f32>(), tensor.to_precision::<f32>());
    g.bench_function("ConstantDiagonal::apply f32", |b| {
        b.iter(|| five32.apply(black_box(&v32), &mut out32))
    });
    g.bench_function("TensorDiffusion::apply f32", |b| {
        b.iter(|| tensor32.apply(black_box(&v32), &mut out32))
    });
    g.finish();

    let mut g = c.benchmark_group("per mechanics interval 200x200");
    g.bench_function("Transfer::restrict", |b| {
        let mut vc = transfer.coarse().zeros();
        b.iter(|| transfer.restrict(black_box(&v), &mut vc).unwrap())
    });
    g.bench_function("Transfer::prolong_displacement", |b| {
        b.iter(|| {
            transfer
                .prolong_displacement(black_box(&ux), &uy, &fibres, &mut def)
                .unwrap()
        })
    });
    g.bench_function("DeformedConduction::fill", |b| {
        b.iter(|| cond.fill(black_box(&def), &mut tensor).unwrap())
    });
    g.finish();
}

criterion_group!(benches, diffusion);
criterion_main!(benches);
