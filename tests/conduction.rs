//! Conduction in the deformed configuration: `K = J F^-1 D F^-T` against closed forms.

use approx::assert_relative_eq;
use cardiomech::conduction::{Conductivity, DeformedConduction, FibreField};
use cardiomech::constitutive::{Mat2, Vec2};
use cardiomech::fd::{ConstantDiagonal, DiffusionOperator, SymmetricTensor, TensorDiffusion};
use cardiomech::transfer::{Deformation, Transfer};
use cardiomech::Grid;

const FIXED: Conductivity = Conductivity::Fixed { dxx: 2.0, dyy: 1.0 };
const ALIGNED: Conductivity = Conductivity::FibreAligned {
    fibre: 2.0,
    transverse: 0.5,
};

fn assert_tensor(k: SymmetricTensor, xx: f64, yy: f64, xy: f64) {
    assert_relative_eq!(k.xx, xx, epsilon = 1e-14, max_relative = 1e-13);
    assert_relative_eq!(k.yy, yy, epsilon = 1e-14, max_relative = 1e-13);
    assert_relative_eq!(k.xy, xy, epsilon = 1e-14, max_relative = 1e-13);
}

fn rotation(angle: f64) -> Mat2 {
    let (s, c) = angle.sin_cos();
    Mat2::new(c, -s, s, c)
}

#[test]
fn identity_gives_the_plain_tensor() {
    let n = Vec2::new(0.6, 0.8);
    assert_tensor(FIXED.pulled_back(&Mat2::identity(), &n), 2.0, 1.0, 0.0);
    // d_t I + (d_f - d_t) n n^T
    assert_tensor(
        ALIGNED.pulled_back(&Mat2::identity(), &n),
        0.5 + 1.5 * 0.36,
        0.5 + 1.5 * 0.64,
        1.5 * 0.48,
    );
}

#[test]
fn stretch_and_shear_give_the_analytic_pull_back() {
    let n = Vec2::new(1.0, 0.0);
    // F = diag(l1, l2): K = J diag(dxx / l1^2, dyy / l2^2)
    let (l1, l2) = (1.1, 0.95);
    let stretch = Mat2::new(l1, 0.0, 0.0, l2);
    assert_tensor(FIXED.pulled_back(&stretch, &n), 2.0 * l2 / l1, l1 / l2, 0.0);
    // fibre-aligned, fibre stretch: K = J (d_t C^-1 + (d_f - d_t) n n^T / l1^2)
    assert_tensor(
        ALIGNED.pulled_back(&stretch, &n),
        2.0 * l2 / l1,
        0.5 * l1 / l2,
        0.0,
    );
    // simple shear F = [[1, s], [0, 1]]: J = 1, K = F^-1 D F^-T
    let s = 0.2;
    let shear = Mat2::new(1.0, s, 0.0, 1.0);
    assert_tensor(FIXED.pulled_back(&shear, &n), 2.0 + s * s, 1.0, -s);
    // the same through nalgebra's inverse
    let finv = shear.try_inverse().unwrap();
    let k = finv * Mat2::new(2.0, 0.0, 0.0, 1.0) * finv.transpose();
    assert_tensor(
        FIXED.pulled_back(&shear, &n),
        k[(0, 0)],
        k[(1, 1)],
        k[(0, 1)],
    );
}

#[test]
fn rotation_gives_r_transpose_d_r_and_fibres_co_rotate() {
    let n = Vec2::new(0.6, 0.8);
    for angle in [0.3, 1.2, -2.5] {
        let r = rotation(angle);
        let k = r.transpose() * Mat2::new(2.0, 0.0, 0.0, 1.0) * r;
        assert_tensor(FIXED.pulled_back(&r, &n), k[(0, 0)], k[(1, 1)], k[(0, 1)]);
        // fibre-aligned conduction is frame indifferent: K(R) = K(I)
        let k0 = ALIGNED.pulled_back(&Mat2::identity(), &n);
        assert_tensor(ALIGNED.pulled_back(&r, &n), k0.xx, k0.yy, k0.xy);
    }
}

#[test]
fn rigid_operator_is_the_five_point_laplacian() {
    let grid = Grid::try_new(12, 8, 1.0, [0.0, 0.0]).unwrap();
    let cond = DeformedConduction::try_new(grid, FIXED, FibreField::default()).unwrap();
    let op = cond.rigid_operator().unwrap();
    let five = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
    let v = grid.sample(|x, y| (0.7 * x).sin() * (1.3 * y + 0.2).cos() + 0.1 * x * y);
    let (mut a, mut b) = (grid.zeros(), grid.zeros());
    op.apply(&v, &mut a);
    five.apply(&v, &mut b);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-13);
    }
}

