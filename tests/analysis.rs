//! Correlation against a brute-force oracle, the shift convention, and the indicators
//! on synthetic `Cmax(t)` series whose answers are known by construction.

use cardiomech::analysis::{
    AnalysisConfig, Classification, CmaxTrace, Correlation, Correlator, Indicators, Thresholds,
    UnstableKind,
};
use cardiomech::Grid;
use std::f64::consts::PI;

/// Deterministic uniform numbers in [0, 1) (SplitMix64).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)) as f64 / 2f64.powi(64)
    }

    fn field(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.uniform()).collect()
    }
}

const DEFINITIONS: [Correlation; 2] = [Correlation::Paper, Correlation::MeanRemoved];

fn centred(x: &[f64], definition: Correlation) -> Vec<f64> {
    let mean = match definition {
        Correlation::Paper => 0.0,
        Correlation::MeanRemoved => x.iter().sum::<f64>() / x.len() as f64,
    };
    x.iter().map(|v| v - mean).collect()
}

/// O(N^2) oracle: `C(s) = sum_X r(X + s) f(X) / (||r|| ||f||)`, at index `sy * nx + sx`.
fn brute_force(grid: &Grid, r: &[f64], f: &[f64], definition: Correlation) -> Vec<f64> {
    let (r, f) = (centred(r, definition), centred(f, definition));
    let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
    let scale = 1.0 / (norm(&r) * norm(&f));
    let mut map = vec![0.0; grid.len()];
    for sy in 0..grid.ny() {
        for sx in 0..grid.nx() {
            let mut sum = 0.0;
            for j in 0..grid.ny() {
                for i in 0..grid.nx() {
                    let shifted = grid.wrap((i + sx) as isize, (j + sy) as isize);
                    sum += r[shifted] * f[grid.idx(i, j)];
                }
            }
            map[grid.idx(sx, sy)] = sum * scale;
        }
    }
    map
}

fn wrapped(k: usize, n: usize) -> isize {
    if 2 * k > n {
        k as isize - n as isize
    } else {
        k as isize
    }
}

#[test]
fn fft_correlation_matches_brute_force() {
    let mut rng = Rng(7);
    // bands of rows and of columns uneven and fewer than four, odd and even nx
    for (nx, ny) in [(6, 5), (8, 8), (5, 7), (13, 11), (16, 9), (7, 4)] {
        let grid = Grid::try_new(nx, ny, 1.0, [0.0; 2]).unwrap();
        for definition in DEFINITIONS {
            let reference = rng.field(grid.len());
            let mut correlator = Correlator::try_new(&grid, &reference, definition).unwrap();
            for _ in 0..3 {
                let frame = rng.field(grid.len());
                let oracle = brute_force(&grid, &reference, &frame, definition);
                let map = correlator.correlation_map(&frame).unwrap().to_vec();
                let err = map
                    .iter()
                    .zip(&oracle)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(err < 1e-13, "{nx}x{ny} {definition:?}: max error {err:e}");
                let peak = correlator.correlate(&frame).unwrap();
                let (best, &cmax) = oracle
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .unwrap();
                let (sx, sy) = grid.ij(best);
                assert!((peak.cmax - cmax).abs() < 1e-13);
                assert_eq!(
                    (peak.shift_x, peak.shift_y),
                    (wrapped(sx, nx), wrapped(sy, ny))
                );
            }
        }
    }
}

#[test]
fn correlation_does_not_depend_on_the_thread_count() {
    let grid = Grid::try_new(30, 23, 1.0, [0.0; 2]).unwrap();
    let mut rng = Rng(11);
    let (reference, frame) = (rng.field(grid.len()), rng.field(grid.len()));
    for definition in DEFINITIONS {
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads);
            pool.build().unwrap().install(|| {
                let mut c = Correlator::try_new(&grid, &reference, definition).unwrap();
                let map: Vec<u64> = c
                    .correlation_map(&frame)
                    .unwrap()
                    .iter()
                    .map(|x| x.to_bits())
                    .collect();
                (map, c.correlate(&frame).unwrap())
            })
        };
        let serial = run(1);
        for threads in [2, 3] {
            assert_eq!(run(threads), serial, "{definition:?} on {threads} threads");
        }
    }
}

