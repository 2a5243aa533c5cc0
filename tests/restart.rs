//! Restart of the coupled problem: the stepper continued from a checkpoint read back
//! from disk gives bitwise the state of an uninterrupted run, and `cardiomech run`
//! killed with SIGKILL and rerun produces bitwise the files of an uninterrupted run.
//! Unusable checkpoints (another configuration or initial condition, a corrupt file,
//! `--fresh`) are not used, and the run says so.
//!
//! The tissue is 40 x 40 (h = 2, mechanics 10 x 10) from a short broken-wave pre-run,
//! so an interval costs a few milliseconds.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use cardiomech::coupled::CoupledState;
use cardiomech::electrics::TissueState;
use cardiomech::io::{Checkpoint, FolderLock, Metadata};
use cardiomech::study::{self, Config, Origin, PaperStepper, Restart, RunEvent, RUN_CHECKPOINT};
use cardiomech::Grid;

/// The shared small tissue with this file's coupling settings.
fn small_config() -> Config {
    let mut config = common::small_config();
    config.set_beta(0.2).unwrap();
    config.set_gs(0.3);
    config.output.checkpoint_every = 10;
    // every measurement on, so that their resume is checked too
    config.output.activation = true;
    config
}

/// A fresh directory for one test of this suite.
fn fresh_dir(name: &str) -> PathBuf {
    common::fresh_dir("restart-tests", name)
}

/// The initial condition of `small_config`, in the `init` directory layout.
fn init_dir() -> &'static (PathBuf, TissueState) {
    static INIT: OnceLock<(PathBuf, TissueState)> = OnceLock::new();
    INIT.get_or_init(|| {
        let dir = fresh_dir("init");
        let (state, _) = study::run_init(&small_config(), &dir).unwrap();
        (dir, state)
    })
}

// ------------------------------------------------------------- the stepper

