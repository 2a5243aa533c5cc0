//! The per-sample costs of a coupled run's analysis on the paper's 200 x 200 grid: one
//! normalised periodic cross-correlation maximum (paper eq. (33); peer:
//! `/work/shared/peers/xcorr_peer.py --n 200`, numpy rfft2: means, norms, two forward
//! transforms, one inverse, arg-max) and one pseudo-ECG sample at the default two
//! electrodes on the deformed tissue.

mod aligned;

use std::hint::black_box;

use cardiomech::analysis::{Correlation, Correlator};
use cardiomech::conduction::{Conductivity, FibreField};
use cardiomech::measure::{Placement, PseudoEcg};
use cardiomech::study::Output;
use cardiomech::transfer::Deformation;
use cardiomech::Grid;
use criterion::{criterion_group, criterion_main, Criterion};

/// A smooth map and the same map moved by (17, -23) nodes with 10 % noise, as the peer.
fn test_pair(grid: &Grid) -> (Vec<f64>, Vec<f64>) {
    // periodic on the 200 x 200 torus, no translational symmetry
    let q = 2.0 * std::f64::consts::PI / 200.0;
    let smooth = |x: f64, y: f64| {
        (3.0 * q * x + 0.3).sin() * (2.0 * q * y).cos() + 0.5 * (q * (5.0 * x - 4.0 * y)).sin()
    };
    let reference = grid.sample(smooth);
    let noise = |x: f64, y: f64| ((12.9898 * x + 78.233 * y).sin() * 43758.5453).fract();
    let frame = grid.sample(|x, y| smooth(x - 17.0, y + 23.0) + 0.1 * noise(x, y));
    (reference, frame)
}

fn correlation(c: &mut Criterion) {
    let grid = Grid::paper_electrical();
    let (reference, frame) = test_pair(&grid);
    for definition in [Correlation::Paper, Correlation::MeanRemoved] {
        let mut correlator = Correlator::try_new(&grid, &reference, definition).unwrap();
        let peak = correlator.correlate(&frame).unwrap();
        assert_eq!((peak.shift_x, peak.shift_y), (-17, 23));
        c.bench_function(&format!("correlate 200x200 {}", definition.label()), |b| {
            b.iter(|| correlator.correlate(black_box(&frame)).unwrap())
        });
    }
}

/// `phi` at `[output]`'s default electrodes (the paper's conductivity) for the test
/// frame on a sheet moved by `u = (2.5, -1.25)` (`F = I`): the deformed path of every
/// sample of a coupled run.
fn pseudo_ecg(c: &mut Criterion) {
    let grid = Grid::paper_electrical();
    let (_, frame) = test_pair(&grid);
    let electrodes = Output::default().electrodes;
    let conductivity = Conductivity::default();
    let mut ecg = PseudoEcg::try_new(grid, electrodes, conductivity, FibreField::paper()).unwrap();
    let identity = Deformation::identity(grid);
    let displacement: Vec<f64> = (0..grid.len()).flat_map(|_| [2.5, -1.25]).collect();
    let placement = Placement::Deformed {
        deformation: &identity,
        displacement: &displacement,
    };
    c.bench_function("pseudo-ecg 200x200 deformed, 2 electrodes", |b| {
        b.iter(|| ecg.potentials(black_box(&frame), placement).unwrap())
    });
}

criterion_group!(benches, correlation, pseudo_ecg);
criterion_main!(benches);
