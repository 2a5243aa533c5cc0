//! Verification of the periodic quasi-static mechanics (SPEC §3, §6.3).

use cardiomech::constitutive::{PaperMaterial, Vec2};
use cardiomech::mechanics::{
    FibreField, LinearSolverKind, MechanicsProblem, NewtonOptions, NewtonSolver, QuasiStatic,
};
use cardiomech::{Error, Grid};
use std::f64::consts::TAU;

const L: f64 = 200.0;

fn grid(nx: usize, ny: usize) -> Grid {
    Grid::try_new(nx, ny, L / nx as f64, [-100.0, -100.0]).unwrap()
}

fn options(kind: LinearSolverKind) -> NewtonOptions {
    NewtonOptions {
        residual_tolerance: 1e-11,
        linear_solver: kind,
        ..NewtonOptions::default()
    }
}

fn solve(grid: Grid, gamma: &[f64], kind: LinearSolverKind) -> (Vec<f64>, usize) {
    let mut mech = QuasiStatic::try_new(
        grid,
        PaperMaterial::paper(),
        FibreField::paper(),
        options(kind),
    )
    .unwrap();
    mech.set_activation(gamma).unwrap();
    let iterations = mech.solve().unwrap().iterations;
    (mech.displacement().to_vec(), iterations)
}

/// Observed orders `log2(e_k / e_{k+1})` of errors on grids refined by 2.
fn orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

#[test]
fn uniform_activation_gives_zero_displacement() {
    let g = grid(12, 10);
    for kind in [LinearSolverKind::Cholesky, LinearSolverKind::FftCg] {
        let (u, iterations) = solve(g, &vec![-0.2; g.len()], kind);
        assert_eq!(iterations, 0);
        assert!(u.iter().all(|&x| x == 0.0));
    }
}

/// SPEC §6.3: `u' = (c - m) / (m + alpha)`, `m = mu / (1 + gamma)`, `mean(u') = 0`,
/// integrated to high accuracy (periodic trapezoid rule, spectrally accurate).
fn exact_1d(gamma: impl Fn(f64) -> f64, x_nodes: &[f64]) -> Vec<f64> {
    let (mu, alpha) = (PaperMaterial::PAPER_MU, PaperMaterial::PAPER_ALPHA);
    let m = |x: f64| mu / (1.0 + gamma(x));
    let n = 4096;
    let dx = L / n as f64;
    let xs: Vec<f64> = (0..n).map(|k| -100.0 + k as f64 * dx).collect();
    let c = xs.iter().map(|&x| m(x) / (m(x) + alpha)).sum::<f64>()
        / xs.iter().map(|&x| 1.0 / (m(x) + alpha)).sum::<f64>();
    let du = |x: f64| (c - m(x)) / (m(x) + alpha);
    // u(X) = int_{-100}^{X} u' by composite Simpson on 2000 panels
    let u = |x: f64| {
        let panels = 2000;
        let hh = (x + 100.0) / panels as f64;
        (0..panels)
            .map(|k| {
                let a = -100.0 + k as f64 * hh;
                hh / 6.0 * (du(a) + 4.0 * du(a + 0.5 * hh) + du(a + hh))
            })
            .sum::<f64>()
    };
    let mut values: Vec<f64> = x_nodes.iter().map(|&x| u(x)).collect();
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    values.iter_mut().for_each(|v| *v -= mean);
    values
}

#[test]
fn activation_along_x_only_converges_to_the_1d_solution() {
    let gamma =
        |x: f64| -0.2 * (0.5 + 0.5 * (TAU * x / L).cos()) - 0.05 * (2.0 * TAU * x / L).sin();
    let mut errors = Vec::new();
    for nx in [16, 32, 64] {
        let g = grid(nx, 4);
        let gam = g.sample(|x, _| gamma(x));
        let (u, _) = solve(g, &gam, LinearSolverKind::Cholesky);
        let xs: Vec<f64> = (0..nx).map(|i| g.coords(i, 0)[0]).collect();
        let exact = exact_1d(gamma, &xs);
        let mut err: f64 = 0.0;
        for j in 0..4 {
            for (i, exact_i) in exact.iter().enumerate() {
                let p = g.idx(i, j);
                err = err.max((u[2 * p] - exact_i).abs()).max(u[2 * p + 1].abs());
            }
        }
        errors.push(err);
    }
    let p = orders(&errors);
    eprintln!("1D errors {errors:?} orders {p:?}");
    assert!(p.iter().all(|&o| o >= 1.8), "orders {p:?}");
}

