//! Finite-difference operators: conservation, symmetry, negative semi-definiteness,
//! reduction to the 5-point stencil, and measured second-order convergence on smooth
//! periodic manufactured fields. `cargo test --test fd -- --nocapture` prints the orders.

mod fd_support;

use std::f64::consts::PI;

use cardiomech::fd::{
    divergence, gradient, ConstantDiagonal, DiffusionOperator, SymmetricTensor, TensorDiffusion,
};
use cardiomech::{Error, Grid};
use fd_support::{max_abs_diff, report, XorShift};

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn apply(op: &impl DiffusionOperator, v: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; v.len()];
    op.apply(v, &mut out);
    out
}

/// A random SPD tensor `R diag(l1, l2) R^T` with eigenvalues in `[0.01, 3)`.
fn random_spd(rng: &mut XorShift) -> SymmetricTensor {
    let (l1, l2) = (rng.range(0.01, 3.0), rng.range(0.01, 3.0));
    let (s, c) = rng.range(0.0, PI).sin_cos();
    SymmetricTensor {
        xx: l1 * c * c + l2 * s * s,
        yy: l1 * s * s + l2 * c * c,
        xy: (l1 - l2) * c * s,
    }
}

/// `(kxx, kyy, kxy)` fields of random SPD tensors.
fn random_tensor_field(rng: &mut XorShift, n: usize) -> [Vec<f64>; 3] {
    let mut k = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for _ in 0..n {
        let t = random_spd(rng);
        k[0].push(t.xx);
        k[1].push(t.yy);
        k[2].push(t.xy);
    }
    k
}

fn random_operators(rng: &mut XorShift, grid: Grid) -> Vec<TensorDiffusion> {
    let [a, b, c] = random_tensor_field(rng, grid.len());
    let [d, e, f] = random_tensor_field(rng, grid.len());
    vec![
        TensorDiffusion::from_nodal(grid, &a, &b, &c).unwrap(),
        TensorDiffusion::from_corners(grid, &d, &e, &f).unwrap(),
    ]
}

#[test]
fn annihilates_constants_and_conserves() {
    let mut rng = XorShift::new(7);
    let grid = Grid::try_new(13, 10, 0.7, [1.0, -2.0]).unwrap();
    for op in random_operators(&mut rng, grid) {
        let lc = apply(&op, &vec![3.25; grid.len()]);
        assert!(lc.iter().all(|x| x.abs() < 1e-13), "L 1 != 0");
        for _ in 0..5 {
            let v = rng.field(grid.len());
            let lv = apply(&op, &v);
            let scale: f64 = lv.iter().map(|x| x.abs()).sum();
            assert!(lv.iter().sum::<f64>().abs() < 1e-14 * scale.max(1.0));
        }
    }
}

#[test]
fn symmetric_negative_semi_definite() {
    let mut rng = XorShift::new(11);
    let grid = Grid::try_new(12, 9, 1.3, [0.0, 0.0]).unwrap();
    for op in random_operators(&mut rng, grid) {
        for _ in 0..10 {
            let u = rng.field(grid.len());
            let v = rng.field(grid.len());
            let (lu, lv) = (apply(&op, &u), apply(&op, &v));
            let (a, b) = (dot(&u, &lv), dot(&lu, &v));
            assert!(
                (a - b).abs() <= 1e-13 * (a.abs() + b.abs()).max(1.0),
                "{a} vs {b}"
            );
            assert!(dot(&v, &lv) <= 0.0);
        }
    }
    // a rank-one (semi-definite) tensor field: still NSD
    let n = grid.len();
    let k = [vec![1.0; n], vec![4.0; n], vec![2.0; n]];
    let op = TensorDiffusion::from_corners(grid, &k[0], &k[1], &k[2]).unwrap();
    for _ in 0..10 {
        let v = rng.field(n);
        assert!(dot(&v, &apply(&op, &v)) <= 1e-13);
    }
}

