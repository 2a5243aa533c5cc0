//! The tips and the pseudo-ECG of whole cases: against the probes' period, switched off,
//! and bad `[output]` keys.

mod common;

use cardiomech::electrics::observables::{PhaseSingularities, UpstrokeDetector};
use cardiomech::electrics::tissue::TissueState;
use cardiomech::measure::TipTracker;
use cardiomech::study::{self, Config, SimulateOptions, Simulation, TipsSummary};
use std::sync::OnceLock;

/// The small tissue's spiral pair after a pre-run of 400 (the default 60 leaves the
/// broken wave still curling: its tips drift and turn slower than the pair will).
fn init() -> &'static TissueState {
    static INIT: OnceLock<TissueState> = OnceLock::new();
    INIT.get_or_init(|| {
        let mut config = common::small_config();
        config.prerun.t_end = 400.0;
        study::prerun_state(&config).unwrap()
    })
}

fn simulate(config: &Config) -> Simulation {
    study::simulate(
        config,
        init().clone(),
        SimulateOptions::default(),
        &mut |_, _| {},
    )
    .unwrap()
}

/// The small tissue, rigid (beta = Gs = 0), for `t_end`.
fn rigid(t_end: f64) -> Config {
    let mut config = common::small_config();
    config.set_beta(0.0).unwrap();
    config.set_gs(0.0);
    config.coupling.t_end = t_end;
    config
}

/// Two tips of opposite charges at every sample of `simulation`, the same two for the
/// whole run; their statistics.
fn assert_a_lasting_pair(simulation: &Simulation) -> &TipsSummary {
    let tracker = simulation.measurements().tips().unwrap();
    assert!(
        tracker.counts().iter().all(|c| c[1] == 2.0),
        "{:?}",
        tracker.events()
    );
    let tips = simulation.summary().tips.as_ref().unwrap();
    assert_eq!((tips.births, tips.deaths, tips.collisions), (2, 0, 0));
    assert_eq!(tips.tracks[0].charge, -tips.tracks[1].charge);
    assert_eq!(tips.lifetime_min, Some(simulation.summary().t_end));
    tips
}

#[test]
fn the_rigid_pair_of_the_small_tissue_keeps_its_two_tips() {
    // at h = 2 the pair meanders widely (periods 45-48 at the probes and the tips):
    // only the topology is asserted here, the period on the paper's tissue below
    assert_a_lasting_pair(&simulate(&rigid(300.0)));
}

/// The paper's rigid spiral pair (`cardiomech init`, 200 x 200, h = 1): two tips for
/// the whole run, turning with the period `v` has at the probe, within 1 %. About a
/// minute: `cargo test --release --test measurements -- --ignored`.
#[test]
#[ignore]
fn the_rigid_pair_of_init_turns_with_the_probes_period() {
    let mut config = Config::default();
    let init = study::prerun_state(&config).unwrap();
    config.set_beta(0.0).unwrap();
    config.set_gs(0.0);
    config.coupling.t_end = 300.0;
    let simulation =
        study::simulate(&config, init, SimulateOptions::default(), &mut |_, _| {}).unwrap();
    let tips = assert_a_lasting_pair(&simulation);
    // the period of v at the probe (0, 0), from its upstrokes: independent of the tips
    let rows = simulation.recorder().probe_rows();
    let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let v: Vec<f64> = rows.iter().map(|r| r[1]).collect();
    let probe = UpstrokeDetector::from_series(0.5, &t, &v)
        .unwrap()
        .period()
        .unwrap();
    for track in &tips.tracks {
        let period = track.period.unwrap();
        assert!(
            (period / probe - 1.0).abs() < 0.01,
            "tip {period} vs probe {probe}"
        );
    }
}

#[test]
fn measurements_turned_off_write_nothing_and_change_no_result() {
    let on = simulate(&rigid(40.0));
    let mut config = rigid(40.0);
    config.output.tips = false;
    config.output.electrodes.clear();
    let off = simulate(&config);
    assert!(off.measurements().tips().is_none() && off.measurements().ecg().is_none());
    assert!(off.summary().tips.is_none());
    assert_eq!(off.trace().samples(), on.trace().samples());
    assert_eq!(off.recorder().probe_rows(), on.recorder().probe_rows());
    let dir = common::fresh_dir("measurements-tests", "off");
    off.write_measurements(&dir).unwrap();
    for name in [
        "tips.csv",
        "tip_events.csv",
        "tips.png",
        "ecg.csv",
        "ecg.png",
    ] {
        assert!(!dir.join(name).exists(), "{name}");
    }
    on.write_measurements(&dir).unwrap();
    let ecg = std::fs::read_to_string(dir.join("ecg.csv")).unwrap();
    // t = 0 and every interval after it
    assert_eq!(ecg.lines().count(), 1 + 1 + on.summary().intervals as usize);
    assert_eq!(ecg.lines().next().unwrap(), "t,phi0,phi1");
}