/// `u*(X)`, `Grad u*` of the manufactured solution.
fn manufactured(x: f64, y: f64) -> (Vec2, [[f64; 2]; 2]) {
    let k = TAU / L;
    let (a, b) = (3.0, 2.0);
    let u = Vec2::new(
        a * (k * x).sin() * (k * y).cos(),
        b * (k * x + 2.0 * k * y).cos(),
    );
    let grad = [
        [
            a * k * (k * x).cos() * (k * y).cos(),
            -a * k * (k * x).sin() * (k * y).sin(),
        ],
        [
            -b * k * (k * x + 2.0 * k * y).sin(),
            -2.0 * b * k * (k * x + 2.0 * k * y).sin(),
        ],
    ];
    (u, grad)
}

fn mms_gamma(x: f64, y: f64) -> f64 {
    -0.1 * (1.0 + (TAU * (x + y) / L).sin())
}

/// `P(X)` of the manufactured solution with the exact activation, written out from
/// SPEC §1 independently of the crate's constitutive code (so that the body force does
/// not come from the law under test): with fibres along X, `Fo = diag(1 + gamma, 1)`,
/// `Jo = 1 + gamma`, `P = mu Jo F Fo^-1 Fo^-T + alpha J (J - 1) F^-T`
/// `= mu F diag(1 / (1 + gamma), 1 + gamma) + alpha (J - 1) cof F`.
fn mms_stress(x: f64, y: f64) -> cardiomech::constitutive::Mat2 {
    let (_, g) = manufactured(x, y);
    let [[f11, f12], [f21, f22]] = [[1.0 + g[0][0], g[0][1]], [g[1][0], 1.0 + g[1][1]]];
    let gamma = mms_gamma(x, y);
    let (mu, alpha) = (2000.0, 1200.0); // SPEC §2
    let j = f11 * f22 - f12 * f21;
    let (cx, cy) = (1.0 / (1.0 + gamma), 1.0 + gamma);
    let p = alpha * (j - 1.0);
    // cof F = J F^-T = [[f22, -f21], [-f12, f11]]
    cardiomech::constitutive::Mat2::new(
        mu * f11 * cx + p * f22,
        mu * f12 * cy - p * f21,
        mu * f21 * cx - p * f12,
        mu * f22 * cy + p * f11,
    )
}

/// `b = -Div P(X)` by 4th-order central differences (step 1e-2: error ~1e-10 relative).
fn mms_body_force(x: f64, y: f64) -> Vec2 {
    let d = 1e-2;
    let dd = |f: &dyn Fn(f64) -> cardiomech::constitutive::Mat2| {
        (f(-2.0 * d) - 8.0 * f(-d) + 8.0 * f(d) - f(2.0 * d)) / (12.0 * d)
    };
    let dpx = dd(&|s| mms_stress(x + s, y));
    let dpy = dd(&|s| mms_stress(x, y + s));
    -Vec2::new(dpx[(0, 0)] + dpy[(0, 1)], dpx[(1, 0)] + dpy[(1, 1)])
}

#[test]
fn manufactured_solution_converges_at_second_order() {
    let mut errors = Vec::new();
    for n in [10, 20, 40] {
        let g = grid(n, n);
        let mut mech = QuasiStatic::try_new(
            g,
            PaperMaterial::paper(),
            FibreField::paper(),
            options(LinearSolverKind::FftCg),
        )
        .unwrap();
        mech.set_activation(&g.sample(mms_gamma)).unwrap();
        mech.problem_mut().set_body_force(mms_body_force);
        mech.solve().unwrap();
        let u = mech.displacement();
        let mut exact: Vec<f64> = (0..g.len())
            .flat_map(|p| {
                let (i, j) = g.ij(p);
                let [x, y] = g.coords(i, j);
                let (v, _) = manufactured(x, y);
                [v.x, v.y]
            })
            .collect();
        cardiomech::mechanics::linear::remove_mean(&mut exact);
        let err = u
            .iter()
            .zip(&exact)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        errors.push(err);
    }
    let p = orders(&errors);
    eprintln!("MMS errors {errors:?} orders {p:?}");
    assert!(p.iter().all(|&o| o >= 1.8), "orders {p:?}");
}

