//! The pseudo-ECG against its closed form for uniform fronts, and the deformed
//! configuration against the reference one of a moved or stretched sheet.

mod common;

use cardiomech::conduction::{Conductivity, FibreField};
use cardiomech::grid::Grid;
use cardiomech::measure::{Placement, PseudoEcg};
use cardiomech::transfer::Deformation;

const DXX: f64 = 2.0;

/// `∫_{y0}^{y1} dy / (c + (y - ey)^2)^{3/2}`.
fn line_integral(c: f64, y0: f64, y1: f64, ey: f64) -> f64 {
    let f = |y: f64| (y - ey) / (c * (c + (y - ey).powi(2)).sqrt());
    f(y1) - f(y0)
}

/// `phi` of the band `V = (tanh((X - x1) / w) - tanh((X - x2) / w)) / 2` spanning the
/// sheet in Y. A sharp front at `x` gives `D_xx a I(a)`, `a = x - ex`, `I` the line
/// integral of `1 / r^3` along it (from `grad V = delta(X - x) e_x`); the smooth front is
/// that closed form averaged over `dV/dX = sech^2((X - x) / w) / (2 w)`, by Simpson's rule
/// on 4000 panels over `|X - x| < 12 w`.
fn band_truth(e: [f64; 3], x1: f64, x2: f64, w: f64, y0: f64, y1: f64) -> f64 {
    let sharp = |x: f64| {
        let a = x - e[0];
        DXX * a * line_integral(a * a + e[2] * e[2], y0, y1, e[1])
    };
    let smooth = |x: f64| {
        let (n, half) = (4000, 12.0 * w);
        let step = 2.0 * half / n as f64;
        (0..=n)
            .map(|k| {
                let s = -half + k as f64 * step;
                let weight = if k == 0 || k == n {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                weight * sharp(x + s) / (2.0 * w * (s / w).cosh().powi(2))
            })
            .sum::<f64>()
            * step
            / 3.0
    };
    smooth(x1) - smooth(x2)
}

fn band(grid: &Grid, x1: f64, x2: f64, width: f64) -> Vec<f64> {
    grid.sample(|x, _| 0.5 * (((x - x1) / width).tanh() - ((x - x2) / width).tanh()))
}

fn ecg(grid: Grid, electrodes: Vec<[f64; 3]>) -> PseudoEcg {
    let conductivity = Conductivity::Fixed { dxx: DXX, dyy: 1.0 };
    PseudoEcg::try_new(grid, electrodes, conductivity, FibreField::paper()).unwrap()
}

#[test]
fn the_ecg_of_a_band_converges_to_the_closed_form_of_its_fronts() {
    let electrodes = vec![[0.0, 0.0, 10.0], [-17.0, 6.0, 5.0], [30.0, -25.0, 20.0]];
    let (x1, x2, width) = (-12.3, 8.9, 1.0);
    let mut errors = Vec::new();
    for h in [1.0, 0.5, 0.25] {
        let n = (100.0 / h) as usize;
        let grid = Grid::try_new(n, n, h, [-50.0, -50.0]).unwrap();
        let v = band(&grid, x1, x2, width);
        let phi = ecg(grid, electrodes.clone())
            .potentials(&v, Placement::Reference)
            .unwrap();
        let worst = electrodes
            .iter()
            .zip(&phi)
            .map(|(e, p)| {
                let truth = band_truth(*e, x1, x2, width, -50.0, 50.0);
                ((p - truth) / truth).abs()
            })
            .fold(0.0, f64::max);
        errors.push(worst);
    }
    // centred differences and the nodal quadrature: second order
    assert!(errors[2] < 1e-3, "{errors:?}");
    for w in errors.windows(2) {
        assert!(w[1] < 0.35 * w[0], "not second order: {errors:?}");
    }
}

#[test]
fn a_translated_sheet_records_what_the_reference_one_records_at_the_moved_electrode() {
    let grid = Grid::try_new(80, 64, 1.0, [-40.0, -32.0]).unwrap();
    let v = grid.sample(|x, y| (-((x - 3.0).powi(2) + (y + 5.0).powi(2)) / 60.0).exp());
    let u = [2.5, -1.25];
    let e = [4.0, 7.0, 6.0];
    let displacement: Vec<f64> = (0..grid.len()).flat_map(|_| u).collect();
    let identity = Deformation::identity(grid);
    let deformed = Placement::Deformed {
        deformation: &identity,
        displacement: &displacement,
    };
    let moved = ecg(grid, vec![e]).potentials(&v, deformed).unwrap()[0];
    let reference = ecg(grid, vec![[e[0] - u[0], e[1] - u[1], e[2]]])
        .potentials(&v, Placement::Reference)
        .unwrap()[0];
    assert!(
        (moved - reference).abs() <= 1e-12 * reference.abs(),
        "{moved} {reference}"
    );
}

#[test]
fn a_uniformly_stretched_sheet_records_what_a_larger_grid_records() {
    // x = lambda X: the deformed sheet is the reference sheet of a grid of spacing
    // lambda h carrying the same nodal values
    let lambda = 1.3;
    let grid = Grid::try_new(64, 64, 1.0, [-32.0, -32.0]).unwrap();
    let v = band(&grid, -10.0, 7.0, 1.5);
    let displacement: Vec<f64> = (0..grid.len())
        .flat_map(|k| {
            let (i, j) = grid.ij(k);
            let [x, y] = grid.coords(i, j);
            [(lambda - 1.0) * x, (lambda - 1.0) * y]
        })
        .collect();
    let stretch = common::uniform_deformation(grid, [lambda, 0.0, 0.0, lambda]);
    let electrodes = vec![[0.0, 0.0, 8.0], [20.0, -10.0, 4.0]];
    let deformed = Placement::Deformed {
        deformation: &stretch,
        displacement: &displacement,
    };
    let phi = ecg(grid, electrodes.clone())
        .potentials(&v, deformed)
        .unwrap();
    let large = Grid::try_new(64, 64, lambda, [-32.0 * lambda, -32.0 * lambda]).unwrap();
    let expected = ecg(large, electrodes)
        .potentials(&v, Placement::Reference)
        .unwrap();
    for (p, q) in phi.iter().zip(&expected) {
        assert!((p - q).abs() <= 1e-10 * q.abs(), "{p} {q}");
    }
}

#[test]
fn electrodes_on_or_below_the_sheet_are_refused() {
    let grid = Grid::try_new(8, 8, 1.0, [0.0, 0.0]).unwrap();
    let conductivity = Conductivity::default();
    for e in [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [f64::NAN, 0.0, 1.0]] {
        let err = PseudoEcg::try_new(grid, vec![e], conductivity, FibreField::paper())
            .unwrap_err()
            .to_string();
        assert!(err.contains("electrodes"), "{err}");
    }
}

#[test]
fn the_ecg_has_the_same_bits_on_any_thread_count_and_after_another_placement() {
    // rows reuse the scratch of their parallel task: a value left from another row or
    // another placement would show as a thread-count dependence or a changed sample
    let grid = Grid::try_new(72, 40, 1.0, [-36.0, -20.0]).unwrap();
    let v = grid.sample(|x, y| (-((x - 3.0).powi(2) + (y + 5.0).powi(2)) / 60.0).exp());
    let displacement: Vec<f64> = (0..grid.len())
        .flat_map(|k| {
            let (i, j) = grid.ij(k);
            [0.3 * (0.4 * i as f64).sin(), 0.2 * (0.3 * j as f64).cos()]
        })
        .collect();
    let shear = common::uniform_deformation(grid, [1.0, 0.1, 0.0, 1.05]);
    let deformed = Placement::Deformed {
        deformation: &shear,
        displacement: &displacement,
    };
    let electrodes = vec![[0.0, 0.0, 8.0], [20.0, -10.0, 4.0]];
    let samples = |threads| {
        common::in_pool(threads, || {
            let mut e = ecg(grid, electrodes.clone());
            let moved = e.potentials(&v, deformed).unwrap();
            (moved, e.potentials(&v, Placement::Reference).unwrap())
        })
    };
    let fresh = ecg(grid, electrodes.clone())
        .potentials(&v, Placement::Reference)
        .unwrap();
    let one = samples(1);
    assert_eq!(one.1, fresh, "a reference sample after a deformed one");
    assert_ne!(one.0, one.1, "the deformed sample must differ");
    for threads in [2, 3] {
        assert_eq!(samples(threads), one, "{threads} threads");
    }
}