#[test]
fn skipping_the_ecg_leaves_the_summary_and_the_trace_bit_for_bit() {
    // a contracting tissue, the ECG in the deformed configuration (its default)
    let mut config = common::small_config();
    config.coupling.t_end = 40.0;
    let run = |skip_ecg| {
        let options = SimulateOptions {
            skip_ecg,
            ..SimulateOptions::default()
        };
        study::simulate(&config, init().clone(), options, &mut |_, _| {}).unwrap()
    };
    let (with, without) = (run(false), run(true));
    assert!(with.measurements().ecg().is_some());
    assert!(without.measurements().ecg().is_none());
    assert!(without.measurements().tips().is_some());
    assert_eq!(without.trace().samples(), with.trace().samples());
    assert_eq!(
        without.recorder().probe_rows(),
        with.recorder().probe_rows()
    );
    let untimed = |s: &Simulation| {
        let mut json = serde_json::to_value(s.summary()).unwrap();
        let map = json.as_object_mut().unwrap();
        assert!(map.remove("timings").is_some() && map.remove("seconds").is_some());
        json
    };
    assert_eq!(untimed(&without), untimed(&with));
}

#[test]
fn the_ecg_of_a_contracting_tissue_differs_from_the_reference_one_only_when_it_moves() {
    let mut config = common::small_config();
    config.coupling.t_end = 30.0;
    config.output.tips = false;
    let deformed = simulate(&config);
    config.output.ecg_configuration = cardiomech::measure::ecg::EcgConfiguration::Reference;
    let reference = simulate(&config);
    let (d, r) = (
        deformed.measurements().ecg().unwrap(),
        reference.measurements().ecg().unwrap(),
    );
    // the first sample is the tissue at rest: the same numbers
    assert_eq!(d.rows()[0], r.rows()[0]);
    // then it contracts (|J - 1| > 0) and the electrodes see it move
    assert!(deformed.summary().max_abs_j_minus_1 > 1e-3);
    let last = d.rows().len() - 1;
    let change = (d.rows()[last][1] - r.rows()[last][1]).abs();
    assert!(change > 1e-6 * r.rows()[last][1].abs(), "{change}");
}

#[test]
fn bad_output_keys_are_refused_naming_the_key() {
    type Spoil = fn(&mut Config);
    let cases: [(&str, Spoil); 5] = [
        ("[output] electrodes", |c| {
            c.output.electrodes = vec![[0.0, 0.0, 0.0]]
        }),
        ("[output] electrodes", |c| {
            c.output.electrodes = vec![[f64::NAN, 0.0, 1.0]]
        }),
        ("[output] tip_link_radius", |c| {
            c.output.tip_link_radius = -1.0
        }),
        ("[output] tip_reference", |c| {
            c.output.tip_reference = [f64::INFINITY, 0.5]
        }),
        ("[output] ecg_every", |c| c.output.ecg_every = 0),
    ];
    for (key, spoil) in cases {
        let mut config = rigid(10.0);
        spoil(&mut config);
        let err = study::simulate(
            &config,
            init().clone(),
            SimulateOptions::default(),
            &mut |_, _| {},
        )
        .err()
        .unwrap()
        .to_string();
        assert!(err.contains(key), "{key}: {err}");
    }
}

/// Records `v` after every interval.
struct Potentials(Vec<(f64, Vec<f64>)>);

impl cardiomech::coupled::Observer for Potentials {
    fn observe(&mut self, sample: &cardiomech::coupled::Sample<'_>) -> cardiomech::Result<()> {
        let tissue = &sample.state.tissue;
        self.0.push((tissue.t(), tissue.v().to_vec()));
        Ok(())
    }
}