/// `<u, L v> = -B(u, v)` with `B` the bilinear form of the energy `Q` of the docs,
/// evaluated here from its definition (faces and corner gradients), independently of the
/// 9-point weights used by the operator.
#[test]
fn is_minus_the_gradient_of_the_discrete_energy() {
    let mut rng = XorShift::new(5);
    // one block of rows, and 37 rows: blocks of 16 rows, the last one short
    for grid in [
        Grid::try_new(7, 6, 0.9, [0.0, 0.0]).unwrap(),
        Grid::try_new(5, 37, 0.9, [0.0, 0.0]).unwrap(),
    ] {
        check_energy_identity(&mut rng, grid);
    }
}

fn check_energy_identity(rng: &mut XorShift, grid: Grid) {
    let [kxx, kyy, kxy] = random_tensor_field(rng, grid.len());
    let op = TensorDiffusion::from_corners(grid, &kxx, &kyy, &kxy).unwrap();
    let h = grid.h();
    let bilinear = |u: &[f64], v: &[f64]| {
        let mut b = 0.0;
        for j in 0..grid.ny() {
            for i in 0..grid.nx() {
                let at = |f: &[f64], di: isize, dj: isize| {
                    f[grid.wrap(i as isize + di, j as isize + dj)]
                };
                let c = grid.idx(i, j);
                // X face (i+1/2, j): corners (i, j) and (i, j-1)
                let kx = 0.5 * (kxx[c] + at(&kxx, 0, -1));
                b += kx * (at(u, 1, 0) - at(u, 0, 0)) * (at(v, 1, 0) - at(v, 0, 0)) / (h * h);
                // Y face (i, j+1/2): corners (i, j) and (i-1, j)
                let ky = 0.5 * (kyy[c] + at(&kyy, -1, 0));
                b += ky * (at(u, 0, 1) - at(u, 0, 0)) * (at(v, 0, 1) - at(v, 0, 0)) / (h * h);
                // corner (i+1/2, j+1/2)
                let g = |f: &[f64]| {
                    let gx = (at(f, 1, 0) - at(f, 0, 0) + at(f, 1, 1) - at(f, 0, 1)) / (2.0 * h);
                    let gy = (at(f, 0, 1) - at(f, 0, 0) + at(f, 1, 1) - at(f, 1, 0)) / (2.0 * h);
                    (gx, gy)
                };
                let ((ux, uy), (vx, vy)) = (g(u), g(v));
                b += kxy[c] * (ux * vy + uy * vx);
            }
        }
        b
    };
    for _ in 0..5 {
        let u = rng.field(grid.len());
        let v = rng.field(grid.len());
        let lhs = dot(&u, &apply(&op, &v));
        let rhs = -bilinear(&u, &v);
        assert!(
            (lhs - rhs).abs() < 1e-12 * rhs.abs().max(1.0),
            "{lhs} vs {rhs}"
        );
        assert!(bilinear(&v, &v) >= 0.0);
    }
}

#[test]
fn reduces_to_the_five_point_stencil() {
    let mut rng = XorShift::new(3);
    let grid = Grid::try_new(17, 11, 0.5, [-3.0, 2.0]).unwrap();
    let (dxx, dyy) = (2.0, 1.0);
    let five = ConstantDiagonal::try_new(grid, dxx, dyy).unwrap();
    let n = grid.len();
    let nine = [
        TensorDiffusion::uniform(grid, SymmetricTensor::diagonal(dxx, dyy)).unwrap(),
        TensorDiffusion::from_nodal(grid, &vec![dxx; n], &vec![dyy; n], &vec![0.0; n]).unwrap(),
    ];
    let v = rng.field(n);
    let reference = apply(&five, &v);
    let scale = reference.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    for op in &nine {
        assert!(max_abs_diff(&apply(op, &v), &reference) < 1e-14 * scale);
        assert_eq!(op.spectral_radius_bound(), five.spectral_radius_bound());
    }
}