fn stepper(config: &Config) -> PaperStepper {
    study::paper_stepper(config).unwrap()
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

fn assert_bitwise_equal(a: &CoupledState, b: &CoupledState) {
    assert_eq!(a.intervals, b.intervals);
    assert_eq!(a.tissue.t().to_bits(), b.tissue.t().to_bits());
    assert_eq!(bits(a.tissue.v()), bits(b.tissue.v()), "v");
    assert_eq!(
        bits(a.tissue.states()),
        bits(b.tissue.states()),
        "ionic states"
    );
    assert_eq!(bits(&a.displacement), bits(&b.displacement), "displacement");
    assert_eq!(
        a.previous_displacement.as_deref().map(bits),
        b.previous_displacement.as_deref().map(bits),
        "previous displacement"
    );
}

#[test]
fn coupled_state_restarts_bitwise_from_a_checkpoint_on_disk() {
    let config = small_config();
    let (_, init) = init_dir();
    let n = 16;
    let mut straight = stepper(&config);
    let mut reference = straight.state_from(init.clone());
    straight.run(&mut reference, n, &mut []).unwrap();
    // the run is not trivial: the tissue deforms and the potential moves
    let max_u = reference
        .displacement
        .iter()
        .fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(max_u > 1e-3, "max |u| = {max_u}");
    assert_ne!(bits(reference.tissue.v()), bits(init.v()));

    let dir = fresh_dir("stepper");
    let path = dir.join("half.chk");
    let mut first = stepper(&config);
    let mut state = first.state_from(init.clone());
    first.run(&mut state, n / 2, &mut []).unwrap();
    let meta = Metadata::new("aliev-panfilov coupled", config.tissue.grid, 0.0, 0);
    state.to_checkpoint(meta).write(&path).unwrap();
    drop(first);

    let mut second = stepper(&config);
    let mut resumed = study::read_coupled_state(
        &path,
        second.grid(),
        &second.mechanics_grid().clone(),
        second.ionic(),
    )
    .unwrap();
    assert_bitwise_equal(&resumed, &state);
    second.resume(&resumed).unwrap();
    // the resumed stepper holds the deformation of the interval that made the state
    let mut halfway = stepper(&config);
    let mut check = halfway.state_from(init.clone());
    halfway.run(&mut check, n / 2, &mut []).unwrap();
    assert_eq!(
        bits(second.deformation().jacobian()),
        bits(halfway.deformation().jacobian())
    );
    second.run(&mut resumed, n, &mut []).unwrap();
    assert_bitwise_equal(&resumed, &reference);
    assert_eq!(
        bits(second.deformation().fibre_invariant()),
        bits(straight.deformation().fibre_invariant())
    );
}

#[test]
fn a_checkpoint_without_the_previous_displacement_continues_from_the_last_one() {
    // a checkpoint of a version without the predictor: the next solve starts from
    // `displacement` and the one after extrapolates again; the run goes on and reaches
    // the uninterrupted run's state to the Newton tolerance (not bitwise)
    let config = small_config();
    let (_, init) = init_dir();
    let mut straight = stepper(&config);
    let mut reference = straight.state_from(init.clone());
    straight.run(&mut reference, 12, &mut []).unwrap();
    let mut first = stepper(&config);
    let mut state = first.state_from(init.clone());
    first.run(&mut state, 6, &mut []).unwrap();
    assert!(state.previous_displacement.is_some());
    let meta = Metadata::new("aliev-panfilov coupled", config.tissue.grid, 0.0, 0);
    let mut chk = state.to_checkpoint(meta);
    chk.arrays
        .retain(|(name, _)| name != "previous_displacement");
    let mut second = stepper(&config);
    let mut resumed =
        CoupledState::from_checkpoint(&chk, second.grid(), second.mechanics_grid(), second.ionic())
            .unwrap();
    assert_eq!(resumed.previous_displacement, None);
    second.resume(&resumed).unwrap();
    second.run(&mut resumed, 12, &mut []).unwrap();
    assert!(resumed.previous_displacement.is_some());
    let scale = reference
        .displacement
        .iter()
        .fold(0.0f64, |m, u| m.max(u.abs()));
    let diff = reference
        .displacement
        .iter()
        .zip(&resumed.displacement)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(diff <= 1e-6 * scale, "{diff} vs {scale}");
}

#[test]
fn a_state_that_does_not_fit_is_refused() {
    let config = small_config();
    let (_, init) = init_dir();
    let mut s = stepper(&config);
    let mut state = s.state_from(init.clone());
    state.displacement.pop();
    assert!(matches!(
        s.resume(&state),
        Err(cardiomech::Error::ShapeMismatch {
            what: "displacement",
            ..
        })
    ));
    let mut state = s.state_from(init.clone());
    state.previous_displacement = Some(vec![0.0; 3]);
    assert!(matches!(
        s.resume(&state),
        Err(cardiomech::Error::ShapeMismatch {
            what: "previous displacement",
            ..
        })
    ));
    // a checkpoint of another grid
    let dir = fresh_dir("misfit");
    let path = dir.join("other.chk");
    let state = s.state_from(init.clone());
    let other = Grid::try_new(40, 40, 1.0, [0.0, 0.0]).unwrap();
    state
        .to_checkpoint(Metadata::new("m", other, 0.0, 0))
        .write(&path)
        .unwrap();
    let err = study::read_coupled_state(&path, s.grid(), s.mechanics_grid(), s.ionic())
        .unwrap_err()
        .to_string();
    assert!(err.contains("expected Grid"), "{err}");
}

// ------------------------------------------------------------- cardiomech run

/// `cardiomech run` with the configuration file `config_file`, into `out`.
fn run_command(config_file: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cardiomech"));
    c.arg("run")
        .arg("--config")
        .arg(config_file)
        .arg("--out")
        .arg(out)
        .arg("--init")
        .arg(&init_dir().0)
        .args(extra);
    c
}

fn write_config(dir: &Path, t_end: f64, gs: f64) -> PathBuf {
    let mut config = small_config();
    config.coupling.t_end = t_end;
    config.set_gs(gs);
    config.output.vtk_every = 50;
    let file = dir.join("small.toml");
    std::fs::write(&file, config.to_toml()).unwrap();
    file
}

fn succeed(c: &mut Command) -> Output {
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Every output file but the checkpoint (those of `frames/` as `frames/<name>`), with
/// `summary.json` minus its wall times.
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    let frames = std::fs::read_dir(dir.join("frames")).into_iter().flatten();
    for entry in std::fs::read_dir(dir).unwrap().chain(frames) {
        let path = entry.unwrap().path();
        let name = path
            .strip_prefix(dir)
            .unwrap()
            .to_string_lossy()
            .into_owned();
        if name == RUN_CHECKPOINT
            || name == FolderLock::FILE
            || name.ends_with(".tmp")
            || path.is_dir()
        {
            continue;
        }
        let mut bytes = std::fs::read(&path).unwrap();
        if name == "summary.json" {
            let mut summary: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            let map = summary.as_object_mut().unwrap();
            assert!(map.remove("timings").is_some() && map.remove("seconds").is_some());
            bytes = serde_json::to_vec(&summary).unwrap();
        }
        files.insert(name, bytes);
    }
    files
}

fn assert_same_outputs(a: &Path, b: &Path) {
    let (a, b) = (outputs(a), outputs(b));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "file names"
    );
    for (name, bytes) in &a {
        assert!(bytes == &b[name], "{name} differs");
    }
    for name in [
        "cmax.csv",
        "probes.csv",
        "summary.json",
        "cmax.png",
        "v_peak_1.png",
        "fields_end.vts",
        "fields.pvd",
        "frames/fields_000050.vts",
        "v.npy",
        "w.npy",
        "J.npy",
        "displacement.npy",
        "tips.csv",
        "tip_events.csv",
        "tips.png",
        "ecg.csv",
        "ecg.png",
        "activation.npy",
        "cv.npy",
        "cv_deformed.npy",
        "activation.png",
    ] {
        assert!(a.contains_key(name), "{name} missing");
    }
}