#[test]
fn fill_matches_the_nodal_tensor_and_does_not_depend_on_history() {
    // 40 rows: the refill works in blocks of 16 rows, so three blocks, one short
    let grid = Grid::try_new(24, 40, 1.0, [-12.0, -20.0]).unwrap();
    let mut t = Transfer::with_defaults(grid, 4).unwrap();
    let coarse = *t.coarse();
    let ux = coarse.sample(|x, y| 0.4 * (x * 0.3).sin() * (y * 0.5).cos());
    let uy = coarse.sample(|x, y| 0.3 * (x * 0.3 + y * 0.5).cos());
    let fibres = FibreField::from_angle(&grid, |x, y| 0.1 * x + 0.05 * y).unwrap();
    let mut def = Deformation::identity(grid);
    t.prolong_displacement(&ux, &uy, &fibres, &mut def).unwrap();
    for model in [FIXED, ALIGNED] {
        let cond = DeformedConduction::try_new(grid, model, fibres.clone()).unwrap();
        let mut op = cond.rigid_operator().unwrap();
        cond.fill(&def, &mut op).unwrap();
        let k: Vec<SymmetricTensor> = (0..grid.len())
            .map(|n| model.pulled_back(&def.at(n), &fibres.at(n)))
            .collect();
        let comp = |f: fn(&SymmetricTensor) -> f64| k.iter().map(f).collect::<Vec<_>>();
        let reference =
            TensorDiffusion::from_nodal(grid, &comp(|k| k.xx), &comp(|k| k.yy), &comp(|k| k.xy))
                .unwrap();
        assert_eq!(op, reference);
        assert_eq!(cond.operator(&def).unwrap(), reference);
    }
}

#[test]
fn rejects_bad_input() {
    let grid = Grid::try_new(8, 8, 1.0, [0.0, 0.0]).unwrap();
    let bad = Conductivity::Fixed { dxx: 0.0, dyy: 1.0 };
    assert!(DeformedConduction::try_new(grid, bad, FibreField::default()).is_err());
    assert!(FibreField::uniform(Vec2::zeros()).is_err());
    let other = Grid::try_new(8, 12, 1.0, [0.0, 0.0]).unwrap();
    let nodal = FibreField::from_angle(&other, |_, _| 0.0).unwrap();
    assert!(DeformedConduction::try_new(grid, FIXED, nodal).is_err());
    // an inverted deformation (F = -I locally is J = 1; use a reflection, J = -1)
    let mut t = Transfer::with_defaults(grid, 2).unwrap();
    let coarse = *t.coarse();
    let ux = coarse.sample(|x, _| -2.0 * x); // F11 = -1 away from the seam
    let mut def = Deformation::identity(grid);
    t.prolong_displacement(&ux, &coarse.zeros(), &FibreField::default(), &mut def)
        .unwrap();
    let cond = DeformedConduction::try_new(grid, FIXED, FibreField::default()).unwrap();
    let mut op = cond.rigid_operator().unwrap();
    let before = op.clone();
    // the error gives J at the first inverted node (rows are checked in parallel)
    let first = def.jacobian().iter().position(|&j| j <= 0.0).unwrap();
    match cond.fill(&def, &mut op) {
        Err(cardiomech::Error::InvalidParameter { value, .. }) => {
            assert_eq!(value, def.jacobian()[first]);
        }
        other => panic!("expected an inverted-deformation error, got {other:?}"),
    }
    assert_eq!(op, before);
}

#[test]
fn conductivity_round_trips_through_toml() {
    for model in [FIXED, ALIGNED] {
        let text = toml::to_string(&model).unwrap();
        assert_eq!(toml::from_str::<Conductivity>(&text).unwrap(), model);
    }
    let parsed: Conductivity =
        toml::from_str("kind = \"fibre-aligned\"\nfibre = 3.0\ntransverse = 1.0").unwrap();
    assert_eq!(
        parsed,
        Conductivity::FibreAligned {
            fibre: 3.0,
            transverse: 1.0
        }
    );
    assert_eq!(Conductivity::default(), FIXED);
}
