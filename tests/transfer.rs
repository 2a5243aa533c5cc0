//! Grid transfer: measured orders of restriction, prolongation and of the prolonged
//! deformation (`F`, `J`, `Ic`), refining both grids together (factor 4, as the paper).
//! `cargo test --test transfer -- --nocapture` prints the tables.

mod fd_support;

use std::f64::consts::PI;

use cardiomech::conduction::FibreField;
use cardiomech::constitutive::Vec2;
use cardiomech::transfer::{Deformation, Interpolation, Restriction, Transfer};
use cardiomech::Grid;
use fd_support::{max_abs_diff, report};

const LX: f64 = 10.0;
const LY: f64 = 8.0;
const FACTOR: usize = 4;
/// Fine grids of 5m x 4m nodes: coarse grids of 10 x 8 ... 80 x 64 nodes.
const REFINEMENTS: [usize; 4] = [8, 16, 32, 64];

fn fine_grid(m: usize) -> Grid {
    Grid::try_new(5 * m, 4 * m, LX / (5 * m) as f64, [-LX / 2.0, -LY / 2.0]).unwrap()
}

fn smooth(x: f64, y: f64) -> f64 {
    (2.0 * PI * x / LX + 0.3).sin() * (2.0 * PI * y / LY).cos()
        + 0.5 * (2.0 * PI * (x / LX + y / LY)).cos()
}

fn transfer(m: usize, r: Restriction, i: Interpolation) -> Transfer {
    Transfer::try_new(fine_grid(m), FACTOR, r, i).unwrap()
}

#[test]
fn full_weighting_is_second_order_and_conserves_the_mean() {
    let (mut hs, mut errs) = (vec![], vec![]);
    for m in REFINEMENTS {
        let mut t = transfer(m, Restriction::FullWeighting, Interpolation::Linear);
        let (fine, coarse) = (*t.fine(), *t.coarse());
        let v = fine.sample(smooth);
        let mut vc = coarse.zeros();
        t.restrict(&v, &mut vc).unwrap();
        hs.push(coarse.h());
        errs.push(max_abs_diff(&vc, &coarse.sample(smooth)));
        let mean = |f: &[f64]| f.iter().sum::<f64>() / f.len() as f64;
        assert!((mean(&v) - mean(&vc)).abs() < 1e-14);
    }
    let order = report("restriction (full weighting)", &hs, &errs);
    assert!((1.9..2.2).contains(&order), "order {order}");
}

#[test]
fn injection_is_exact_at_the_coarse_nodes() {
    let mut t = transfer(8, Restriction::Injection, Interpolation::Linear);
    let v = t.fine().sample(smooth);
    let mut vc = t.coarse().zeros();
    t.restrict(&v, &mut vc).unwrap();
    assert_eq!(vc, t.coarse().sample(smooth));
}

fn prolongation_order(kind: Interpolation) -> f64 {
    let (mut hs, mut errs) = (vec![], vec![]);
    for m in REFINEMENTS {
        let mut t = transfer(m, Restriction::FullWeighting, kind);
        let (fine, coarse) = (*t.fine(), *t.coarse());
        let vc = coarse.sample(smooth);
        let mut v = fine.zeros();
        t.prolong(&vc, &mut v).unwrap();
        // interpolation: coincident nodes reproduced exactly
        for jc in 0..coarse.ny() {
            for ic in 0..coarse.nx() {
                let a = v[fine.idx(FACTOR * ic, FACTOR * jc)];
                assert!((a - vc[coarse.idx(ic, jc)]).abs() < 1e-14);
            }
        }
        hs.push(coarse.h());
        errs.push(max_abs_diff(&v, &fine.sample(smooth)));
    }
    report(&format!("prolongation ({kind:?})"), &hs, &errs)
}

#[test]
fn linear_prolongation_is_second_order() {
    let order = prolongation_order(Interpolation::Linear);
    assert!((1.9..2.2).contains(&order), "order {order}");
}

#[test]
fn cubic_prolongation_is_fourth_order() {
    let order = prolongation_order(Interpolation::Cubic);
    assert!((3.8..4.3).contains(&order), "order {order}");
}