#[test]
fn newton_converges_quadratically() {
    let g = grid(24, 24);
    let v = cardiomech::mechanics::synthetic::spiral_potential(&g, 80.0, 0.0);
    let gamma: Vec<f64> = v.iter().map(|v| -0.3 * v).collect();
    let mut opts = options(LinearSolverKind::Cholesky);
    opts.residual_tolerance = 1e-13;
    let mut mech =
        QuasiStatic::try_new(g, PaperMaterial::paper(), FibreField::paper(), opts).unwrap();
    mech.set_activation(&gamma).unwrap();
    let r = mech.solve().unwrap().residual_norms.clone();
    eprintln!("residuals {r:?}");
    // in the asymptotic regime (below 1e-3, above round-off) r_{k+1} <= C r_k^2
    let asymptotic: Vec<(f64, f64)> = r
        .windows(2)
        .map(|w| (w[0], w[1]))
        .filter(|&(a, b)| a < 1e-3 && b > 1e-14)
        .collect();
    assert!(!asymptotic.is_empty(), "{r:?}");
    for (a, b) in asymptotic {
        assert!(b <= 10.0 * a * a, "not quadratic: {a:e} -> {b:e}");
        assert!(
            b.ln() / a.ln() >= 1.8,
            "order {} ({a:e} -> {b:e})",
            b.ln() / a.ln()
        );
    }
}

/// A solver planned for one lattice refuses a problem on another, also one of the same
/// size (its geometry would be silently wrong), naming it; the displacement untouched.
#[test]
fn a_solver_refuses_a_problem_on_another_lattice() {
    let g = grid(8, 8);
    let problem =
        MechanicsProblem::try_new(g, PaperMaterial::paper(), FibreField::paper()).unwrap();
    let mut newton = NewtonSolver::try_new(&problem, options(LinearSolverKind::FftCg)).unwrap();
    for other in [
        Grid::try_new(8, 8, 2.0 * g.h(), g.origin()).unwrap(),
        Grid::try_new(16, 4, g.h(), g.origin()).unwrap(),
    ] {
        let other =
            MechanicsProblem::try_new(other, PaperMaterial::paper(), FibreField::paper()).unwrap();
        let mut u = vec![0.25; 2 * g.len()];
        let err = newton.solve(&other, &mut u).unwrap_err();
        assert!(matches!(err, Error::ShapeMismatch { .. }), "{err}");
        assert!(err.to_string().contains("mechanics problem"), "{err}");
        assert!(u.iter().all(|&x| x == 0.25));
    }
    let mut u = vec![0.0; 2 * g.len()];
    newton.solve(&problem, &mut u).unwrap();
}

