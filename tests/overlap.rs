//! `CoupledStepper::run` solves the mechanics of the next interval while the observers of
//! the current one run: it must give bitwise the states and samples of the sequential
//! semantics (`advance_interval`, then every observer in order; written out here as the
//! reference), outside any pool and in pools of 1 and 2 threads, and keep the meaning of
//! an early stop, of an observer's error and of a failed solve.
//!
//! The tissue is the shared 40 x 40 one (mechanics 10 x 10) after its broken-wave
//! pre-run, so an interval costs a few milliseconds.

mod common;

use std::cell::RefCell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;
use std::time::Duration;

use cardiomech::constitutive::PaperMaterial;
use cardiomech::coupled::{CoupledState, CoupledStepper, IntervalReport, Observer, Sample};
use cardiomech::electrics::TissueState;
use cardiomech::ionic::AlievPanfilov;
use cardiomech::kinematics::{ActivationLaw, LinearActivation};
use cardiomech::study::{self, Config, PaperStepper};
use cardiomech::{Error, Result};

const INTERVALS: u64 = 10;

fn config() -> Config {
    let mut config = common::small_config();
    config.set_beta(0.2).unwrap();
    config.set_gs(0.3);
    config
}

fn init() -> &'static TissueState {
    static INIT: OnceLock<TissueState> = OnceLock::new();
    INIT.get_or_init(|| cardiomech::study::prerun_state(&config()).unwrap())
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// A state, bit for bit.
#[derive(PartialEq)]
struct StateBits {
    intervals: u64,
    t: u64,
    v: Vec<u64>,
    states: Vec<u64>,
    displacement: Vec<u64>,
    previous_displacement: Option<Vec<u64>>,
}

impl StateBits {
    fn of(state: &CoupledState) -> Self {
        Self {
            intervals: state.intervals,
            t: state.tissue.t().to_bits(),
            v: bits(state.tissue.v()),
            states: bits(state.tissue.states()),
            displacement: bits(&state.displacement),
            previous_displacement: state.previous_displacement.as_deref().map(bits),
        }
    }
}

/// What one observer saw in one sample, bit for bit (everything but wall times: the
/// stepper's timings and those of the Newton report).
struct Seen {
    observer: usize,
    state: StateBits,
    jacobian: Vec<u64>,
    fibre_invariant: Vec<u64>,
    report: IntervalReport,
}

/// An observer that logs what it sees into a log shared with the other observers
/// (through a `RefCell`, so it is not `Send`: `run` must not need it), and optionally
/// wants to stop once it has seen `stop_after` intervals or fails on the sample after
/// `fail_at` intervals.
struct Watcher<'a> {
    observer: usize,
    log: &'a RefCell<Vec<Seen>>,
    stop_after: Option<u64>,
    fail_at: Option<u64>,
    seen: u64,
}

impl<'a> Watcher<'a> {
    fn new(observer: usize, log: &'a RefCell<Vec<Seen>>) -> Self {
        Self {
            observer,
            log,
            stop_after: None,
            fail_at: None,
            seen: 0,
        }
    }
}

/// `report` with the wall times of its Newton solve zeroed.
fn without_times(report: &IntervalReport) -> IntervalReport {
    let mut report = report.clone();
    let newton = &mut report.newton;
    for time in [
        &mut newton.assembly_time,
        &mut newton.solve_time,
        &mut newton.factorisation_time,
        &mut newton.total_time,
    ] {
        *time = Duration::ZERO;
    }
    report
}

/// The error of a failing [`Watcher`].
fn observer_failure(intervals: u64) -> Error {
    Error::InvalidParameter {
        name: "observer failure",
        value: intervals as f64,
        reason: "test observer fails here",
    }
}

impl Observer for Watcher<'_> {
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()> {
        self.log.borrow_mut().push(Seen {
            observer: self.observer,
            state: StateBits::of(sample.state),
            jacobian: bits(sample.deformation.jacobian()),
            fibre_invariant: bits(sample.deformation.fibre_invariant()),
            report: without_times(sample.report),
        });
        self.seen = sample.state.intervals;
        match self.fail_at {
            Some(k) if k == self.seen => Err(observer_failure(k)),
            _ => Ok(()),
        }
    }

    fn wants_stop(&self) -> bool {
        self.stop_after.is_some_and(|k| self.seen >= k)
    }
}

