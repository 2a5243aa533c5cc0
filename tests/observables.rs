//! Spiral observables on synthetic fields with known answers.

use std::f64::consts::{PI, TAU};

use cardiomech::electrics::observables::{
    wavelengths, PhaseSingularities, UpstrokeDetector, DEFAULT_LEVEL,
};
use cardiomech::Grid;

#[test]
fn period_of_a_sawtooth_probe_is_exact() {
    // v = frac(t / T): upward crossings of 0.5 at (k + 1/2) T, on the linear ramp
    let period = 7.3;
    let times: Vec<f64> = (0..400).map(|k| 0.37 * k as f64).collect();
    let v: Vec<f64> = times.iter().map(|t| (t / period).fract()).collect();
    let d = UpstrokeDetector::from_series(DEFAULT_LEVEL, &times, &v).unwrap();
    assert_eq!(d.upstrokes().len(), 20);
    for (k, t) in d.upstrokes().iter().enumerate() {
        assert!((t - (k as f64 + 0.5) * period).abs() < 1e-9);
    }
    assert!((d.period().unwrap() - period).abs() < 1e-12);
}

#[test]
fn period_of_a_sinusoidal_probe() {
    let period = 11.0;
    let mut d = UpstrokeDetector::try_new(0.5).unwrap();
    for k in 0..2000 {
        let t = 0.05 * k as f64;
        d.push(t, 0.5 + 0.5 * (TAU * t / period + 1.0).sin())
            .unwrap();
    }
    assert_eq!(d.upstrokes().len(), 9);
    assert!((d.period().unwrap() - period).abs() < 1e-6 * period);
    // errors: time going back, too few upstrokes
    assert!(d.push(1.0, 0.0).is_err());
    assert_eq!(UpstrokeDetector::try_new(0.5).unwrap().period(), None);
    assert!(UpstrokeDetector::from_series(0.5, &[0.0, 1.0], &[0.0]).is_err());
}

#[test]
fn wavelengths_of_plane_waves() {
    let grid = Grid::try_new(200, 160, 1.0, [-100.0, -80.0]).unwrap();
    let [lx, ly] = grid.extent();
    // wave vector (3 / Lx, 2 / Ly): 3 wavelengths along every row, 2 along every column
    let v = grid.sample(|x, y| 0.5 + 0.5 * (TAU * (3.0 * x / lx + 2.0 * y / ly) + 0.1).cos());
    let w = wavelengths(&grid, &v, DEFAULT_LEVEL).unwrap();
    assert!((w.x.unwrap() - lx / 3.0).abs() < 1e-12);
    assert!((w.y.unwrap() - ly / 2.0).abs() < 1e-12);
    assert_eq!((w.rows, w.columns), (160, 200));
    // a wave along X only: no crossings along Y
    let v = grid.sample(|x, _| 0.5 + 0.5 * (TAU * 4.0 * x / lx).sin());
    let w = wavelengths(&grid, &v, 0.3).unwrap();
    assert!((w.x.unwrap() - 50.0).abs() < 1e-12);
    assert_eq!((w.y, w.columns), (None, 0));
}

/// Phase `atan2(sin(2 pi dy / Ly), sin(2 pi dx / Lx)) - k d` around `(x0, y0)`: exactly
/// periodic, singular at `dx in {0, Lx/2}`, `dy in {0, Ly/2}` with charges `+1` at
/// `(0, 0)` and `(Lx/2, Ly/2)`, `-1` at the other two; `-k d` (a periodic distance) winds
/// it into a spiral quadruple and `omega t` rotates it.
fn spiral_quadruple(grid: &Grid, centre: [f64; 2], t: f64) -> (Vec<f64>, Vec<f64>) {
    let [lx, ly] = grid.extent();
    let phase = |x: f64, y: f64| {
        let (dx, dy) = (x - centre[0], y - centre[1]);
        let d = ((lx / PI * (PI * dx / lx).sin()).powi(2)
            + (ly / PI * (PI * dy / ly).sin()).powi(2))
        .sqrt();
        (TAU * dy / ly).sin().atan2((TAU * dx / lx).sin()) - 0.3 * d + 0.7 * t
    };
    let [vr, wr] = PhaseSingularities::DEFAULT_REFERENCE;
    (
        grid.sample(|x, y| vr + 0.4 * phase(x, y).cos()),
        grid.sample(|x, y| wr + 0.3 * phase(x, y).sin()),
    )
}

#[test]
fn finds_the_four_tips_of_a_periodic_spiral_quadruple() {
    let grid = Grid::try_new(60, 40, 1.0, [-30.0, -20.0]).unwrap();
    let [lx, ly] = grid.extent();
    // singularities at plaquette centres
    let centre = [-30.0 + 12.5, -20.0 + 7.5];
    let mut detector =
        PhaseSingularities::try_new(grid, PhaseSingularities::DEFAULT_REFERENCE).unwrap();
    for t in [0.0, 1.0, 2.5] {
        let (v, w) = spiral_quadruple(&grid, centre, t);
        let tips = detector.detect(&v, &w).unwrap().to_vec();
        let expected = [
            ([centre[0], centre[1]], 1),
            ([centre[0] + lx / 2.0, centre[1]], -1),
            ([centre[0], centre[1] + ly / 2.0], -1),
            ([centre[0] + lx / 2.0, centre[1] + ly / 2.0], 1),
        ];
        assert_eq!(tips.len(), 4, "{tips:?}");
        for (position, charge) in expected {
            let tip = tips
                .iter()
                .find(|tip| {
                    (tip.position[0] - position[0]).abs() < 1e-9
                        && (tip.position[1] - position[1]).abs() < 1e-9
                })
                .unwrap_or_else(|| panic!("no tip at {position:?} in {tips:?}"));
            assert_eq!(tip.charge, charge);
        }
        assert_eq!(tips.iter().map(|t| t.charge).sum::<i32>(), 0);
    }
}

