//! The pinwheel protocol (`[prerun.protocol] kind = "pinwheels"`): its layout winds
//! the cell's cycle once around each centre, in opposite senses; its pre-run keeps a
//! rotating pair; its keys parse and bad values are refused naming them.

use cardiomech::electrics::observables::UpstrokeDetector;
use cardiomech::electrics::protocol::{Pinwheels, Protocol};
use cardiomech::electrics::{NoSource, TissueState};
use cardiomech::ionic::cell::{CellRun, HeldStretch, Pacing};
use cardiomech::ionic::{AlievPanfilov, FentonKarma, IonicModel, Scheme};
use cardiomech::study::Config;
use cardiomech::Grid;

const AP_PINWHEELS: Pinwheels = Pinwheels {
    cycle: 60.0,
    stimulus: 1.0,
    duration: 1.0,
    separation: 0.3,
};

/// The index of the cell-cycle sample whose `v` and states node `c` holds (the layout
/// copies samples, so the match is exact).
fn sample_of(trace: &cardiomech::ionic::cell::Trace, state: &TissueState, c: usize) -> usize {
    let ns = trace.n_states;
    let s = &state.states()[c * ns..(c + 1) * ns];
    (0..trace.len())
        .find(|&k| trace.v[k] == state.v()[c] && trace.states[k * ns..(k + 1) * ns] == *s)
        .unwrap_or_else(|| panic!("node {c} holds no sample of the cell's cycle"))
}

/// Signed number of times the samples wind round the cycle along a closed loop of
/// nodes: the sum of the index steps, each taken the short way round the cycle.
fn winding(trace: &cardiomech::ionic::cell::Trace, state: &TissueState, lp: &[usize]) -> f64 {
    let n = (trace.len() - 1) as f64;
    let ks: Vec<f64> = lp
        .iter()
        .map(|&c| sample_of(trace, state, c) as f64)
        .collect();
    let steps = ks.iter().zip(ks.iter().cycle().skip(1)).map(|(&a, &b)| {
        let d = b - a;
        d - n * (d / n).round()
    });
    steps.sum::<f64>() / n
}

/// The nodes of the square ring of half-width `r` (nodes) around node `(i0, j0)`,
/// counter-clockwise.
fn ring(grid: &Grid, (i0, j0): (usize, usize), r: usize) -> Vec<usize> {
    let r = r as isize;
    let bottom = (-r..r).map(|k| (k, -r));
    let right = (-r..r).map(|k| (r, k));
    let top = (-r + 1..=r).rev().map(|k| (k, r));
    let left = (-r + 1..=r).rev().map(|k| (-r, k));
    bottom
        .chain(right)
        .chain(top)
        .chain(left)
        .map(|(di, dj)| grid.idx((i0 as isize + di) as usize, (j0 as isize + dj) as usize))
        .collect()
}

#[test]
fn the_layout_winds_the_cells_cycle_once_round_each_centre_in_opposite_senses() {
    let grid = Grid::try_new(80, 80, 1.0, [-40.0, -40.0]).unwrap();
    let model = AlievPanfilov::default();
    let (scheme, dt) = (Scheme::SemiImplicit, 0.02);
    let state: TissueState = AP_PINWHEELS
        .initial_state(&grid, &model, scheme, dt)
        .unwrap();
    let (v0, s0) = model.resting_state();
    let trace = CellRun {
        dt,
        t_end: AP_PINWHEELS.cycle,
        scheme,
        stretch: HeldStretch::NONE,
    }
    .run_paced(&model, v0, &s0, &Pacing::single(0.12 * 60.0, 1.0, 1.0))
    .unwrap();
    // centres at Y = +-12 (0.3 of the 80-node side), X = 0: nodes (40, 52) and (40, 28)
    for r in [2, 5, 9] {
        let upper = winding(&trace, &state, &ring(&grid, (40, 52), r));
        let lower = winding(&trace, &state, &ring(&grid, (40, 28), r));
        assert!(
            (upper.abs() - 1.0).abs() < 1e-9,
            "ring {r} about the upper centre winds {upper}"
        );
        assert!(
            (upper + lower).abs() < 1e-9,
            "the lower centre winds {lower}, the upper {upper}"
        );
    }
    // a ring round both centres, or round none, does not wind
    assert!(winding(&trace, &state, &ring(&grid, (40, 40), 20)).abs() < 1e-9);
    assert!(winding(&trace, &state, &ring(&grid, (10, 10), 5)).abs() < 1e-9);
    // between the centres the phase is pi: the middle of the cycle
    let middle = sample_of(&trace, &state, grid.idx(40, 40));
    assert_eq!(middle, (trace.len() - 1) / 2);
    // far from the pair (the seam X = -40, Y = 0) the phase is near 0: the resting start
    let k = sample_of(&trace, &state, grid.idx(0, 40));
    assert!(
        k < (trace.len() - 1) / 8,
        "the seam holds sample {k} of {}",
        trace.len()
    );
}