/// The 5-point stencil over flat spans of rows (`FivePoint::interior`, then
/// `FivePoint::row_ends`) is `apply_row` bit for bit, in both precisions, on grids of
/// 4 to 33 columns, for spans of one row, of several and of every inner row; an
/// interior span that starts and ends inside rows is too, except at the row ends it
/// leaves to `row_ends`. The tensor operator has no such form.
#[test]
fn five_point_spans_are_the_row_stencil_bit_for_bit() {
    fn check<T: cardiomech::Real>(rng: &mut XorShift) {
        for (nx, ny) in [(4, 4), (7, 5), (16, 9), (33, 6)] {
            let grid = Grid::try_new(nx, ny, 0.7, [-1.0, 2.0]).unwrap();
            let op = ConstantDiagonal::try_new(grid, 2.0, 0.6)
                .unwrap()
                .to_precision::<T>();
            let stencil = op.five_point().expect("the 5-point operator says so");
            let v: Vec<T> = rng.field(grid.len()).into_iter().map(T::narrow).collect();
            let mut reference = vec![T::zero(); v.len()];
            op.apply(&v, &mut reference);
            let bits = |x: &T| x.widen().to_bits();
            let same = |a: &[T], b: &[T]| a.iter().map(bits).eq(b.iter().map(bits));
            for rows in [1..2, 1..ny - 1, 2..ny - 1, ny - 2..ny - 1] {
                let span = rows.start * nx..rows.end * nx;
                let mut out = vec![T::nan(); span.len()];
                for (o, x) in out.iter_mut().zip(stencil.interior(&v, span.clone(), nx)) {
                    *o = x;
                }
                stencil.row_ends(&v, rows.clone(), nx, &mut out);
                assert!(same(&out, &reference[span]), "{nx} x {ny}, rows {rows:?}");
            }
            let span = nx + 1..(ny - 1) * nx - 1;
            let values: Vec<T> = stencil.interior(&v, span.clone(), nx).collect();
            for (k, (x, r)) in span.zip(values.iter().zip(&reference[nx + 1..])) {
                let column = k % nx;
                if column != 0 && column != nx - 1 {
                    assert_eq!(bits(x), bits(r), "{nx} x {ny}, node {k}");
                }
            }
        }
    }
    let mut rng = XorShift::new(11);
    check::<f64>(&mut rng);
    check::<f32>(&mut rng);
    let grid = Grid::try_new(8, 8, 1.0, [0.0; 2]).unwrap();
    let tensor = TensorDiffusion::uniform(grid, SymmetricTensor::diagonal(2.0, 1.0)).unwrap();
    assert!(tensor.five_point().is_none());
}

/// Largest eigenvalue of `-L` by power iteration: a lower estimate of the spectral radius.
fn power_iteration(op: &impl DiffusionOperator, rng: &mut XorShift) -> f64 {
    let mut v = rng.field(op.grid().len());
    let mut lambda = 0.0;
    for _ in 0..300 {
        let lv = apply(op, &v);
        let norm = dot(&lv, &lv).sqrt();
        lambda = norm / dot(&v, &v).sqrt();
        v = lv.iter().map(|x| x / norm).collect();
    }
    lambda
}

#[test]
fn gershgorin_bounds_the_spectrum() {
    let mut rng = XorShift::new(19);
    let grid = Grid::try_new(10, 8, 0.8, [0.0, 0.0]).unwrap();
    for op in random_operators(&mut rng, grid) {
        let estimate = power_iteration(&op, &mut rng);
        let bound = op.spectral_radius_bound();
        assert!(
            estimate > 0.0 && estimate <= bound * (1.0 + 1e-12),
            "{estimate} > {bound}"
        );
        assert!((op.stable_dt() - 2.0 / bound).abs() < 1e-15);
    }
}