#[test]
fn circular_shift_correlates_to_one_at_the_documented_shift() {
    let grid = Grid::try_new(12, 10, 0.5, [-3.0, -2.5]).unwrap();
    let reference = Rng(11).field(grid.len());
    // frame(X) = reference(X + s): the reported shift is s (wrapped to (-n/2, n/2])
    for (dx, dy) in [(0, 0), (1, 0), (0, 3), (-2, 4), (6, -5), (5, 5), (-7, 2)] {
        let frame: Vec<f64> = (0..grid.len())
            .map(|k| {
                let (i, j) = grid.ij(k);
                reference[grid.wrap(i as isize + dx, j as isize + dy)]
            })
            .collect();
        for definition in DEFINITIONS {
            let mut c = Correlator::try_new(&grid, &reference, definition).unwrap();
            let peak = c.correlate(&frame).unwrap();
            assert!(
                (peak.cmax - 1.0).abs() < 1e-12,
                "{definition:?}: {}",
                peak.cmax
            );
            let expect = (
                wrapped(dx.rem_euclid(12) as usize, 12),
                wrapped(dy.rem_euclid(10) as usize, 10),
            );
            assert_eq!((peak.shift_x, peak.shift_y), expect);
            assert_eq!(
                peak.shift_length(grid.h()),
                [expect.0 as f64 * 0.5, expect.1 as f64 * 0.5]
            );
        }
    }
}

#[test]
fn a_pattern_moved_forward_reports_a_negative_shift() {
    let grid = Grid::try_new(10, 8, 1.0, [0.0; 2]).unwrap();
    let bump = |ci: usize, cj: usize| {
        let mut v = grid.zeros();
        v[grid.idx(ci, cj)] = 1.0;
        v
    };
    let mut c = Correlator::try_new(&grid, &bump(2, 3), Correlation::Paper).unwrap();
    // the bump travels by (+3, +1): frame(X) = reference(X - (3, 1))
    let peak = c.correlate(&bump(5, 4)).unwrap();
    assert_eq!((peak.shift_x, peak.shift_y), (-3, -1));
    assert!((peak.cmax - 1.0).abs() < 1e-12);
}

#[test]
fn mean_removed_ignores_offset_and_gain_the_paper_definition_does_not() {
    let grid = Grid::try_new(9, 8, 1.0, [0.0; 2]).unwrap();
    let reference = Rng(3).field(grid.len());
    let frame: Vec<f64> = reference.iter().map(|v| 3.0 * v + 2.0).collect();
    let peak = |d| {
        Correlator::try_new(&grid, &reference, d)
            .unwrap()
            .correlate(&frame)
            .unwrap()
    };
    assert!((peak(Correlation::MeanRemoved).cmax - 1.0).abs() < 1e-12);
    // paper: C(0) = <r, 3r + 2> / (||r|| ||3r + 2||) < 1 by Cauchy-Schwarz (not parallel)
    let dot: f64 = reference.iter().zip(&frame).map(|(a, b)| a * b).sum();
    let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
    let c0 = dot / (norm(&reference) * norm(&frame));
    assert!(c0 < 1.0 - 1e-3);
    assert!((peak(Correlation::Paper).cmax - c0).abs() < 1e-12);
}

#[test]
fn unrelated_positive_maps_correlate_strongly_without_mean_removal() {
    // With means m_r, m_f the paper's C(s) = (N m_r m_f + x(s)) / (||r|| ||f||) where the
    // fluctuation term x(s) sums to zero over s, so Cmax >= N m_r m_f / (||r|| ||f||).
    let grid = Grid::try_new(32, 32, 1.0, [0.0; 2]).unwrap();
    let mut rng = Rng(5);
    let positive = |rng: &mut Rng| -> Vec<f64> {
        rng.field(grid.len())
            .iter()
            .map(|u| 1.0 + 0.5 * u)
            .collect()
    };
    let (r, f) = (positive(&mut rng), positive(&mut rng));
    let n = grid.len() as f64;
    let mean = |x: &[f64]| x.iter().sum::<f64>() / n;
    let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
    let bound = n * mean(&r) * mean(&f) / (norm(&r) * norm(&f));
    let paper = Correlator::try_new(&grid, &r, Correlation::Paper)
        .unwrap()
        .correlate(&f)
        .unwrap();
    let pearson = Correlator::try_new(&grid, &r, Correlation::MeanRemoved)
        .unwrap()
        .correlate(&f)
        .unwrap();
    assert!(
        bound > 0.98 && paper.cmax >= bound - 1e-12,
        "{bound} {}",
        paper.cmax
    );
    // independent white fields: the Pearson maximum over N shifts is a few / sqrt(N)
    assert!(pearson.cmax < 5.0 / n.sqrt(), "{}", pearson.cmax);
}

