//! The coupled stepper with `f32` electrical fields (`[coupling] precision = "f32"`):
//! it tracks the `f64` run to within the accumulated `f32` round-off, its state holds
//! `f32` values only, it is bitwise independent of the thread count, and it restarts
//! bitwise from a checkpoint.

mod common;

use cardiomech::coupled::CoupledState;
use cardiomech::electrics::TissueState;
use cardiomech::io::Metadata;
use cardiomech::real::{Precision, Real};
use cardiomech::study::{self, Config, PaperStepper, SimulateOptions};

/// The small tissue with a strong coupling (the tissue deforms, the SAC is on).
fn config() -> Config {
    let mut config = common::small_config();
    config.set_beta(0.25).unwrap();
    config.set_gs(0.3);
    config
}

const INTERVALS: u64 = 8;

fn stepper<T: Real>(config: &Config) -> PaperStepper<T> {
    study::paper_stepper_in(config).unwrap()
}

/// `intervals` mechanics intervals of `config` from `init` in precision `T` on
/// `threads` threads.
fn run_of<T: Real>(
    config: &Config,
    init: &TissueState,
    intervals: u64,
    threads: usize,
) -> CoupledState {
    common::in_pool(threads, || {
        let mut stepper = stepper::<T>(config);
        let mut state = stepper.state_from(init.clone());
        stepper.run(&mut state, intervals, &mut []).unwrap();
        state
    })
}