/// On a grid of several blocks of rows: nodal rows given on demand give the operator of
/// the whole nodal field, and the bound of the blocked refill is the bound of the whole
/// weight field (`to_precision::<f64>` recomputes it row by row from the weights).
#[test]
fn refills_in_blocks_of_rows_like_the_whole_field() {
    let mut rng = XorShift::new(23);
    let grid = Grid::try_new(9, 37, 0.8, [0.0, 0.0]).unwrap();
    let nx = grid.nx();
    for _ in 0..3 {
        let [kxx, kyy, kxy] = random_tensor_field(&mut rng, grid.len());
        let whole = TensorDiffusion::from_nodal(grid, &kxx, &kyy, &kxy).unwrap();
        let by_rows = TensorDiffusion::from_nodal_rows(grid, |j, row| {
            row.xx.copy_from_slice(&kxx[j * nx..(j + 1) * nx]);
            row.yy.copy_from_slice(&kyy[j * nx..(j + 1) * nx]);
            row.xy.copy_from_slice(&kxy[j * nx..(j + 1) * nx]);
        })
        .unwrap();
        assert_eq!(by_rows, whole);
        assert_eq!(whole.to_precision::<f64>(), whole);
        let corners = TensorDiffusion::from_corners(grid, &kxx, &kyy, &kxy).unwrap();
        assert_eq!(corners.to_precision::<f64>(), corners);
    }
}

/// The first invalid corner is reported whichever block of rows it is in.
#[test]
fn reports_the_first_invalid_corner_across_blocks() {
    let grid = Grid::try_new(6, 40, 1.0, [0.0, 0.0]).unwrap();
    let n = grid.len();
    let (ones, zeros) = (vec![1.0; n], vec![0.0; n]);
    let mut op = TensorDiffusion::from_corners(grid, &ones, &ones, &zeros).unwrap();
    let before = op.clone();
    let (early, late) = (grid.idx(2, 3), grid.idx(4, 20));
    for (bad, expected) in [(vec![late], late), (vec![early, late], early)] {
        let mut kxy = zeros.clone();
        for b in bad {
            kxy[b] = 1.5;
        }
        match op.update_from_corners(&ones, &ones, &kxy) {
            Err(Error::NotPositiveSemiDefinite { index, xy, .. }) => {
                assert_eq!((index, xy), (expected, 1.5));
            }
            other => panic!("expected an indefinite corner, got {other:?}"),
        }
        assert_eq!(op, before);
    }
}

#[test]
fn rejects_bad_tensors_and_keeps_the_old_operator() {
    let grid = Grid::try_new(6, 5, 1.0, [0.0, 0.0]).unwrap();
    let n = grid.len();
    let (ones, zeros) = (vec![1.0; n], vec![0.0; n]);
    let mut op = TensorDiffusion::from_nodal(grid, &ones, &ones, &zeros).unwrap();
    let before = op.clone();
    let mut indefinite = zeros.clone();
    indefinite[13] = 1.5; // |Kxy| > sqrt(Kxx Kyy) at corner 13
    let mut nan = ones.clone();
    nan[4] = f64::NAN;
    let mut negative = ones.clone();
    negative[0] = -1.0;
    assert!(matches!(
        op.update_from_corners(&ones, &ones, &indefinite),
        Err(Error::NotPositiveSemiDefinite { index: 13, .. })
    ));
    assert!(op.update_from_nodal(&ones, &nan, &zeros).is_err());
    assert!(op.update_from_corners(&negative, &ones, &zeros).is_err());
    assert!(matches!(
        op.update_from_nodal(&ones[1..], &ones, &zeros),
        Err(Error::ShapeMismatch { .. })
    ));
    assert_eq!(op, before);
    assert!(TensorDiffusion::uniform(
        grid,
        SymmetricTensor {
            xx: 1.0,
            yy: 1.0,
            xy: 2.0
        }
    )
    .is_err());
}

// ---------------------------------------------------------------------------------------
// Manufactured solutions. Domain [-5, 5) x [-4, 4), grids 5m x 4m nodes, h = 2/m.

const LX: f64 = 10.0;
const LY: f64 = 8.0;
const REFINEMENTS: [usize; 4] = [4, 8, 16, 32];

fn manufactured_grid(m: usize) -> Grid {
    Grid::try_new(5 * m, 4 * m, LX / (5 * m) as f64, [-LX / 2.0, -LY / 2.0]).unwrap()
}