/// The unconstrained tangent on a small grid has exactly two zero eigenvalues (the
/// translations): no checkerboard or hourglass mode.
#[test]
fn tangent_null_space_is_exactly_the_translations() {
    let g = grid(8, 8);
    let v = cardiomech::mechanics::synthetic::spiral_potential(&g, 80.0, 0.0);
    let gamma: Vec<f64> = v.iter().map(|v| -0.2 * v).collect();
    let mut problem =
        MechanicsProblem::try_new(g, PaperMaterial::paper(), FibreField::paper()).unwrap();
    problem.set_activation(&gamma).unwrap();
    let mut newton = NewtonSolver::try_new(&problem, options(LinearSolverKind::Cholesky)).unwrap();
    let mut u = vec![0.0; 2 * g.len()];
    for state in 0..2 {
        if state == 1 {
            newton.solve(&problem, &mut u).unwrap(); // deformed equilibrium
        }
        let mut asm = newton.assembler().clone();
        asm.assemble(&problem, &u).unwrap();
        let k = asm.tangent();
        let n = 2 * g.len();
        let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
        for col in 0..n {
            let (cp, ri) = (k.symbolic().col_ptr(), k.symbolic().row_idx());
            let range = cp[col]..cp[col + 1];
            for (&row, &val) in ri[range.clone()].iter().zip(&k.val()[range]) {
                dense[(row, col)] = val;
            }
        }
        assert!((&dense - dense.transpose()).amax() <= 1e-10 * dense.amax());
        let eig = nalgebra::SymmetricEigen::new(dense);
        let mut lambda: Vec<(f64, usize)> = eig
            .eigenvalues
            .iter()
            .copied()
            .enumerate()
            .map(|(i, l)| (l, i))
            .collect();
        lambda.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
        let top = lambda.last().unwrap().0;
        eprintln!("state {state}: smallest {:?}, largest {top}", &lambda[..4]);
        assert!(lambda[0].0.abs() <= 1e-10 * top && lambda[1].0.abs() <= 1e-10 * top);
        assert!(
            lambda[2].0 >= 1e-3 * top,
            "third eigenvalue {}",
            lambda[2].0
        );
        // the two null vectors span the translations: each is constant per component
        for &(_, idx) in &lambda[..2] {
            let vec = eig.eigenvectors.column(idx);
            for c in 0..2 {
                let first = vec[c];
                assert!((0..g.len()).all(|p| (vec[2 * p + c] - first).abs() < 1e-8));
            }
        }
    }
}

#[test]
fn cholesky_and_fft_cg_agree_and_results_do_not_depend_on_threads() {
    let g = grid(20, 16);
    let v = cardiomech::mechanics::synthetic::spiral_potential(&g, 80.0, 0.0);
    let gamma: Vec<f64> = v.iter().map(|v| -0.25 * v).collect();
    let (direct, _) = solve(g, &gamma, LinearSolverKind::Cholesky);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| solve(g, &gamma, LinearSolverKind::FftCg).0)
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two);
    let scale = direct.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
    let diff = direct
        .iter()
        .zip(&one)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(diff <= 1e-8 * scale, "{diff} vs {scale}");
}

#[test]
fn inverted_initial_guess_is_reported_with_its_node() {
    let g = grid(12, 12);
    let mut mech = QuasiStatic::try_new(
        g,
        PaperMaterial::paper(),
        FibreField::paper(),
        NewtonOptions::default(),
    )
    .unwrap();
    let mut u = vec![0.0; 2 * g.len()];
    u[2 * g.idx(5, 7)] = 1.5 * g.h(); // node (5, 7) jumps past its right neighbour
    mech.set_displacement(&u).unwrap();
    match mech.solve() {
        Err(Error::InvertedElement { i, j, jacobian }) => {
            assert!(jacobian <= 0.0);
            assert!((5..=6).contains(&i) && (6..=8).contains(&j), "({i}, {j})");
        }
        other => panic!("expected InvertedElement, got {other:?}"),
    }
}

#[test]
fn too_few_iterations_and_bad_activations_are_errors() {
    let g = grid(12, 12);
    let v = cardiomech::mechanics::synthetic::spiral_potential(&g, 80.0, 0.0);
    let gamma: Vec<f64> = v.iter().map(|v| -0.3 * v).collect();
    let opts = NewtonOptions {
        max_iterations: 1,
        ..NewtonOptions::default()
    };
    let mut mech =
        QuasiStatic::try_new(g, PaperMaterial::paper(), FibreField::paper(), opts).unwrap();
    mech.set_activation(&gamma).unwrap();
    match mech.solve() {
        Err(Error::NoConvergence {
            iterations,
            residual,
            tolerance,
        }) => {
            assert_eq!(iterations, 1);
            assert!(residual > tolerance);
            assert_eq!(mech.newton().report().residual_norms.len(), 2);
        }
        other => panic!("expected NoConvergence, got {other:?}"),
    }
    assert!(
        mech.displacement().iter().all(|&x| x == 0.0),
        "state kept on failure"
    );
    let mut bad = gamma.clone();
    bad[3] = -1.0;
    assert!(matches!(
        mech.set_activation(&bad),
        Err(Error::InvalidParameter { .. })
    ));
    bad[3] = f64::NAN;
    assert!(matches!(
        mech.set_activation(&bad),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        mech.set_activation(&gamma[1..]),
        Err(Error::ShapeMismatch { .. })
    ));
}