/// The sequential semantics of `run`, the reference: before every interval ask the
/// observers whether to stop, `advance_interval`, then hand the sample to every
/// observer in order.
fn run_by_hand<M, E, A>(
    stepper: &mut CoupledStepper<M, E, A>,
    state: &mut CoupledState,
    intervals: u64,
    observers: &mut [&mut dyn Observer],
) -> Result<bool>
where
    M: cardiomech::ionic::IonicModel<f64>,
    E: cardiomech::constitutive::StrainEnergy,
    A: ActivationLaw,
{
    while state.intervals < intervals {
        if observers.iter().any(|o| o.wants_stop()) {
            return Ok(true);
        }
        let report = stepper.advance_interval(state)?;
        let sample = Sample {
            state,
            grid: stepper.grid(),
            mechanics_grid: stepper.mechanics_grid(),
            deformation: stepper.deformation(),
            report: &report,
            timings: stepper.timings(),
        };
        for observer in observers.iter_mut() {
            observer.observe(&sample)?;
        }
    }
    Ok(false)
}

/// How a run ended, what the observers saw, the final state and the stepper's
/// deformation (its Jacobian), all comparable bit for bit.
struct Outcome {
    ended: std::result::Result<bool, String>,
    log: Vec<Seen>,
    state: StateBits,
    jacobian: Vec<u64>,
}