/// `v = sin(a x) cos(b y)` and its derivatives `(v, vx, vy, vxx, vyy, vxy)`.
fn v_exact(x: f64, y: f64) -> [f64; 6] {
    let (a, b) = (2.0 * PI / LX, 4.0 * PI / LY);
    let (sa, ca) = (a * x).sin_cos();
    let (sb, cb) = (b * y).sin_cos();
    [
        sa * cb,
        a * ca * cb,
        -b * sa * sb,
        -a * a * sa * cb,
        -b * b * sa * cb,
        -a * b * ca * sb,
    ]
}

/// A smooth SPD tensor field with off-diagonal terms: `(K, dKxx/dx, dKxy/dx, dKxy/dy,
/// dKyy/dy)`.
fn k_exact(x: f64, y: f64) -> (SymmetricTensor, [f64; 4]) {
    let (p, q) = (2.0 * PI / LX, 2.0 * PI / LY);
    let k = SymmetricTensor {
        xx: 2.0 + 0.5 * (p * x).cos() * (q * y).sin(),
        yy: 1.0 + 0.3 * (p * x + q * y).sin(),
        xy: 0.4 * (p * x - q * y).cos(),
    };
    let d = [
        -0.5 * p * (p * x).sin() * (q * y).sin(),
        -0.4 * p * (p * x - q * y).sin(),
        0.4 * q * (p * x - q * y).sin(),
        0.3 * q * (p * x + q * y).cos(),
    ];
    (k, d)
}

/// Exact `Div(K Grad v)`.
fn div_k_grad_v(x: f64, y: f64) -> f64 {
    let [_, vx, vy, vxx, vyy, vxy] = v_exact(x, y);
    let (k, [kxx_x, kxy_x, kxy_y, kyy_y]) = k_exact(x, y);
    // d/dx (Kxx vx + Kxy vy) + d/dy (Kxy vx + Kyy vy)
    kxx_x * vx
        + k.xx * vxx
        + kxy_x * vy
        + k.xy * vxy
        + kxy_y * vx
        + k.xy * vxy
        + kyy_y * vy
        + k.yy * vyy
}

fn tensor_convergence(corner_sampled: bool) -> f64 {
    let (mut hs, mut errs) = (vec![], vec![]);
    for m in REFINEMENTS {
        let g = manufactured_grid(m);
        let shift = if corner_sampled { 0.5 * g.h() } else { 0.0 };
        let comp =
            |c: fn(&SymmetricTensor) -> f64| g.sample(|x, y| c(&k_exact(x + shift, y + shift).0));
        let (kxx, kyy, kxy) = (comp(|k| k.xx), comp(|k| k.yy), comp(|k| k.xy));
        let op = if corner_sampled {
            TensorDiffusion::from_corners(g, &kxx, &kyy, &kxy)
        } else {
            TensorDiffusion::from_nodal(g, &kxx, &kyy, &kxy)
        }
        .unwrap();
        let lv = apply(&op, &g.sample(|x, y| v_exact(x, y)[0]));
        hs.push(g.h());
        errs.push(max_abs_diff(&lv, &g.sample(div_k_grad_v)));
    }
    let what = if corner_sampled {
        "Div(K Grad v), K at corners"
    } else {
        "Div(K Grad v), K at nodes"
    };
    report(what, &hs, &errs)
}

#[test]
fn tensor_diffusion_is_second_order() {
    for corner_sampled in [false, true] {
        let order = tensor_convergence(corner_sampled);
        assert!((1.9..2.2).contains(&order), "order {order}");
    }
}