/// The matrix-free tangent product equals the assembled sparse tangent times the vector
/// and the central finite difference of the residual; a residual-only evaluation gives
/// bitwise the residual of a full one. On a lattice whose element count is a multiple
/// of the block width and on one whose last element block is padded.
#[test]
fn matrix_free_tangent_is_the_derivative_of_the_residual() {
    for (nx, ny) in [(12, 10), (11, 9)] {
        check_matrix_free_tangent(grid(nx, ny));
    }
}

fn check_matrix_free_tangent(g: Grid) {
    use cardiomech::mechanics::assembly::Assembler;
    let v = cardiomech::mechanics::synthetic::spiral_potential(&g, 80.0, 0.3);
    let gamma: Vec<f64> = v.iter().map(|v| -0.2 * v).collect();
    let mut problem =
        MechanicsProblem::try_new(g, PaperMaterial::paper(), FibreField::paper()).unwrap();
    problem.set_activation(&gamma).unwrap();
    let n = 2 * g.len();
    let u: Vec<f64> = (0..n).map(|k| 0.3 * ((k as f64) * 0.7).sin()).collect();
    let x: Vec<f64> = (0..n).map(|k| ((k as f64) * 1.3).cos()).collect();
    let mut asm = Assembler::try_new(problem.lattice()).unwrap();
    asm.assemble_linearisation(&problem, &u).unwrap();
    let residual = asm.residual().to_vec();
    let mut kx = vec![0.0; n];
    asm.apply_tangent(&x, &mut kx);
    let scale = kx.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    // the sparse matrix
    let k = asm.tangent();
    let (cp, ri, val) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
    let mut sparse = vec![0.0; n];
    for col in 0..n {
        for s in cp[col]..cp[col + 1] {
            sparse[ri[s]] += val[s] * x[col];
        }
    }
    let diff = kx
        .iter()
        .zip(&sparse)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(diff <= 1e-12 * scale, "sparse vs matrix-free: {diff:e}");
    // central differences of the residual (a quadratic error in eps)
    let eps = 1e-5;
    let shifted = |sign: f64, asm: &mut Assembler| {
        let w: Vec<f64> = u.iter().zip(&x).map(|(u, x)| u + sign * eps * x).collect();
        asm.assemble_residual(&problem, &w).unwrap();
        asm.residual().to_vec()
    };
    let (plus, minus) = (shifted(1.0, &mut asm), shifted(-1.0, &mut asm));
    let fd_err = (0..n)
        .map(|i| ((plus[i] - minus[i]) / (2.0 * eps) - kx[i]).abs())
        .fold(0.0_f64, f64::max);
    assert!(
        fd_err <= 1e-6 * scale,
        "finite differences: {fd_err:e} of {scale:e}"
    );
    // the residual-only path agrees bitwise with the full one
    asm.assemble_residual(&problem, &u).unwrap();
    assert_eq!(asm.residual(), &residual[..]);
}

/// A nodal fibre field equal to the uniform one everywhere gives the same deformation
/// (the interpolation to the quadrature points preserves a constant unit field), and a
/// nodal field on another grid is refused.
#[test]
fn nodal_fibres_on_the_mechanics_grid_match_the_uniform_field() {
    let g = grid(16, 12);
    let v = cardiomech::mechanics::synthetic::spiral_potential(&g, 80.0, 0.0);
    let gamma: Vec<f64> = v.iter().map(|v| -0.2 * v).collect();
    let n = Vec2::new(0.6, 0.8);
    let run = |fibres: FibreField| {
        let mut mech = QuasiStatic::try_new(
            g,
            PaperMaterial::paper(),
            fibres,
            options(LinearSolverKind::FftCg),
        )
        .unwrap();
        mech.set_activation(&gamma).unwrap();
        mech.solve().unwrap();
        mech.displacement().to_vec()
    };
    let uniform = run(FibreField::uniform(n).unwrap());
    let nodal = run(FibreField::from_nodal(&g, &vec![n; g.len()]).unwrap());
    let scale = uniform.iter().fold(0.0_f64, |m, u| m.max(u.abs()));
    assert!(scale > 1e-3);
    let diff = uniform
        .iter()
        .zip(&nodal)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(diff <= 1e-10 * scale, "{diff:e}");
    let other = grid(8, 6);
    let wrong = FibreField::from_nodal(&other, &vec![n; other.len()]).unwrap();
    assert!(matches!(
        MechanicsProblem::try_new(g, PaperMaterial::paper(), wrong),
        Err(Error::ShapeMismatch { .. })
    ));
}

