//! Ending a coupled run early once its activity has died out
//! (`[coupling] stop_after_extinction`): the analysis must not change.

mod common;

use cardiomech::electrics::TissueState;
use cardiomech::study::{self, Config, SimulateOptions, Simulation};

/// A strongly coupled case on the small tissue whose spiral pair dies out early.
fn dying_config(stop_after_extinction: f64) -> Config {
    let mut config = common::small_config();
    config.set_beta(0.45).unwrap();
    config.set_gs(0.5);
    config.coupling.t_end = 200.0;
    config.coupling.stop_after_extinction = stop_after_extinction;
    config
}

fn init() -> TissueState {
    cardiomech::study::prerun_state(&dying_config(f64::INFINITY)).unwrap()
}

fn simulate(config: &Config, init: &TissueState) -> Simulation {
    study::simulate(
        config,
        init.clone(),
        SimulateOptions::default(),
        &mut |_, _| {},
    )
    .unwrap()
}

#[test]
fn a_run_that_dies_out_ends_early_with_the_same_indicators() {
    let init = init();
    let full = simulate(&dying_config(f64::INFINITY), &init);
    let full_summary = full.summary();
    let vanish = full_summary
        .analysis
        .indicators
        .vanish_time
        .expect("the test case must die out");
    assert!(!full_summary.stopped_early);
    assert_eq!(full_summary.intervals, 200);

    let window = 20.0;
    let early = simulate(&dying_config(window), &init);
    let summary = early.summary();
    assert!(summary.stopped_early);
    // mechanics_dt = 1: the run stops at the first sample `window` after extinction
    assert_eq!(summary.intervals as f64, vanish + window);
    assert_eq!(summary.analysis, full_summary.analysis);
    assert_eq!(summary.max_abs_j_minus_1, full_summary.max_abs_j_minus_1);
    // the recorded series is the full run's, cut where the run stopped
    let (cut, whole) = (early.trace().samples(), full.trace().samples());
    assert_eq!(cut, &whole[..cut.len()]);
}

#[test]
fn a_run_that_stays_alive_is_not_stopped() {
    let mut config = common::small_config();
    config.coupling.t_end = 60.0;
    config.coupling.stop_after_extinction = 0.0;
    let run = simulate(&config, &cardiomech::study::prerun_state(&config).unwrap());
    assert!(run.summary().analysis.indicators.vanish_time.is_none());
    assert!(!run.summary().stopped_early);
    assert_eq!(run.summary().intervals, 60);
}

#[test]
fn invalid_run_lengths_are_refused() {
    let init = init();
    for (t_end, stop) in [
        (0.0, 50.0),
        (f64::NAN, 50.0),
        (100.0, -1.0),
        (100.0, f64::NAN),
    ] {
        let mut config = dying_config(stop);
        config.coupling.t_end = t_end;
        let result = study::simulate(
            &config,
            init.clone(),
            SimulateOptions::default(),
            &mut |_, _| {},
        );
        assert!(
            result.is_err(),
            "t_end {t_end}, stop_after_extinction {stop}"
        );
    }
}