#[test]
fn a_sigkilled_run_resumes_to_the_files_of_an_uninterrupted_run() {
    let dir = fresh_dir("sigkill");
    // Gs = 0: Cmax has peaks (near t = 45 and 90) before the kill, so their maps must
    // come back from the checkpoint for v_peak_*.png
    let config_file = write_config(&dir, 300.0, 0.0);
    let (reference, killed) = (dir.join("reference"), dir.join("killed"));
    succeed(&mut run_command(&config_file, &reference, &[]));

    let checkpoint = killed.join(RUN_CHECKPOINT);
    let mut child = run_command(&config_file, &killed, &[]).spawn().unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    let intervals_done = || Checkpoint::read(&checkpoint).map_or(0, |c| c.meta.step);
    while intervals_done() < 150 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = intervals_done();
    assert!(
        (150..300).contains(&done) && !killed.join("summary.json").exists(),
        "the run was not interrupted after 150 intervals ({done} intervals)"
    );

    let resumed = succeed(&mut run_command(&config_file, &killed, &[]));
    let message = stderr(&resumed);
    assert!(
        message.contains(&format!("resuming from {}", checkpoint.display()))
            && message.contains(&format!("({done} mechanics intervals done)")),
        "{message}"
    );
    assert_same_outputs(&killed, &reference);

    // a finished run resumes from its last checkpoint (here the end) to the same files
    let again = succeed(&mut run_command(&config_file, &killed, &[]));
    assert!(
        stderr(&again).contains("(300 mechanics intervals done)"),
        "{}",
        stderr(&again)
    );
    assert_same_outputs(&killed, &reference);
}