/// A spiral activation (`beta = 0.2`) rotated by `step` radians per solve, as in a
/// coupled run (one solve per time unit, period about 35).
fn rotating_spiral(g: &Grid, step: usize) -> Vec<f64> {
    let phase = step as f64 * TAU / 35.0;
    cardiomech::mechanics::synthetic::spiral_potential(g, 0.4 * g.extent()[0], phase)
        .iter()
        .map(|v| -0.2 * v)
        .collect()
}

fn paper_solver(g: Grid) -> QuasiStatic<PaperMaterial> {
    QuasiStatic::try_new(
        g,
        PaperMaterial::paper(),
        FibreField::paper(),
        NewtonOptions::default(),
    )
    .unwrap()
}

#[test]
fn extrapolated_solves_start_closer_and_reach_the_same_equilibria() {
    // the same sequence of activations solved from the last displacement and from the
    // extrapolation 2 u_n - u_{n-1}: the extrapolation starts closer (smaller initial
    // residual) at every step, and the equilibria agree to the Newton tolerance
    // (strain residual 1e-9 on a tangent of condition ~ (n / 2 pi)^2)
    let g = grid(48, 48);
    let (mut warm, mut predicted) = (paper_solver(g), paper_solver(g));
    let mut previous: Option<Vec<f64>> = None;
    for step in 0..8 {
        let gamma = rotating_spiral(&g, step);
        warm.set_activation(&gamma).unwrap();
        let warm_start = warm.solve().unwrap().residual_norms[0];
        predicted.set_activation(&gamma).unwrap();
        let last = predicted.displacement().to_vec();
        let report = match &previous {
            Some(p) => predicted.solve_extrapolated(p).unwrap(),
            None => predicted.solve().unwrap(),
        };
        assert!(report.converged && report.residual() <= 1e-9);
        if previous.is_some() {
            let start = report.residual_norms[0];
            assert!(start < warm_start, "step {step}: {start} vs {warm_start}");
        }
        // from the second solve on, `last` is an equilibrium (the first started at rest)
        previous = (step > 0).then_some(last);
        let scale = warm
            .displacement()
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = warm
            .displacement()
            .iter()
            .zip(predicted.displacement())
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            scale > 0.1 && diff <= 1e-6 * scale,
            "step {step}: {diff} vs {scale}"
        );
    }
}

#[test]
fn a_failed_extrapolation_falls_back_to_the_last_displacement() {
    let g = grid(12, 12);
    let gamma = rotating_spiral(&g, 0);
    let mut plain = paper_solver(g);
    plain.set_activation(&gamma).unwrap();
    plain.solve().unwrap();
    // from rest, a `previous` that jumps node (5, 7) past its neighbour: the
    // extrapolation inverts an element, so the solve restarts from u = 0
    let mut mech = paper_solver(g);
    mech.set_activation(&gamma).unwrap();
    let mut previous = vec![0.0; 2 * g.len()];
    previous[2 * g.idx(5, 7)] = -1.5 * g.h();
    let report = mech.solve_extrapolated(&previous).unwrap();
    assert!(report.converged);
    assert_eq!(mech.displacement(), plain.displacement());
    assert!(matches!(
        mech.solve_extrapolated(&previous[1..]),
        Err(Error::ShapeMismatch {
            what: "previous displacement",
            ..
        })
    ));
    previous[3] = f64::NAN;
    assert!(matches!(
        mech.solve_extrapolated(&previous),
        Err(Error::NonFinite { .. })
    ));
}