#[test]
fn vanishing_frames_give_zero() {
    let grid = Grid::try_new(8, 6, 1.0, [0.0; 2]).unwrap();
    let reference = Rng(9).field(grid.len());
    for definition in DEFINITIONS {
        let mut c = Correlator::try_new(&grid, &reference, definition).unwrap();
        assert_eq!(c.correlate(&grid.zeros()).unwrap().cmax, 0.0);
        assert!(c
            .correlation_map(&grid.zeros())
            .unwrap()
            .iter()
            .all(|&x| x == 0.0));
    }
    let mut c = Correlator::try_new(&grid, &reference, Correlation::MeanRemoved).unwrap();
    assert_eq!(c.correlate(&vec![0.37; grid.len()]).unwrap().cmax, 0.0);
}

// ---------------------------------------------------------------------------------
// Indicators

/// A series with strict peaks exactly at the integer times `peaks` of heights
/// `heights`, troughs of depth `low` halfway between them, ramps from/to `low` at the
/// ends: on `[t_k, t_k+1]`, `c = low + (h_k - low) f(u) + (h_k+1 - low) f(1 - u)` with
/// `f(u) = cos^2(pi u)` for `u < 1/2`, else 0. Each peak's prominence is `h_k - low`.
fn series_from_peaks(len: usize, peaks: &[usize], heights: &[f64], low: f64) -> Vec<f64> {
    let f = |u: f64| if u < 0.5 { (PI * u).cos().powi(2) } else { 0.0 };
    let mut knots = vec![(0, low)];
    knots.extend(peaks.iter().zip(heights).map(|(&t, &h)| (t, h)));
    knots.push((len - 1, low));
    let mut c = vec![low; len];
    for w in knots.windows(2) {
        let ((t0, h0), (t1, h1)) = (w[0], w[1]);
        for (t, value) in c.iter_mut().enumerate().take(t1 + 1).skip(t0) {
            let u = (t - t0) as f64 / (t1 - t0) as f64;
            *value = low + (h0 - low) * f(u) + (h1 - low) * f(1.0 - u);
        }
    }
    c
}

fn times(len: usize) -> Vec<f64> {
    (0..len).map(|k| k as f64).collect()
}

fn indicators(c: &[f64], amplitude: &[f64]) -> Indicators {
    Indicators::compute(&times(c.len()), c, amplitude, &Thresholds::default()).unwrap()
}

fn population_std(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
}

const UNSTABLE_NEW: Classification = Classification::Unstable {
    subcase: UnstableKind::NewPeriodicWave,
};
const UNSTABLE_APERIODIC: Classification = Classification::Unstable {
    subcase: UnstableKind::Aperiodic,
};

#[test]
fn decaying_cosine_with_integer_period_gives_exact_indicators() {
    // c(t) = 0.5 + 0.4 cos(2 pi t / P) - d t sampled at t = 0, 1, ..., 600. Continuous
    // maxima at t = kP - delta with the same delta every period; with P an integer the
    // sampled maxima sit at the same offset every period, so intervals are exactly P and
    // the sampled peak values drop by exactly d P per period: trend = -d.
    let (period, decay, len) = (40.0, 2e-4, 601);
    let c: Vec<f64> = times(len)
        .iter()
        .map(|t| 0.5 + 0.4 * (2.0 * PI * t / period).cos() - decay * t)
        .collect();
    let ind = indicators(&c, &vec![1.0; len]);
    // interior maxima near t = 40, ..., 560 (each followed by its trough); the one at
    // t = 600 is the last sample
    assert_eq!(ind.cycles, 14);
    assert!((ind.mean_period.unwrap() - period).abs() < 1e-9);
    assert!(ind.period_std.unwrap() < 1e-9);
    assert!(
        (ind.trend.unwrap() + decay).abs() < 1e-12,
        "{:?}",
        ind.trend
    );
    assert_eq!(ind.vanish_time, None);
    assert_eq!(ind.classification, Classification::Stable);
}