#[test]
fn gradient_and_divergence_are_second_order() {
    let (mut hs, mut eg, mut ed) = (vec![], vec![], vec![]);
    for m in REFINEMENTS {
        let g = manufactured_grid(m);
        let v = g.sample(|x, y| v_exact(x, y)[0]);
        let (mut gx, mut gy) = (g.zeros(), g.zeros());
        gradient(&g, &v, &mut gx, &mut gy).unwrap();
        let ex = max_abs_diff(&gx, &g.sample(|x, y| v_exact(x, y)[1]));
        let ey = max_abs_diff(&gy, &g.sample(|x, y| v_exact(x, y)[2]));
        // divergence of the flux K Grad v, with exact nodal flux
        let fx = g.sample(|x, y| {
            let ([_, vx, vy, ..], k) = (v_exact(x, y), k_exact(x, y).0);
            k.xx * vx + k.xy * vy
        });
        let fy = g.sample(|x, y| {
            let ([_, vx, vy, ..], k) = (v_exact(x, y), k_exact(x, y).0);
            k.xy * vx + k.yy * vy
        });
        let mut div = g.zeros();
        divergence(&g, &fx, &fy, &mut div).unwrap();
        hs.push(g.h());
        eg.push(ex.max(ey));
        ed.push(max_abs_diff(&div, &g.sample(div_k_grad_v)));
        // divergence is minus the transpose of the gradient (summation by parts)
        let mut rng = XorShift::new(m as u64);
        let (u, w) = (rng.field(g.len()), rng.field(g.len()));
        let mut d = g.zeros();
        divergence(&g, &u, &w, &mut d).unwrap();
        let lhs = dot(&d, &v);
        let rhs = -(dot(&u, &gx) + dot(&w, &gy));
        assert!((lhs - rhs).abs() < 1e-10 * lhs.abs().max(1.0));
    }
    let og = report("gradient", &hs, &eg);
    let od = report("divergence", &hs, &ed);
    assert!((1.9..2.2).contains(&og), "gradient order {og}");
    assert!((1.9..2.2).contains(&od), "divergence order {od}");
}

#[test]
fn gradient_and_divergence_check_shapes() {
    let g = Grid::try_new(6, 5, 1.0, [0.0, 0.0]).unwrap();
    let (v, mut a, mut b) = (g.zeros(), g.zeros(), vec![0.0; 3]);
    assert!(gradient(&g, &v, &mut a, &mut b).is_err());
    assert!(divergence(&g, &v, &b, &mut a).is_err());
}

/// In `f32` the operator is the `f64` one with its weights rounded: a refill in `f32`
/// gives exactly the rounded weights of the `f64` refill, and applied to a field it
/// differs from the `f64` operator by the `f32` round-off of an 8-term sum.
#[test]
fn f32_weights_are_the_rounded_f64_weights() {
    let grid = Grid::try_new(12, 10, 0.5, [0.0, 0.0]).unwrap();
    let mut rng = XorShift::new(41);
    let mut single = random_operators(&mut rng, grid)[0].to_precision::<f32>();
    for _ in 0..3 {
        let [kxx, kyy, kxy] = random_tensor_field(&mut rng, grid.len());
        let double_refilled = TensorDiffusion::from_nodal(grid, &kxx, &kyy, &kxy).unwrap();
        single.update_from_nodal(&kxx, &kyy, &kxy).unwrap();
        assert_eq!(single, double_refilled.to_precision::<f32>());
        assert!(single.spectral_radius_bound() > 0.0);
        let relative =
            (single.spectral_radius_bound() / double_refilled.spectral_radius_bound() - 1.0).abs();
        assert!(relative < 1e-6, "radius {relative:e}");

        let v: Vec<f64> = (0..grid.len()).map(|_| rng.range(-1.0, 1.0)).collect();
        let v32: Vec<f32> = v.iter().map(|&x| x as f32).collect();
        let mut out32 = vec![0.0f32; grid.len()];
        single.apply(&v32, &mut out32);
        let exact = apply(
            &double_refilled,
            &v32.iter().map(|&x| f64::from(x)).collect::<Vec<_>>(),
        );
        let error = out32
            .iter()
            .zip(&exact)
            .fold(0.0f64, |m, (a, b)| m.max((f64::from(*a) - b).abs()));
        // |L v| <= radius |v|_inf; 8 terms of a weight and a difference, each rounded
        let bound = 24.0 * f64::from(f32::EPSILON) * double_refilled.spectral_radius_bound();
        assert!(error < bound, "{error:e} vs {bound:e}");
    }
}