/// A smooth periodic displacement `u = (a sin(px) cos(qy), b cos(px + qy))`, with
/// `Grad u`.
fn displacement(x: f64, y: f64) -> ([f64; 2], [[f64; 2]; 2]) {
    let (p, q) = (2.0 * PI / LX, 2.0 * PI / LY);
    let (a, b) = (0.3, 0.2);
    let u = [a * (p * x).sin() * (q * y).cos(), b * (p * x + q * y).cos()];
    let grad = [
        [
            a * p * (p * x).cos() * (q * y).cos(),
            -a * q * (p * x).sin() * (q * y).sin(),
        ],
        [
            -b * p * (p * x + q * y).sin(),
            -b * q * (p * x + q * y).sin(),
        ],
    ];
    (u, grad)
}

#[test]
fn prolonged_deformation_is_second_order() {
    let fibre = Vec2::new(0.8, 0.6);
    let (mut hs, mut ef, mut ej, mut eic) = (vec![], vec![], vec![], vec![]);
    for kind in [Interpolation::Linear, Interpolation::Cubic] {
        hs.clear();
        ef.clear();
        ej.clear();
        eic.clear();
        for m in REFINEMENTS {
            let mut t = transfer(m, Restriction::FullWeighting, kind);
            let (fine, coarse) = (*t.fine(), *t.coarse());
            let ux = coarse.sample(|x, y| displacement(x, y).0[0]);
            let uy = coarse.sample(|x, y| displacement(x, y).0[1]);
            let fibres = FibreField::uniform(fibre).unwrap();
            let mut def = Deformation::identity(fine);
            t.prolong_displacement(&ux, &uy, &fibres, &mut def).unwrap();
            let exact_f = |r: usize, c: usize| {
                fine.sample(move |x, y| displacement(x, y).1[r][c] + if r == c { 1.0 } else { 0.0 })
            };
            let f_err = (0..4)
                .map(|k| max_abs_diff(def.component(k / 2, k % 2), &exact_f(k / 2, k % 2)))
                .fold(0.0, f64::max);
            let (f11, f12, f21, f22) = (exact_f(0, 0), exact_f(0, 1), exact_f(1, 0), exact_f(1, 1));
            let j: Vec<f64> = (0..fine.len())
                .map(|n| f11[n] * f22[n] - f12[n] * f21[n])
                .collect();
            let ic: Vec<f64> = (0..fine.len())
                .map(|n| {
                    let (a, b) = (
                        f11[n] * fibre.x + f12[n] * fibre.y,
                        f21[n] * fibre.x + f22[n] * fibre.y,
                    );
                    a * a + b * b
                })
                .collect();
            hs.push(coarse.h());
            ef.push(f_err);
            ej.push(max_abs_diff(def.jacobian(), &j));
            eic.push(max_abs_diff(def.fibre_invariant(), &ic));
        }
        for (what, e) in [("F", &ef), ("J", &ej), ("Ic", &eic)] {
            let order = report(&format!("prolonged {what} from u ({kind:?})"), &hs, e);
            assert!((1.9..2.3).contains(&order), "{what}: order {order}");
        }
    }
}

#[test]
fn zero_displacement_gives_the_identity() {
    let mut t = Transfer::with_defaults(Grid::paper_electrical(), 4).unwrap();
    let (fine, coarse) = (*t.fine(), *t.coarse());
    assert_eq!((coarse.nx(), coarse.h()), (50, 4.0));
    let mut def = Deformation::identity(fine);
    let zero = coarse.zeros();
    t.prolong_displacement(&zero, &zero, &FibreField::default(), &mut def)
        .unwrap();
    assert_eq!(def, Deformation::identity(fine));
    assert_eq!(def.area_change(), (0.0, 0.0));
}

#[test]
fn rejects_bad_shapes() {
    assert!(Transfer::with_defaults(fine_grid(8), 3).is_err());
    let mut t = transfer(8, Restriction::FullWeighting, Interpolation::Linear);
    let (fine, coarse) = (*t.fine(), *t.coarse());
    let mut out = coarse.zeros();
    assert!(t.restrict(&coarse.zeros(), &mut out).is_err());
    let mut def = Deformation::identity(coarse);
    let z = coarse.zeros();
    assert!(t
        .prolong_displacement(&z, &z, &FibreField::default(), &mut def)
        .is_err());
    let mut def = Deformation::identity(fine);
    assert!(t
        .prolong_displacement(&z[1..], &z, &FibreField::default(), &mut def)
        .is_err());
    let nodal = FibreField::from_angle(&coarse, |_, _| 0.0).unwrap();
    assert!(t.prolong_displacement(&z, &z, &nodal, &mut def).is_err());
}