#[test]
fn decaying_cosine_with_fractional_period_is_within_the_sampling_bounds() {
    let (period, decay, len, dt) = (37.3, 3e-4, 601, 1.0);
    let c: Vec<f64> = times(len)
        .iter()
        .map(|t| 0.5 + 0.4 * (2.0 * PI * t / period).cos() - decay * t)
        .collect();
    let ind = indicators(&c, &vec![1.0; len]);
    // maxima at k P - delta (delta ~ 0.03). A maximum counts once the series has fallen
    // by the prominence p after it: 0.4 (1 - cos(2 pi x / P)) >= p takes
    // x >= x_min = P acos(1 - p / 0.4) / (2 pi) (the decay only deepens the fall), so
    // the turn at 16 P = 596.8 is not yet confirmed at t = 600: 15 cycles.
    let p = Thresholds::default().prominence;
    let x_min = period * (1.0 - p / 0.4_f64).acos() / (2.0 * PI);
    let expect = (1..)
        .take_while(|&k| k as f64 * period + x_min <= 600.0)
        .count();
    assert_eq!(expect, 15);
    assert_eq!(ind.cycles, expect);
    // c rises up to each continuous maximum t*_k = k P - delta and falls after it, so the
    // sampled maximum is one of the two samples around t*_k: |t_k - t*_k| < dt. Hence
    // each interval is within 2 dt of P and the mean interval within 2 dt / (n - 1).
    let n = ind.cycles as f64;
    let t: Vec<f64> = ind.peaks.iter().map(|p| p.0).collect();
    assert!(t
        .windows(2)
        .all(|w| (w[1] - w[0] - period).abs() < 2.0 * dt));
    assert!((ind.mean_period.unwrap() - period).abs() < 2.0 * dt / (n - 1.0));
    // The continuous peaks lie on L(t) = 0.5 + 0.4 cos(w delta) - d t (w = 2 pi / P).
    // A sampled peak t_k = t*_k + e deviates from L(t_k) by
    // 0.4 |cos(w (e - delta)) - cos(w delta)| <= 0.4 w^2 (dt + 2 delta)(dt + delta) = E
    // (mean value theorem, |sin z| <= |z|); the LS slope then moves by at most
    // E sum|t - tm| / sum (t - tm)^2.
    let w = 2.0 * PI / period;
    let delta = (decay / (0.4 * w)).asin() / w;
    let tm = t.iter().sum::<f64>() / n;
    let e = 0.4 * w * w * (dt + 2.0 * delta) * (dt + delta);
    let bound = e * t.iter().map(|x| (x - tm).abs()).sum::<f64>()
        / t.iter().map(|x| (x - tm).powi(2)).sum::<f64>();
    assert!(
        (ind.trend.unwrap() + decay).abs() <= bound,
        "{:?} vs {bound}",
        ind.trend
    );
    assert_eq!(ind.classification, Classification::Stable);
}

#[test]
fn prominence_rejects_noise_on_a_periodic_series() {
    let (period, len) = (40.0, 601);
    let mut rng = Rng(21);
    let clean: Vec<f64> = times(len)
        .iter()
        .map(|t| 0.5 + 0.4 * (2.0 * PI * t / period).cos())
        .collect();
    let noisy: Vec<f64> = clean
        .iter()
        .map(|c| c + 0.02 * (2.0 * rng.uniform() - 1.0))
        .collect();
    let amplitude = vec![1.0; len];
    let ind = indicators(&noisy, &amplitude);
    // noise of +-0.02 makes bumps of prominence <= 0.04 < 0.25; the turns have 0.8 - 0.04
    assert_eq!(ind.cycles, 14);
    assert_eq!(ind.classification, Classification::Stable);
    let bare = Thresholds {
        prominence: 0.0,
        ..Thresholds::default()
    };
    let all = Indicators::compute(&times(len), &noisy, &amplitude, &bare).unwrap();
    assert!(all.cycles > ind.cycles, "noise maxima: {}", all.cycles);
}