#[test]
fn unusable_checkpoints_are_not_used_and_the_run_says_why() {
    let dir = fresh_dir("unusable");
    let out = dir.join("run");
    let checkpoint = out.join(RUN_CHECKPOINT);
    let config_file = write_config(&dir, 10.0, 0.3);
    let first = succeed(&mut run_command(&config_file, &out, &[]));
    assert_eq!(stderr(&first), "", "nothing to resume from");
    assert_eq!(Checkpoint::read(&checkpoint).unwrap().meta.step, 10);

    // another case (t_end 12): refused, the folder as it was; replaced on --force
    let config_file = write_config(&dir, 12.0, 0.3);
    let before = outputs(&out);
    let refused = run_command(&config_file, &out, &[]).output().unwrap();
    assert!(!refused.status.success());
    assert!(
        stderr(&refused).contains("holds the results of another case")
            && stderr(&refused).contains("--force"),
        "{}",
        stderr(&refused)
    );
    assert_eq!(outputs(&out), before);
    assert_eq!(Checkpoint::read(&checkpoint).unwrap().meta.step, 10);
    let other = succeed(&mut run_command(&config_file, &out, &["--force"]));
    assert!(
        stderr(&other).contains("replacing the folder's results was asked for; starting over"),
        "{}",
        stderr(&other)
    );

    let mut bytes = std::fs::read(&checkpoint).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 1;
    std::fs::write(&checkpoint, bytes).unwrap();
    let corrupt = succeed(&mut run_command(&config_file, &out, &[]));
    assert!(
        stderr(&corrupt).contains("checksum mismatch")
            && stderr(&corrupt).contains("starting over"),
        "{}",
        stderr(&corrupt)
    );

    // checksums valid, values impossible: discarded with the reason, the run starts over
    let impossible = |array: &str, k: usize, value: f64| {
        succeed(&mut run_command(&config_file, &out, &["--fresh"]));
        let mut chk = Checkpoint::read(&checkpoint).unwrap();
        let (_, values) = chk.arrays.iter_mut().find(|(n, _)| n == array).unwrap();
        values[k] = value;
        chk.write(&checkpoint).unwrap();
        let rerun = succeed(&mut run_command(&config_file, &out, &[]));
        stderr(&rerun)
    };
    for (array, value, says) in [
        (
            "displacement",
            f64::NAN,
            "non-finite value in checkpoint displacement",
        ),
        ("displacement", 1e30, "larger than the domain"),
        (
            "previous_displacement",
            f64::INFINITY,
            "checkpoint displacement",
        ),
        ("cmax_shift_x", 1e30, "impossible Cmax sample"),
        ("cmax", f64::NAN, "impossible Cmax sample"),
    ] {
        let err = impossible(array, 3, value);
        assert!(
            err.contains(says) && err.contains("starting over"),
            "{array}: {err}"
        );
    }

    let fresh = succeed(&mut run_command(&config_file, &out, &["--fresh"]));
    assert!(
        stderr(&fresh).contains("a fresh start was asked for; starting over"),
        "{}",
        stderr(&fresh)
    );

    // the same configuration from another initial condition (library call)
    let mut config = small_config();
    config.coupling.t_end = 12.0;
    config.set_gs(0.3);
    config.output.vtk_every = 50;
    let mut init = init_dir().1.clone();
    init.v_mut()[0] += 1e-9;
    let mut origin = None;
    study::run_case(&config, init, &out, Restart::Resume, &mut |event| {
        if let RunEvent::Started { origin: o, .. } = event {
            origin = Some(o.clone());
        }
    })
    .unwrap();
    assert_eq!(
        origin,
        Some(Origin::Discarded(
            "it was written from another initial condition".into()
        ))
    );
}

/// A run checkpoint and an initial condition made with one kernel variant are not
/// continued with the other (the identity texts carry the resolved kernel), and
/// `summary.json` records the kernel and the CPU.
#[test]
fn a_checkpoint_of_one_kernel_is_not_resumed_with_the_other() {
    let dir = fresh_dir("kernels");
    let (out, init) = (dir.join("run"), dir.join("init"));
    let config_file = write_config(&dir, 10.0, 0.3);
    let base = |kernel: &str| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_cardiomech"));
        c.arg("run")
            .arg("--config")
            .arg(&config_file)
            .arg("--out")
            .arg(&out);
        c.arg("--init").arg(&init).args(["--kernel", kernel]);
        c
    };
    let run = |kernel: &str| succeed(&mut base(kernel));
    let summary = |path: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
    };
    assert_eq!(stderr(&run("division-free")), "");
    assert_eq!(
        summary(&init.join("summary.json"))["kernel"],
        "division-free"
    );
    // the other kernel is another case: its folder is refused, then replaced on --force
    let refused = base("divide").output().unwrap();
    assert!(!refused.status.success());
    assert!(
        stderr(&refused).contains("holds the results of another case"),
        "{}",
        stderr(&refused)
    );
    let other = succeed(base("divide").arg("--force"));
    assert!(
        stderr(&other).contains("replacing the folder's results was asked for; starting over"),
        "{}",
        stderr(&other)
    );
    let s = summary(&out.join("summary.json"));
    assert_eq!(s["kernel"], "divide");
    assert!(!s["cpu"].as_str().unwrap().is_empty());
    // the initial condition of the other kernel is computed beside the first, not over it
    assert_eq!(
        summary(&init.join("summary.json"))["kernel"],
        "division-free"
    );
    let others: Vec<_> = std::fs::read_dir(init.join(study::OTHER_CONFIGURATIONS))
        .unwrap()
        .map(|e| e.unwrap().path().join("summary.json"))
        .collect();
    assert_eq!(others.len(), 1);
    assert_eq!(summary(&others[0])["kernel"], "divide");
    // the same kernel again resumes (nothing to say)
    let again = run("divide");
    assert!(
        !stderr(&again).contains("starting over"),
        "{}",
        stderr(&again)
    );
}