/// Tips from `v` and the potential `tip_delay` earlier (`[output] tip_delay`): the run's
/// tracker sees exactly the pairs `(v(t), v(t - tau))` for `t >= tau`, `tau` in whole
/// intervals, as a tracker fed by hand from the run's own maps (the delay's
/// bookkeeping: start, alignment, no sample lost or repeated); the other results do
/// not change.
#[test]
fn the_delayed_potential_pairs_each_map_with_the_one_tau_earlier() {
    let recovery = simulate(&rigid(60.0));
    let mut config = rigid(60.0);
    config.output.tip_delay = 7.0;
    let mut maps = Potentials(vec![(0.0, init().v().to_vec())]);
    let delayed = study::simulate_observed(
        &config,
        init().clone(),
        SimulateOptions::default(),
        &mut |_, _| {},
        &mut [&mut maps],
    )
    .unwrap();
    let grid = config.tissue.grid;
    let detector = PhaseSingularities::try_new(grid, config.output.tip_reference).unwrap();
    let mut by_hand = TipTracker::try_new(detector, config.output.tip_link_radius).unwrap();
    for k in 7..maps.0.len() {
        // reference positions only (the deformed ones need each sample's displacement)
        let (t, v) = &maps.0[k];
        by_hand.track(*t, v, &maps.0[k - 7].1, None).unwrap();
    }
    let run = delayed.measurements().tips().unwrap();
    assert_eq!(run.counts(), by_hand.counts());
    let positions = |t: &TipTracker| -> Vec<_> {
        t.rows()
            .iter()
            .map(|r| (r.t, r.id, r.charge, r.position, r.phase))
            .collect()
    };
    assert_eq!(positions(run), positions(&by_hand));
    assert_eq!(run.counts()[0][0], 7.0, "tracked from t = tau on");
    assert_eq!(delayed.trace().samples(), recovery.trace().samples());
    assert_eq!(
        delayed.recorder().probe_rows(),
        recovery.recorder().probe_rows()
    );
}

/// The deformed-configuration conduction velocity of a run (`cv_deformed.npy`,
/// `cv_*_fibre_deformed`) takes each node's `F` of its activation: on the rigid tissue
/// (`F = I` exactly) it is the reference one bit for bit; on a contracting tissue it
/// differs from it where the tissue has moved.
#[test]
fn a_run_records_the_deformed_conduction_velocity() {
    use cardiomech::measure::activation::conduction_velocity;
    use cardiomech::study::CV_MAX_DELAY;
    // the reference and the deformed speed of one beat of a run
    let speeds = |simulation: &Simulation, beat: usize| {
        let times = simulation.measurements().activation().unwrap();
        let beats = &times.beats()[beat];
        let reference = conduction_velocity(times.grid(), beats, None, CV_MAX_DELAY).unwrap();
        let deformed = times
            .deformed_velocity(beat, CV_MAX_DELAY)
            .unwrap()
            .unwrap();
        (reference.0, deformed.0)
    };
    let mut config = rigid(80.0);
    config.output.activation = true;
    let rigid_run = simulate(&config);
    let beats = rigid_run.measurements().activation().unwrap().beats().len();
    assert!(beats > 0);
    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    for beat in 0..beats {
        let (reference, deformed) = speeds(&rigid_run, beat);
        assert_eq!(bits(&deformed), bits(&reference), "beat {beat}");
    }
    let summary = rigid_run.summary().activation.clone().unwrap();
    assert_eq!(summary.cv_along_fibre_deformed, summary.cv_along_fibre);
    assert!(summary.cv_along_fibre.is_some());
    config.set_beta(0.3).unwrap();
    let contracting = simulate(&config);
    let last = contracting
        .measurements()
        .activation()
        .unwrap()
        .beats()
        .len()
        - 1;
    let (reference, deformed) = speeds(&contracting, last);
    let differ = reference
        .iter()
        .zip(&deformed)
        .filter(|(a, b)| a.is_finite() && b.is_finite() && (*a - *b).abs() > 1e-6 * a.abs())
        .count();
    assert!(
        differ > 0,
        "the contracted tissue conducts at another speed in space"
    );
}

/// `init`'s tips are the singularities about `[output] tip_reference` (as the run's): a
/// reference outside every action potential's loop has none, the default the pair's two.
#[test]
fn init_finds_its_tips_about_the_configured_reference() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = common::small_config();
    config.prerun.t_end = 400.0;
    let (_, summary) = study::run_init(&config, &dir.path().join("default")).unwrap();
    assert_eq!(summary.tips.len(), 2, "{:?}", summary.tips);
    config.output.tip_reference = [5.0, 5.0];
    let (_, outside) = study::run_init(&config, &dir.path().join("outside")).unwrap();
    assert!(outside.tips.is_empty(), "{:?}", outside.tips);
}