#[test]
fn irregular_intervals_are_aperiodic_with_the_constructed_statistics() {
    let mut rng = Rng(4);
    let mut peaks = vec![30];
    while *peaks.last().unwrap() < 540 {
        let gap = 15 + (45.0 * rng.uniform()) as usize;
        peaks.push(peaks.last().unwrap() + gap);
    }
    let heights: Vec<f64> = peaks.iter().map(|_| 0.7 + 0.25 * rng.uniform()).collect();
    let len = peaks.last().unwrap() + 30;
    let c = series_from_peaks(len, &peaks, &heights, 0.45);
    let ind = indicators(&c, &vec![1.0; len]);
    let expect: Vec<(f64, f64)> = peaks.iter().map(|&t| t as f64).zip(heights).collect();
    assert_eq!(ind.peaks, expect);
    let intervals: Vec<f64> = peaks.windows(2).map(|w| (w[1] - w[0]) as f64).collect();
    let n = peaks.len();
    let mean_period = (peaks[n - 1] - peaks[0]) as f64 / (n - 1) as f64;
    assert!((ind.mean_period.unwrap() - mean_period).abs() < 1e-12);
    let late = &intervals[n / 2..]; // intervals between the last ceil(n/2) peaks
    assert_eq!(late.len(), n.div_ceil(2) - 1);
    assert!((ind.period_std.unwrap() - population_std(late)).abs() < 1e-12);
    let cv = population_std(&intervals) / mean_period;
    assert!(
        cv > 0.2 && population_std(late) / (late.iter().sum::<f64>() / late.len() as f64) > 0.1
    );
    assert_eq!(ind.classification, UNSTABLE_APERIODIC);
}

fn two_regimes(first: (usize, f64), second: (usize, f64)) -> (Vec<usize>, Vec<f64>) {
    let (mut peaks, mut heights) = (vec![], vec![]);
    let mut t = 0;
    for _ in 0..7 {
        t += first.0;
        peaks.push(t);
        heights.push(first.1);
    }
    for _ in 0..9 {
        t += second.0;
        peaks.push(t);
        heights.push(second.1);
    }
    (peaks, heights)
}

#[test]
fn a_new_period_or_a_drop_of_the_peaks_is_a_new_periodic_wave() {
    for (second, why) in [
        ((28, 0.6), "shorter period and lower peaks"),
        ((28, 0.95), "shorter period only"),
        ((40, 0.55), "same period, correlation lost"),
    ] {
        let (peaks, heights) = two_regimes((40, 0.95), second);
        let len = peaks.last().unwrap() + 20;
        let c = series_from_peaks(len, &peaks, &heights, 0.3);
        let ind = indicators(&c, &vec![1.0; len]);
        assert_eq!(ind.cycles, 16, "{why}");
        // the last 8 peaks are all in the second regime: 7 equal intervals
        assert_eq!(ind.period_std, Some(0.0), "{why}");
        assert_eq!(ind.classification, UNSTABLE_NEW, "{why}: {ind:?}");
    }
    // the same period and peaks all along: stable
    let (peaks, heights) = two_regimes((40, 0.95), (40, 0.9));
    let len = peaks.last().unwrap() + 20;
    let c = series_from_peaks(len, &peaks, &heights, 0.3);
    assert_eq!(
        indicators(&c, &vec![1.0; len]).classification,
        Classification::Stable
    );
}

#[test]
fn extinction_within_the_window_is_vanishing() {
    let peaks: Vec<usize> = (1..=14).map(|k| 40 * k).collect();
    let heights = vec![0.9; peaks.len()];
    let len = 601;
    let c = series_from_peaks(len, &peaks, &heights, 0.45);
    let extinct_after =
        |k0: usize| -> Vec<f64> { (0..len).map(|k| if k < k0 { 0.97 } else { 0.02 }).collect() };
    let ind = indicators(&c, &extinct_after(200));
    assert_eq!(ind.vanish_time, Some(200.0));
    assert_eq!(ind.classification, Classification::Vanishing);
    // extinction after the 500-sample window is reported but does not classify
    let late = indicators(&c, &extinct_after(550));
    assert_eq!(late.vanish_time, Some(550.0));
    assert_eq!(late.classification, Classification::Stable);
    // a transient dip followed by activity is not an extinction
    let mut dip = vec![0.97; len];
    dip[100..110].fill(0.02);
    let revived = indicators(&c, &dip);
    assert_eq!(revived.vanish_time, None);
    assert_eq!(revived.classification, Classification::Stable);
}