#[test]
fn finds_a_vortex_pair_off_the_nodes() {
    let grid = Grid::paper_electrical();
    let (p, q) = ([-20.3, 5.6], [25.2, -10.9]);
    let phase = |x: f64, y: f64| (y - p[1]).atan2(x - p[0]) - (y - q[1]).atan2(x - q[0]);
    let v = grid.sample(|x, y| 0.5 + 0.5 * phase(x, y).cos());
    let w = grid.sample(|x, y| 0.5 + 0.5 * phase(x, y).sin());
    let mut detector = PhaseSingularities::try_new(grid, [0.5, 0.5]).unwrap();
    let tips = detector.detect(&v, &w).unwrap();
    assert_eq!(tips.len(), 2, "{tips:?}");
    for (tip, (centre, charge)) in tips.iter().zip([(q, -1), (p, 1)]) {
        assert_eq!(tip.charge, charge);
        // the reported plaquette centre is within half a diagonal of the true tip
        let dist =
            ((tip.position[0] - centre[0]).powi(2) + (tip.position[1] - centre[1]).powi(2)).sqrt();
        assert!(dist <= 0.5 * 2f64.sqrt() * grid.h() + 1e-12, "{dist}");
    }
    // a resting map has no tips
    let rest = grid.zeros();
    assert!(detector.detect(&rest, &rest).unwrap().is_empty());
    assert!(detector.detect(&rest[1..], &rest).is_err());
}

/// The reference point `(0.5, 0.5)` lies inside the loop of an Aliev–Panfilov action
/// potential (paper parameters, RK4 with a small step, written here): the phase winds
/// once, counter-clockwise, over one beat.
#[test]
fn reference_point_is_inside_the_action_potential_loop() {
    let (k, a, eps, mu1, mu2) = (8.0, 0.15, 0.002, 0.2, 0.3);
    let rhs = |v: f64, w: f64| {
        (
            -k * v * (v - a) * (v - 1.0) - v * w,
            -(eps + mu1 * w / (mu2 + v)) * (w + k * v * (v - a - 1.0)),
        )
    };
    let [vr, wr] = PhaseSingularities::DEFAULT_REFERENCE;
    let phase = |v: f64, w: f64| (w - wr).atan2(v - vr);
    let wrap = |d: f64| d - TAU * (d / TAU).round();
    let (mut v, mut w) = (0.3, 0.0);
    let start = phase(v, w);
    let (mut winding, mut last, dt) = (0.0, start, 0.01);
    let mut w_max: f64 = 0.0;
    for _ in 0..40_000 {
        let (k1v, k1w) = rhs(v, w);
        let (k2v, k2w) = rhs(v + 0.5 * dt * k1v, w + 0.5 * dt * k1w);
        let (k3v, k3w) = rhs(v + 0.5 * dt * k2v, w + 0.5 * dt * k2w);
        let (k4v, k4w) = rhs(v + dt * k3v, w + dt * k3w);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        w += dt / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
        w_max = w_max.max(w);
        let p = phase(v, w);
        winding += wrap(p - last);
        last = p;
    }
    assert!(v.abs() < 0.05 && w.abs() < 0.05, "back at rest: ({v}, {w})");
    winding += wrap(start - last); // close the loop at rest
    assert!(
        (winding - TAU).abs() < 1e-9,
        "winding {winding}, w_max {w_max}"
    );
}

#[test]
fn activation_times_of_a_travelling_front() {
    // v = clamp(0.5 + (c t - x) / W, 0, 1): the front reaches x at t = x / c, and v is
    // linear in t around the crossing, so interpolation is exact
    let grid = Grid::try_new(40, 4, 1.0, [0.0, 0.0]).unwrap();
    let (c, width, dt) = (0.8, 5.0, 0.3);
    let mut map = cardiomech::measure::ActivationTimes::try_new(grid, 0.5).unwrap();
    for step in 0..80 {
        let t = dt * step as f64;
        let v = grid.sample(|x, _| (0.5 + (c * t - x) / width).clamp(0.0, 1.0));
        map.record(t, &v).unwrap();
    }
    let t_end = dt * 79.0;
    assert_eq!(map.beats().len(), 1, "one front, one beat");
    for (n, &t) in map.beats()[0].iter().enumerate() {
        let x = grid.coords(grid.ij(n).0, 0)[0];
        if t.is_finite() {
            assert!((t - x / c).abs() < 1e-12, "x = {x}: {t} vs {}", x / c);
        } else {
            // node 0 starts above the level (no upward crossing); the far ones are late
            assert!(x == 0.0 || x / c > t_end);
        }
    }
    assert!((map.activated_fraction() - 18.0 / 40.0).abs() < 1e-12);
    assert!(map.record(0.0, &grid.zeros()).is_err());
    assert!(map.record(100.0, &[0.0; 3]).is_err());
}