/// Guards the assembler's consistency with the energy it minimises: the residual is the
/// gradient of the total discrete energy `E(u) = sum_g w Psi(F_g)`, checked by central
/// differences of `E` along random directions (error `O(eps^2)`), for the paper's law and
/// an exponential (Holzapfel–Ogden) one on a lattice with a padded last element block.
/// Fails if a quadrature weight, a shape gradient or the scatter of the residual is
/// wrong while the energy is right (or the reverse).
#[test]
fn residual_is_the_gradient_of_the_discrete_energy() {
    use cardiomech::constitutive::{ActiveStrain, HolzapfelOgden, QuadraticPenalty};
    check_energy_gradient(PaperMaterial::paper());
    check_energy_gradient(ActiveStrain::new(
        HolzapfelOgden::MYOCARDIUM_2009
            .scaled(2000.0 / 0.059)
            .unwrap(),
        QuadraticPenalty { alpha: 1200.0 },
    ));
}

fn check_energy_gradient<E: cardiomech::constitutive::StrainEnergy>(energy: E) {
    use cardiomech::mechanics::assembly::Assembler;
    let g = grid(11, 9);
    let v = cardiomech::mechanics::synthetic::spiral_potential(&g, 80.0, 0.3);
    let gamma: Vec<f64> = v.iter().map(|v| -0.2 * v).collect();
    let mut problem = MechanicsProblem::try_new(g, energy, FibreField::paper()).unwrap();
    problem.set_activation(&gamma).unwrap();
    let n = 2 * g.len();
    let u: Vec<f64> = (0..n).map(|k| 0.5 * ((k as f64) * 0.7).sin()).collect();
    let mut asm = Assembler::try_new(problem.lattice()).unwrap();
    asm.assemble_residual(&problem, &u).unwrap();
    let residual = asm.residual().to_vec();
    let scale = residual.iter().map(|r| r * r).sum::<f64>().sqrt();
    assert!(scale > 1.0, "the state must be loaded: |R| = {scale}");
    let eps = 1e-4;
    for d in 0..3 {
        let x: Vec<f64> = (0..n)
            .map(|k| ((k as f64) * (1.3 + d as f64)).cos())
            .collect();
        let mut energy_at = |sign: f64| {
            let w: Vec<f64> = u.iter().zip(&x).map(|(u, x)| u + sign * eps * x).collect();
            asm.assemble_residual(&problem, &w).unwrap();
            asm.energy()
        };
        let fd = (energy_at(1.0) - energy_at(-1.0)) / (2.0 * eps);
        let exact: f64 = residual.iter().zip(&x).map(|(r, x)| r * x).sum();
        let x_norm = x.iter().map(|x| x * x).sum::<f64>().sqrt();
        eprintln!(
            "direction {d}: relative error {:e}",
            (fd - exact).abs() / (scale * x_norm)
        );
        assert!(
            (fd - exact).abs() <= 1e-6 * scale * x_norm,
            "direction {d}: dE/du . x = {fd} vs R . x = {exact}"
        );
    }
}

#[test]
fn the_point_batches_are_the_material_points_lane_by_lane_bit_for_bit() {
    use cardiomech::constitutive::{batch::LANES, PointBatch};
    // 5 x 5 elements: a last block of one element and three repeated lanes; nodal
    // fibres, so that every point has its own fibre
    let g = grid(5, 5);
    let directions: Vec<Vec2> = (0..g.len())
        .map(|p| {
            let a = 0.7 * p as f64;
            Vec2::new(a.cos(), a.sin())
        })
        .collect();
    let fibres = FibreField::from_nodal(&g, &directions).unwrap();
    let mut problem = MechanicsProblem::try_new(g, PaperMaterial::paper(), fibres).unwrap();
    let gamma: Vec<f64> = (0..g.len()).map(|p| -0.02 * (p % 7) as f64).collect();
    problem.set_activation(&gamma).unwrap();
    let lattice = problem.lattice();
    assert_eq!(lattice.n_blocks(), lattice.n_elements().div_ceil(LANES));
    for b in 0..lattice.n_blocks() {
        let elements = lattice.block_elements(b);
        for (g, batch) in problem.point_block(b).iter().enumerate() {
            let expected = PointBatch::from_points(|k| problem.points(elements[k])[g]);
            assert_eq!(
                format!("{batch:?}"),
                format!("{expected:?}"),
                "block {b}, point {g}"
            );
        }
    }
}