#[test]
fn extinct_for_measures_the_trailing_extinct_stretch_as_the_indicators_define_it() {
    let grid = Grid::try_new(8, 6, 1.0, [0.0; 2]).unwrap();
    let reference = Rng(3).field(grid.len());
    let mut trace = CmaxTrace::try_new(&grid, &reference, &AnalysisConfig::default()).unwrap();
    assert_eq!(trace.extinct_for(), None);
    // relative amplitudes 1, 0.05, 0.05, 1 (revival), 0.05, 0.05, 0.05 at t = 0, 2, 4, ...
    for (k, scale) in [1.0, 0.05, 0.05, 1.0, 0.05, 0.05, 0.05]
        .into_iter()
        .enumerate()
    {
        let frame: Vec<f64> = reference.iter().map(|x| x * scale).collect();
        trace.record(2.0 * k as f64, &frame).unwrap();
        let expected = match k {
            1 | 2 => Some(2.0 * (k as f64 - 1.0)),
            4..=6 => Some(2.0 * (k as f64 - 4.0)),
            _ => None,
        };
        assert_eq!(trace.extinct_for(), expected, "sample {k}");
    }
    // the extinct stretch starts at the vanish time of the indicators
    assert_eq!(trace.indicators().unwrap().vanish_time, Some(8.0));
}

#[test]
fn too_few_cycles_over_the_vanishing_window_is_aperiodic_and_undefined_indicators_are_none() {
    let len = Thresholds::default().vanish_window;
    let c = series_from_peaks(len, &[40], &[0.9], 0.4);
    let ind = indicators(&c, &vec![1.0; len]);
    assert_eq!(ind.cycles, 1);
    assert_eq!(
        (ind.trend, ind.mean_period, ind.period_std),
        (None, None, None)
    );
    assert_eq!(ind.classification, UNSTABLE_APERIODIC);
    let json = serde_json::to_value(&ind).unwrap();
    assert!(json["trend"].is_null() && json["vanish_time"].is_null());
    assert_eq!(json["classification"], "unstable-aperiodic");
}

/// Evenly spaced peaks of height `0.9` over a floor of `0.4`, `count` of them in `len`
/// samples (`len >= 2`).
fn evenly_peaked(len: usize, count: usize) -> Vec<f64> {
    let spacing = len / (count + 1);
    let peaks: Vec<usize> = (1..=count).map(|k| k * spacing).collect();
    series_from_peaks(len, &peaks, &vec![0.9; count], 0.4)
}

#[test]
fn a_series_too_short_for_the_window_and_the_cycles_is_insufficient_data() {
    let th = Thresholds::default();
    let window = th.vanish_window;
    for len in [2, 3, 10, 100, window - 1] {
        for count in 0..th.min_cycles {
            if count > 0 && len / (count + 1) < 2 {
                continue; // no room for that many strict maxima
            }
            let c = evenly_peaked(len, count);
            let ind = indicators(&c, &vec![1.0; len]);
            assert_eq!(ind.cycles, count, "len {len}");
            assert_eq!(
                ind.classification,
                Classification::InsufficientData,
                "len {len}, {count} peaks"
            );
        }
    }
    // the same shortage of cycles over the whole window is evidence: aperiodic
    for count in 0..th.min_cycles {
        let c = evenly_peaked(window, count);
        let ind = indicators(&c, &vec![1.0; window]);
        assert_eq!(ind.classification, UNSTABLE_APERIODIC, "{count} peaks");
    }
    // a short series that counts enough cycles, or that extinguishes, is classified
    let c = evenly_peaked(100, th.min_cycles + 2);
    assert_eq!(
        indicators(&c, &[1.0; 100]).classification,
        Classification::Stable
    );
    let mut amplitude = vec![1.0; 100];
    amplitude[60..].fill(0.0);
    assert_eq!(
        indicators(&evenly_peaked(100, 1), &amplitude).classification,
        Classification::Vanishing
    );
    assert_eq!(
        Classification::InsufficientData.label(),
        "insufficient-data"
    );
    assert_eq!(
        "insufficient-data".parse::<Classification>().unwrap(),
        Classification::InsufficientData
    );
}