/// Drives a fresh stepper from `init` with two [`Watcher`]s, the second configured by
/// `configure`, either through `run` (`overlapped`) or [`run_by_hand`].
fn drive<M, E, A>(
    mut stepper: CoupledStepper<M, E, A>,
    overlapped: bool,
    configure: impl Fn(&mut Watcher<'_>),
) -> Outcome
where
    M: cardiomech::ionic::IonicModel<f64>,
    E: cardiomech::constitutive::StrainEnergy,
    A: ActivationLaw,
{
    let mut state = stepper.state_from(init().clone());
    let log = RefCell::new(Vec::new());
    let mut first = Watcher::new(0, &log);
    let mut second = Watcher::new(1, &log);
    configure(&mut second);
    let observers: &mut [&mut dyn Observer] = &mut [&mut first, &mut second];
    let ended = if overlapped {
        stepper.run(&mut state, INTERVALS, observers)
    } else {
        run_by_hand(&mut stepper, &mut state, INTERVALS, observers)
    };
    Outcome {
        ended: ended.map_err(|e| e.to_string()),
        log: log.into_inner(),
        state: StateBits::of(&state),
        jacobian: bits(stepper.deformation().jacobian()),
    }
}

/// Asserts `outcome == reference`, naming the first difference (the fields are long).
fn assert_same(outcome: &Outcome, reference: &Outcome, context: &str) {
    assert_eq!(outcome.ended, reference.ended, "{context}: end");
    assert_eq!(outcome.log.len(), reference.log.len(), "{context}: samples");
    for (k, (seen, expected)) in outcome.log.iter().zip(&reference.log).enumerate() {
        let what = format!("{context}: sample {k} (observer {})", expected.observer);
        assert_eq!(seen.observer, expected.observer, "{what}: order");
        assert!(seen.state == expected.state, "{what}: state");
        assert!(seen.jacobian == expected.jacobian, "{what}: J");
        assert!(
            seen.fibre_invariant == expected.fibre_invariant,
            "{what}: Ic"
        );
        assert_eq!(seen.report, expected.report, "{what}: report");
    }
    assert!(outcome.state == reference.state, "{context}: final state");
    assert!(outcome.jacobian == reference.jacobian, "{context}: final J");
}

fn paper_stepper() -> PaperStepper {
    study::paper_stepper(&config()).unwrap()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

/// The paper's case through `run`, outside any pool and in pools of 1 and 2 threads,
/// each compared with the sequential reference.
fn assert_run_matches_by_hand(configure: impl Fn(&mut Watcher<'_>) + Sync) -> Outcome {
    let reference = drive(paper_stepper(), false, &configure);
    assert_same(
        &drive(paper_stepper(), true, &configure),
        &reference,
        "global pool",
    );
    for threads in [1, 2] {
        let outcome = pool(threads).install(|| drive(paper_stepper(), true, &configure));
        assert_same(&outcome, &reference, &format!("{threads} threads"));
    }
    reference
}

#[test]
fn run_gives_bitwise_the_sequential_samples_and_state() {
    let reference = assert_run_matches_by_hand(|_| {});
    assert_eq!(reference.ended, Ok(false));
    assert_eq!(reference.state.intervals, INTERVALS);
    // both observers saw every interval, in order
    let order: Vec<(u64, usize)> = reference
        .log
        .iter()
        .map(|s| (s.state.intervals, s.observer))
        .collect();
    let expected: Vec<(u64, usize)> = (1..=INTERVALS).flat_map(|k| [(k, 0), (k, 1)]).collect();
    assert_eq!(order, expected);
    // the case is not trivial: the tissue deforms and every interval solved
    let last = &reference.log.last().unwrap().state;
    assert!(last
        .displacement
        .iter()
        .any(|&u| f64::from_bits(u).abs() > 1e-3));
    assert!(reference.log.iter().all(|s| s.report.newton.converged));
}

#[test]
fn an_observer_that_wants_to_stop_leaves_the_state_it_saw() {
    let k = 4;
    let reference = assert_run_matches_by_hand(|w| w.stop_after = Some(k));
    assert_eq!(reference.ended, Ok(true));
    assert_eq!(reference.state.intervals, k);
    assert_eq!(reference.log.len(), 2 * k as usize);
    // the discarded speculative solve leaves no trace: the stopped run continued with
    // observers that do not stop is the uninterrupted run
    let mut straight = paper_stepper();
    let mut uninterrupted = straight.state_from(init().clone());
    straight
        .run(&mut uninterrupted, INTERVALS, &mut [])
        .unwrap();
    let mut stepper = paper_stepper();
    let mut state = stepper.state_from(init().clone());
    let log = RefCell::new(Vec::new());
    let mut stopper = Watcher::new(0, &log);
    stopper.stop_after = Some(k);
    assert!(stepper
        .run(&mut state, INTERVALS, &mut [&mut stopper])
        .unwrap());
    assert!(!stepper.run(&mut state, INTERVALS, &mut []).unwrap());
    assert!(StateBits::of(&state) == StateBits::of(&uninterrupted));
    assert_eq!(
        bits(stepper.deformation().jacobian()),
        bits(straight.deformation().jacobian())
    );
}

#[test]
fn an_observer_error_is_returned_with_the_state_it_saw() {
    let k = 5;
    let reference = assert_run_matches_by_hand(|w| w.fail_at = Some(k));
    assert_eq!(reference.ended, Err(observer_failure(k).to_string()));
    assert_eq!(reference.state.intervals, k);
    // the first observer saw interval k, the failing one too, then nothing
    assert_eq!(reference.log.len(), 2 * k as usize);
}

/// The paper's `gamma = -beta v` until it has been evaluated `limit` times, then NaN:
/// the mechanics solve that reaches the limit fails ([`Error::NonFinite`]).
struct FailingActivation {
    law: LinearActivation,
    calls: AtomicUsize,
    limit: usize,
}

impl ActivationLaw for FailingActivation {
    fn gamma(&self, v: f64) -> f64 {
        if self.calls.fetch_add(1, Ordering::Relaxed) < self.limit {
            self.law.gamma(v)
        } else {
            f64::NAN
        }
    }
}

/// The paper's stepper with its activation failing in the solve of interval `k`
/// (0-based), i.e. the solve that `run` makes while the observers of interval `k - 1`
/// run.
fn stepper_failing_at(k: usize) -> CoupledStepper<AlievPanfilov, PaperMaterial, FailingActivation> {
    let config = config();
    let nodes = config
        .mechanics
        .mechanics_grid(&config.tissue.grid)
        .unwrap()
        .len();
    let activation = FailingActivation {
        law: LinearActivation {
            beta: config.beta(),
        },
        calls: AtomicUsize::new(0),
        limit: k * nodes,
    };
    let model = AlievPanfilov::default().configured_in(config.tissue.kernel);
    study::coupled_stepper(&config, model, PaperMaterial::paper(), activation).unwrap()
}

#[test]
fn a_failed_solve_is_returned_at_the_next_interval_unless_the_run_stops_there() {
    let k = 3;
    type Configure<'f> = &'f (dyn Fn(&mut Watcher<'_>) + Sync);
    let cases: [(&str, Configure, std::result::Result<bool, Error>); 3] = [
        (
            "observers go on",
            &|_| {},
            Err(Error::NonFinite {
                what: "activation gamma",
                index: 0,
            }),
        ),
        (
            "an observer stops",
            &|w| w.stop_after = Some(k as u64),
            Ok(true),
        ),
        (
            "an observer fails",
            &|w| w.fail_at = Some(k as u64),
            Err(observer_failure(k as u64)),
        ),
    ];
    for (case, configure, expected) in cases {
        let reference = drive(stepper_failing_at(k), false, configure);
        for threads in [1, 2] {
            let outcome = pool(threads).install(|| drive(stepper_failing_at(k), true, configure));
            assert_same(&outcome, &reference, &format!("{case}, {threads} threads"));
        }
        assert_eq!(reference.state.intervals, k as u64, "{case}");
        assert_eq!(reference.log.len(), 2 * k, "{case}");
        let expected = expected.map_err(|e| e.to_string());
        assert_eq!(reference.ended, expected, "{case}");
    }
}