/// Stops the run at interval `at` with `error` (an [`Error::Interrupted`], as the Python
/// bindings' Ctrl-C watch does, or any other error).
struct StopAt {
    at: u64,
    interrupt: bool,
}

impl cardiomech::coupled::Observer for StopAt {
    fn observe(&mut self, sample: &cardiomech::coupled::Sample<'_>) -> cardiomech::Result<()> {
        let interval = sample.state.intervals;
        match (interval == self.at, self.interrupt) {
            (false, _) => Ok(()),
            (true, true) => Err(cardiomech::Error::Interrupted {
                interval,
                reason: "test".into(),
            }),
            (true, false) => Err(cardiomech::Error::Config("test failure".into())),
        }
    }
}

/// An interrupted run (an observer's [`Error::Interrupted`]) is checkpointed at the
/// interval it stopped at, not only at the last periodic checkpoint, and its rerun
/// resumes from there to the files of an uninterrupted run; any other observer error
/// leaves the last periodic checkpoint, as before.
#[test]
fn an_interrupted_run_is_checkpointed_where_it_stopped_and_resumes_to_the_same_files() {
    let mut config = small_config();
    config.coupling.t_end = 40.0;
    stopped_and_resumed(&config, "interrupted");
    // the delayed potential of the tips (`[output] tip_delay`) resumes with its history
    config.output.tip_delay = 5.0;
    stopped_and_resumed(&config, "interrupted-delayed-tips");
}

/// Runs `config` whole and stopped at a few intervals then resumed (see above).
fn stopped_and_resumed(config: &Config, name: &str) {
    let dir = fresh_dir(name);
    let (reference, stopped) = (dir.join("reference"), dir.join("stopped"));
    let init = &init_dir().1;
    let run = |out: &Path, observers: &mut [&mut dyn cardiomech::coupled::Observer]| {
        let mut origin = None;
        let result = study::run_case_observed(
            config,
            init.clone(),
            out,
            Restart::Resume,
            &mut |event| {
                if let RunEvent::Started { origin: o, .. } = event {
                    origin = Some(o.clone());
                }
            },
            observers,
        );
        (result.map(drop), origin.unwrap())
    };
    run(&reference, &mut []).0.unwrap();
    let checkpoint_step = |out: &Path| {
        Checkpoint::read(out.join(RUN_CHECKPOINT))
            .unwrap()
            .meta
            .step
    };
    for (at, interrupt, kept) in [(17, false, 10), (17, true, 17), (23, true, 23)] {
        let (result, _) = run(&stopped, &mut [&mut StopAt { at, interrupt }]);
        match result {
            Err(cardiomech::Error::Interrupted { interval, .. }) => {
                assert!(interrupt);
                assert_eq!(interval, at);
            }
            Err(e) => assert!(!interrupt, "{e}"),
            Ok(()) => panic!("the observer stops the run"),
        }
        assert_eq!(checkpoint_step(&stopped), kept, "stopped at {at}");
        assert!(!stopped.join("summary.json").exists());
        let (resumed, origin) = run(&stopped, &mut []);
        resumed.unwrap();
        assert!(
            matches!(origin, Origin::Resumed { intervals, .. } if intervals == kept),
            "{origin:?}"
        );
        let (a, b) = (outputs(&stopped), outputs(&reference));
        assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
        for (name, bytes) in &a {
            assert!(bytes == &b[name], "{name} differs after stopping at {at}");
        }
        std::fs::remove_dir_all(&stopped).unwrap();
    }
}