/// [`run_of`] of [`config`].
fn run<T: Real>(init: &TissueState, intervals: u64, threads: usize) -> CoupledState {
    run_of::<T>(&config(), init, intervals, threads)
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

fn max_abs_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

fn all_f32(x: &[f64]) -> bool {
    x.iter().all(|&v| f64::from(v as f32) == v)
}

#[test]
fn f32_electrics_track_f64_hold_f32_values_and_do_not_depend_on_threads() {
    let init = cardiomech::study::prerun_state(&config()).unwrap();
    let reference = run::<f64>(&init, INTERVALS, 2);
    let one = run::<f32>(&init, INTERVALS, 1);
    let two = run::<f32>(&init, INTERVALS, 2);
    assert_eq!(
        bits(one.tissue.v()),
        bits(two.tissue.v()),
        "f32: 1 and 2 threads"
    );
    assert_eq!(bits(one.tissue.states()), bits(two.tissue.states()));
    assert_eq!(bits(&one.displacement), bits(&two.displacement));
    assert!(all_f32(one.tissue.v()) && all_f32(one.tissue.states()));

    let steps = INTERVALS as f64 * config().coupling.mechanics_interval as f64;
    let dv = max_abs_difference(one.tissue.v(), reference.tissue.v());
    let dw = max_abs_difference(one.tissue.states(), reference.tissue.states());
    let u_scale = reference
        .displacement
        .iter()
        .fold(0.0f64, |m, u| m.max(u.abs()));
    let du = max_abs_difference(&one.displacement, &reference.displacement) / u_scale;
    println!("f32 vs f64 after {steps} steps: max |dv| {dv:e}, |dw| {dw:e}, |du|/|u| {du:e}");
    // the run is not trivial, and f32 is not f64 in disguise
    assert!(u_scale > 1e-3 && dv > 0.0);
    // the same bound as the rigid f32 tissue (tests/tissue.rs): a few f32 ulps of an
    // O(1) value per electrical step, accumulated linearly over the steps
    let bound = steps * 4.0 * f64::from(f32::EPSILON);
    assert!(
        dv < bound && dw < bound,
        "dv {dv:e}, dw {dw:e} vs {bound:e}"
    );
    assert!(du < bound, "du {du:e} vs {bound:e}");
}

#[test]
fn an_f32_coupled_state_restarts_bitwise_from_a_checkpoint() {
    let config = config();
    let init = cardiomech::study::prerun_state(&config).unwrap();
    let straight = run::<f32>(&init, INTERVALS, 2);
    let half = run::<f32>(&init, INTERVALS / 2, 2);
    let meta = Metadata::new("aliev-panfilov coupled", config.tissue.grid, 0.0, 0);
    let chk = half.to_checkpoint(meta);

    let mut second = stepper::<f32>(&config);
    let mut resumed = CoupledState::from_checkpoint(
        &chk,
        second.grid(),
        &second.mechanics_grid().clone(),
        second.ionic(),
    )
    .unwrap();
    assert_eq!(resumed, half);
    second.resume(&resumed).unwrap();
    second.run(&mut resumed, INTERVALS, &mut []).unwrap();
    assert_eq!(bits(resumed.tissue.v()), bits(straight.tissue.v()));
    assert_eq!(
        bits(resumed.tissue.states()),
        bits(straight.tissue.states())
    );
    assert_eq!(bits(&resumed.displacement), bits(&straight.displacement));
}

#[test]
fn the_complete_default_configuration_names_both_precisions_and_parses_back() {
    let text = Config::default().to_toml_complete();
    let tables: toml::Table = toml::from_str(&text).unwrap();
    for table in ["prerun", "coupling"] {
        assert_eq!(tables[table]["precision"].as_str(), Some("f64"), "{table}");
    }
    let parsed: Config = toml::from_str(&text).unwrap();
    assert_eq!(parsed, Config::default());
    let mut single = Config::default();
    single.coupling.precision = Precision::F32;
    let parsed: Config = toml::from_str(&single.to_toml_complete()).unwrap();
    assert_eq!(parsed, single);
}

#[test]
fn the_precision_key_selects_f32_and_is_left_out_when_f64() {
    let mut config = config();
    assert!(!config.to_toml().contains("precision"));
    let parsed: Config = toml::from_str("[coupling]\nprecision = \"f32\"\n").unwrap();
    assert_eq!(parsed.coupling.precision, Precision::F32);
    assert!(parsed.to_toml().contains("precision = \"f32\""));

    config.coupling.t_end = 40.0;
    let init = cardiomech::study::prerun_state(&config).unwrap();
    let simulate = |config: &Config| {
        study::simulate(
            config,
            init.clone(),
            SimulateOptions::default(),
            &mut |_, _| {},
        )
        .unwrap()
    };
    let double = simulate(&config);
    config.coupling.precision = Precision::F32;
    let single = simulate(&config);
    // the f32 run is the f32 stepper's, and its Cmax (a normalised correlation, so
    // Lipschitz in v with a constant of order 1) differs from the f64 one by about the
    // size of the field differences above (a few 1e-5): round-off, not another run
    let direct = run::<f32>(&init, 40, 2);
    assert_eq!(bits(single.state().tissue.v()), bits(direct.tissue.v()));
    let cmax = |s: &study::Simulation| -> Vec<f64> {
        s.trace().samples().iter().map(|p| p.peak.cmax).collect()
    };
    let dc = max_abs_difference(&cmax(&single), &cmax(&double));
    println!("f32 vs f64 Cmax over 40 intervals: max difference {dc:e}");
    assert!(dc > 0.0 && dc < 1e-3, "{dc:e}");
}

/// The coupled run (both precisions) on a tissue that 2 and 3 threads cut into different
/// bands: bitwise the same state.
#[test]
fn coupled_runs_on_several_bands_do_not_depend_on_threads() {
    let mut config = common::multi_band_config();
    config.set_beta(0.25).unwrap();
    config.set_gs(0.3);
    let [two, three] = common::band_layouts(&config);
    assert_ne!(two, three, "2 and 3 threads split the rows differently");
    assert!(two.1 > 1 && three.1 > 1, "several bands: {two:?} {three:?}");
    let init = cardiomech::study::prerun_state(&config).unwrap();
    for single in [false, true] {
        let run = |threads| match single {
            false => run_of::<f64>(&config, &init, 4, threads),
            true => run_of::<f32>(&config, &init, 4, threads),
        };
        let (a, b) = (run(2), run(3));
        assert_eq!(bits(a.tissue.v()), bits(b.tissue.v()), "f32 {single}");
        assert_eq!(
            bits(a.tissue.states()),
            bits(b.tissue.states()),
            "f32 {single}"
        );
        assert_eq!(bits(&a.displacement), bits(&b.displacement), "f32 {single}");
    }
}
