//! Single-cell Aliev–Panfilov: convergence against an independent high-accuracy
//! reference, the implicit root, Appendix A, and the action-potential measures.

use cardiomech::ionic::appendix_a::{
    critical_stretch, resting_roots, simulated_threshold, ThresholdSearch,
};
use cardiomech::ionic::cell::{CellRun, HeldStretch, Trace};
use cardiomech::ionic::{AlievPanfilov, Scheme};
use cardiomech::Error;
use proptest::prelude::*;

/// Right-hand side of the cell ODE (SPEC §1 with the SAC), written out independently of
/// the library's kernels.
fn rhs(stretch: HeldStretch, y: [f64; 2]) -> [f64; 2] {
    let (k, a1, a2, eps, mu1, mu2) = (8.0, 0.15, 0.15, 0.002, 0.2, 0.3);
    let [v, w] = y;
    let sac = if stretch.ic > 1.0 {
        stretch.gs * (stretch.ic - 1.0) * (v - 1.0)
    } else {
        0.0
    };
    [
        -k * v * (v - a1) * (v - 1.0) - v * w - sac,
        -(eps + mu1 * w / (mu2 + v)) * (w + k * v * (v - a2 - 1.0)),
    ]
}

/// Adaptive Dormand–Prince 5(4) from `t0` to `t1`, mixed tolerance `tol`.
fn dopri(
    f: impl Fn([f64; 2]) -> [f64; 2],
    mut y: [f64; 2],
    t0: f64,
    t1: f64,
    tol: f64,
) -> [f64; 2] {
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    const B5: [f64; 7] = [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ];
    const B4: [f64; 7] = [
        5179.0 / 57600.0,
        0.0,
        7571.0 / 16695.0,
        393.0 / 640.0,
        -92097.0 / 339200.0,
        187.0 / 2100.0,
        1.0 / 40.0,
    ];
    let (mut t, mut h): (f64, f64) = (t0, 1e-3);
    while t < t1 {
        h = h.min(t1 - t);
        let mut k = [[0.0; 2]; 7];
        for s in 0..7 {
            let mut ys = y;
            for (r, a) in A[s].iter().enumerate().take(s) {
                ys[0] += h * a * k[r][0];
                ys[1] += h * a * k[r][1];
            }
            k[s] = f(ys);
        }
        let mut y5 = y;
        let mut err: f64 = 0.0;
        for c in 0..2 {
            let d5: f64 = (0..7).map(|s| B5[s] * k[s][c]).sum();
            let d4: f64 = (0..7).map(|s| B4[s] * k[s][c]).sum();
            y5[c] += h * d5;
            let scale = tol * (1.0 + y[c].abs().max(y5[c].abs()));
            err = err.max((h * (d5 - d4)).abs() / scale);
        }
        if err <= 1.0 {
            t += h;
            y = y5;
        }
        h *= (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
    }
    y
}

/// Reference samples `(v, w)` at `t = 0, every, 2 every, ..., t_end`.
fn reference(stretch: HeldStretch, y0: [f64; 2], every: f64, t_end: f64) -> Vec<[f64; 2]> {
    let n = (t_end / every).round() as usize;
    let mut out = vec![y0];
    for s in 0..n {
        let y = dopri(
            |y| rhs(stretch, y),
            out[s],
            s as f64 * every,
            (s + 1) as f64 * every,
            1e-10,
        );
        out.push(y);
    }
    out
}

/// Max error of the scheme's trace against the reference samples.
fn max_error(trace: &Trace, refs: &[[f64; 2]], stride: usize) -> f64 {
    let w: Vec<f64> = trace.state(0).collect();
    refs.iter()
        .enumerate()
        .map(|(s, r)| {
            (trace.v[s * stride] - r[0])
                .abs()
                .max((w[s * stride] - r[1]).abs())
        })
        .fold(0.0, f64::max)
}

/// Least-squares slope of log(err) against log(dt).
fn slope(dts: &[f64], errs: &[f64]) -> f64 {
    let xs: Vec<f64> = dts.iter().map(|d| d.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

fn measured_order(scheme: Scheme, stretch: HeldStretch) -> (Vec<f64>, f64) {
    let model = AlievPanfilov::default();
    let (y0, every, t_end) = ([0.3, 0.0], 1.0, 40.0);
    let refs = reference(stretch, y0, every, t_end);
    let dts = [0.01, 0.005, 0.0025, 0.00125];
    let errs: Vec<f64> = dts
        .iter()
        .map(|&dt| {
            let run = CellRun {
                dt,
                t_end,
                scheme,
                stretch,
            };
            let trace = run.run(&model, y0[0], &[y0[1]]).unwrap();
            max_error(&trace, &refs, (every / dt).round() as usize)
        })
        .collect();
    let p = slope(&dts, &errs);
    println!("{scheme}: dt {dts:?} max errors {errs:?} order {p:.4}");
    (errs, p)
}

#[test]
fn semi_implicit_is_first_order_against_dopri_reference() {
    for stretch in [HeldStretch::NONE, HeldStretch { gs: 0.3, ic: 1.1 }] {
        let (errs, p) = measured_order(Scheme::SemiImplicit, stretch);
        assert!((0.9..1.1).contains(&p), "order {p}");
        assert!(errs[0] < 0.05, "error at dt = 0.01: {}", errs[0]);
    }
}

#[test]
fn explicit_euler_is_first_order_against_dopri_reference() {
    let (_, p) = measured_order(Scheme::ExplicitEuler, HeldStretch { gs: 0.3, ic: 1.1 });
    assert!((0.9..1.1).contains(&p), "order {p}");
}

proptest! {
    // a fixed seed: the same cases on every run and machine (failures reproduce)
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x1011_c311),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// v' solves (29) and w' solves the quadratic (30) (signs of SPEC §7); in the nominal
    /// range `w >= 0, 0 < v' < 1 + a2` the root is positive.
    #[test]
    fn semi_implicit_step_solves_its_equations(
        v in -0.05f64..1.2, w in 0.0f64..3.0, s in -2.0f64..2.0, dt in 1e-3f64..0.2,
    ) {
        let m = AlievPanfilov::default();
        let (vn, wn) = m.semi_implicit_cell(dt, v, w, s);
        let lhs = vn * (1.0 + dt * 8.0 * (v - 0.15) * (v - 1.0));
        let rhs = v + dt * (s - v * w);
        prop_assert!((lhs - rhs).abs() <= 1e-14 * (1.0 + rhs.abs()));
        let residual = wn - w + dt * (0.002 + 0.2 * wn / (0.3 + vn)) * (wn + 8.0 * vn * (vn - 1.15));
        prop_assert!(residual.abs() <= 1e-14 * (1.0 + w.abs() + wn.abs()), "residual {}", residual);
        if vn > 0.0 && vn < 1.15 {
            prop_assert!(wn > 0.0 || (w == 0.0 && wn >= 0.0));
        }
    }
}

#[test]
fn appendix_a_roots_solve_the_cubic_and_merge_at_the_critical_stretch() {
    let m = AlievPanfilov::default();
    let cubic =
        |gs: f64, ic: f64, v: f64| -8.0 * v * (v - 0.15) * (v - 1.0) - gs * (ic - 1.0) * (v - 1.0);
    for gs in [0.05, 0.3, 0.5] {
        let crit = critical_stretch(&m, gs).unwrap();
        assert!((crit - 8.0 * 0.15 * 0.15 / (4.0 * gs)).abs() < 1e-15);
        for frac in [0.0, 0.1, 0.5, 0.9, 0.999] {
            let ic = 1.0 + frac * crit;
            let (lo, hi) = resting_roots(&m, gs, ic).unwrap();
            assert!(lo <= hi && lo >= 0.0 && hi <= 0.15);
            for r in [lo, hi] {
                assert!(cubic(gs, ic, r).abs() < 1e-15, "gs {gs} ic {ic} root {r}");
            }
        }
        let (lo, hi) = resting_roots(&m, gs, 1.0 + crit * (1.0 - 1e-9)).unwrap();
        assert!((hi - lo).abs() < 1e-5 && (hi - 0.075).abs() < 1e-5);
        assert!(resting_roots(&m, gs, 1.0 + crit * 1.001).is_none());
    }
    assert!(critical_stretch(&m, 0.0).is_err());
}

#[test]
fn simulated_threshold_lies_above_the_algebraic_one() {
    let m = AlievPanfilov::default();
    let gs = 0.3;
    let algebraic = critical_stretch(&m, gs).unwrap();
    let search = ThresholdSearch {
        tolerance: 1e-5,
        ..ThresholdSearch::default()
    };
    let simulated = simulated_threshold(&m, gs, &search).unwrap();
    println!("Gs = {gs}: algebraic Ic - 1 = {algebraic:.6}, simulated = {simulated:.6}");
    assert!(simulated > algebraic * 1.001, "{simulated} vs {algebraic}");
    // and the cell held just below it really stays at rest, just above it fires
    let fires = |load: f64| {
        let run = CellRun {
            dt: search.dt,
            t_end: search.t_end,
            scheme: search.scheme,
            stretch: HeldStretch { gs, ic: 1.0 + load },
        };
        run.run(&m, 0.0, &[0.0]).unwrap().v.iter().any(|&v| v > 0.5)
    };
    assert!(fires(simulated) && !fires(simulated - 2.0 * search.tolerance));
}

#[test]
fn apd90_of_a_known_pulse() {
    // v rises linearly 0 -> 1 on [0, 1], falls linearly to 0 on [1, 11]
    let t: Vec<f64> = (0..=1100).map(|k| k as f64 * 0.01).collect();
    let v: Vec<f64> = t
        .iter()
        .map(|&t| if t <= 1.0 { t } else { 1.0 - (t - 1.0) / 10.0 })
        .collect();
    let trace = Trace {
        states: vec![0.0; t.len()],
        n_states: 1,
        t,
        v,
    };
    let ap = trace.action_potential(0.0);
    assert!((ap.peak - 1.0).abs() < 1e-12 && (ap.t_peak - 1.0).abs() < 1e-12);
    assert!((ap.apd90.unwrap() - 9.9).abs() < 1e-9, "{:?}", ap.apd90);
    // a sub-threshold response has no APD
    let run = CellRun {
        dt: 0.02,
        t_end: 50.0,
        scheme: Scheme::SemiImplicit,
        stretch: HeldStretch::NONE,
    };
    let sub = run.run(&AlievPanfilov::default(), 0.1, &[0.0]).unwrap();
    assert_eq!(sub.action_potential(0.0).apd90, None);
    assert_eq!(sub.len(), 2501);
}

#[test]
fn cell_runner_reports_bad_input_and_blow_up() {
    let m = AlievPanfilov::default();
    let run = |dt: f64, scheme| CellRun {
        dt,
        t_end: 20.0,
        scheme,
        stretch: HeldStretch::NONE,
    };
    assert!(matches!(
        run(0.0, Scheme::SemiImplicit).run(&m, 0.0, &[0.0]),
        Err(Error::InvalidParameter { name: "dt", .. })
    ));
    assert!(matches!(
        run(0.02, Scheme::SemiImplicit).run(&m, f64::NAN, &[0.0]),
        Err(Error::InvalidParameter { name: "v0", .. })
    ));
    assert!(matches!(
        run(0.02, Scheme::SemiImplicit).run(&m, 0.0, &[0.0, 1.0]),
        Err(Error::ShapeMismatch { .. })
    ));
    match run(1.0, Scheme::ExplicitEuler).run(&m, 2.0, &[0.0]) {
        Err(Error::BlowUp { field, time, .. }) => {
            assert_eq!(field, "v");
            assert!(time > 0.0 && time <= 20.0);
        }
        other => panic!("expected a blow-up, got {other:?}"),
    }
}

/// The `f32` kernels against the `f64` kernels from the same (exactly representable)
/// inputs, over the ranges of the rearranged-kernel unit test: the difference is the
/// `f32` round-off of the step, a few `f32` ulps (`2^-23 = 1.2e-7`) relative to the value
/// (or to `1e-3` for values near zero, where the absolute round-off of the O(1) terms
/// dominates).
#[test]
fn f32_kernels_agree_with_f64_to_a_few_f32_ulps() {
    let m64 = AlievPanfilov::default();
    let m32 = m64.to_precision::<f32>();
    let ulp = f64::from(f32::EPSILON);
    let mut worst = [0.0_f64; 4];
    for &v in &[-0.01, 0.0, 1e-3, 0.1, 0.15, 0.5, 0.9, 1.0, 1.1] {
        for &w in &[0.0, 1e-4, 0.3, 1.0, 2.5] {
            for &s in &[-0.5, 0.0, 0.7] {
                let (v, w, s, dt) = (v as f32, w as f32, s as f32, 0.02_f32);
                let wide = |x: f32| f64::from(x);
                let exact = [
                    m64.semi_implicit_cell(wide(dt), wide(v), wide(w), wide(s)),
                    m64.explicit_euler_cell(wide(dt), wide(v), wide(w), wide(s)),
                ];
                let single = [
                    m32.semi_implicit_cell(dt, v, w, s),
                    m32.explicit_euler_cell(dt, v, w, s),
                ];
                for (k, ((e_v, e_w), (s_v, s_w))) in exact.into_iter().zip(single).enumerate() {
                    let rel = |e: f64, x: f32| (wide(x) - e).abs() / (e.abs().max(1e-3) * ulp);
                    worst[2 * k] = worst[2 * k].max(rel(e_v, s_v));
                    worst[2 * k + 1] = worst[2 * k + 1].max(rel(e_w, s_w));
                }
            }
        }
    }
    println!(
        "f32 vs f64, in f32 ulps: semi-implicit v {:.2} w {:.2}, euler v {:.2} w {:.2}",
        worst[0], worst[1], worst[2], worst[3]
    );
    assert!(worst.iter().all(|&u| u <= 8.0), "{worst:?}");
}