#[test]
fn a_pinwheel_prerun_keeps_a_rotating_pair() {
    let grid = Grid::try_new(100, 100, 1.0, [-50.0, -50.0]).unwrap();
    let tissue = cardiomech::electrics::Tissue {
        grid,
        ..Default::default()
    };
    let mut stepper = tissue.stepper_with(AlievPanfilov::default()).unwrap();
    let mut state = Protocol::Pinwheels(AP_PINWHEELS)
        .run(&mut stepper, 0.0)
        .unwrap();
    let probe = grid.idx(75, 50);
    let mut detector = UpstrokeDetector::try_new(0.5).unwrap();
    while state.t() < 300.0 {
        stepper.run(&mut state, 50, &NoSource).unwrap();
        detector.push(state.t(), state.v()[probe]).unwrap();
    }
    // Aliev–Panfilov spirals turn in about 30 time units (docs/results.md)
    let n = detector.upstrokes().len();
    assert!(n >= 6, "{n} upstrokes in 300 time units");
    let period = detector.period().unwrap();
    assert!((20.0..50.0).contains(&period), "period {period}");
}

#[test]
fn the_pinwheel_keys_parse_and_bad_values_are_refused_naming_them() {
    let text = "[prerun.protocol]\nkind = \"pinwheels\"\ncycle = 300.0\nseparation = 0.4\n";
    let config = Config::from_toml_str(text).unwrap();
    let Protocol::Pinwheels(p) = config.prerun.protocol else {
        panic!("{:?}", config.prerun.protocol)
    };
    assert_eq!(
        p,
        Pinwheels {
            cycle: 300.0,
            separation: 0.4,
            ..Pinwheels::default()
        }
    );
    let again = Config::from_toml_str(&config.to_toml_complete()).unwrap();
    assert_eq!(again.prerun.protocol, config.prerun.protocol);
    let grid = Grid::try_new(20, 20, 1.0, [0.0, 0.0]).unwrap();
    let fk = FentonKarma::MODIFIED_BEELER_REUTER;
    for (key, value) in [
        ("cycle", "0.0"),
        ("duration", "-1.0"),
        ("separation", "1.0"),
        ("stimulus", "nan"),
    ] {
        let text = format!("[prerun.protocol]\nkind = \"pinwheels\"\n{key} = {value}\n");
        let config = Config::from_toml_str(&text);
        let message = match config {
            Err(e) => e.to_string(),
            Ok(c) => {
                let Protocol::Pinwheels(p) = c.prerun.protocol else {
                    unreachable!()
                };
                p.initial_state::<f64, _>(&grid, &fk, Scheme::RushLarsen, 0.1)
                    .unwrap_err()
                    .to_string()
            }
        };
        assert!(message.contains(key), "{key} = {value}: {message}");
        assert_eq!(message.lines().count(), 1, "{message}");
    }
    let unknown = "[prerun.protocol]\nkind = \"pinwheels\"\nperiod = 3.0\n";
    let message = Config::from_toml_str(unknown).unwrap_err().to_string();
    assert!(message.contains("period"), "{message}");
}
