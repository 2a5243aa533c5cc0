//! `cardiomech rigid --model NAME`: any shipped ionic model on the rigid tissue from
//! NPY fields (`--v0`, `--state NAME=FILE`, rest where not given) gives, bit for bit, the
//! library's tissue stepper from the same state, and writes every state; bad flags are
//! one-line errors naming them.
#![cfg(feature = "cli")]

mod common;

use std::path::Path;
use std::process::{Command, Output};

use cardiomech::electrics::{NoSource, TissueState, TissueStepper};
use cardiomech::fd::ConstantDiagonal;
use cardiomech::io::npy;
use cardiomech::ionic::{FentonKarma, IonicModel, Scheme};
use cardiomech::Grid;

const NX: usize = 12;
const NY: usize = 10;

fn rigid(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cardiomech"))
        .arg("rigid")
        .args(args)
        .output()
        .unwrap()
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).to_string_lossy().into_owned()
}

/// A potential with an excited corner and a `v` gate closed in a band: some cells fire,
/// some recover, some rest.
fn fields() -> (Vec<f64>, Vec<f64>) {
    let v = (0..NX * NY)
        .map(|c| {
            if c % NX < 4 && c / NX < 5 {
                0.9
            } else {
                0.02 * (c % 7) as f64
            }
        })
        .collect();
    let v_gate = (0..NX * NY)
        .map(|c| if (c / NX) % 4 == 1 { 0.1 } else { 1.0 })
        .collect();
    (v, v_gate)
}

#[test]
fn a_fenton_karma_run_equals_the_library_stepper_from_the_same_state() {
    let dir = common::fresh_dir("rigid_models", "fenton_karma");
    let (v, v_gate) = fields();
    npy::write(dir.join("v0.npy"), &[NY, NX], &v).unwrap();
    npy::write(dir.join("v_gate0.npy"), &[NY, NX], &v_gate).unwrap();
    let (steps, dt, h, d) = (40, 0.05, 0.5, 0.1);
    let out = rigid(&[
        "--model",
        "fenton-karma",
        "--preset",
        "mbr",
        "--v0",
        &path(&dir, "v0.npy"),
        "--state",
        &format!("v_gate={}", path(&dir, "v_gate0.npy")),
        "--steps",
        "40",
        "--dt",
        "0.05",
        "--h",
        "0.5",
        "--dxx",
        "0.1",
        "--dyy",
        "0.1",
        "--scheme",
        "rush-larsen",
        "--warmup",
        "0",
        "--out",
        &path(&dir, "out"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = String::from_utf8(out.stdout).unwrap();
    assert!(line.contains("\"model\": \"fenton-karma\""), "{line}");
    assert!(line.contains("\"checksum_sum_w_gate\""), "{line}");
    // the Aliev–Panfilov kernel variant is not reported for another model
    assert!(!line.contains("\"kernel\""), "{line}");

    let model = FentonKarma::MODIFIED_BEELER_REUTER;
    let grid = Grid::try_new(NX, NY, h, [0.0, 0.0]).unwrap();
    // w_gate was not given: it starts at rest (1)
    let (_, rest) = IonicModel::<f64>::resting_state(&model);
    let states: Vec<f64> = v_gate.iter().flat_map(|&g| [g, rest[1]]).collect();
    let mut state = TissueState::from_fields(&grid, &model, 0.0, v, states).unwrap();
    let diffusion = ConstantDiagonal::try_new(grid, d, d).unwrap();
    let mut stepper = TissueStepper::try_new(model, diffusion, Scheme::RushLarsen, dt).unwrap();
    stepper.run(&mut state, steps, &NoSource).unwrap();
    let read = |name: &str| npy::read(dir.join("out").join(name)).unwrap();
    assert_eq!(read("v.npy").data, state.v());
    assert_eq!(read("v_gate.npy").data, state.state_field(0));
    assert_eq!(read("w_gate.npy").data, state.state_field(1));
    assert_eq!(read("w_gate.npy").shape, [NY, NX]);
    // the run did something: cells fired and gates moved
    assert_ne!(read("w_gate.npy").data, vec![1.0; NX * NY]);
}

#[test]
fn bad_model_flags_are_refused_in_one_line_naming_them() {
    let dir = common::fresh_dir("rigid_models", "errors");
    let (v, _) = fields();
    npy::write(dir.join("v0.npy"), &[NY, NX], &v).unwrap();
    npy::write(dir.join("small.npy"), &[2, 2], &[1.0; 4]).unwrap();
    let v0 = path(&dir, "v0.npy");
    let small = format!("v_gate={}", path(&dir, "small.npy"));
    let cases: [(&[&str], &str); 7] = [
        (&["--model", "fenton-karma", "--w0", &v0], "--w0"),
        (
            &["--model", "fenton-karma", "--state", "h=x.npy"],
            "no state `h`",
        ),
        (
            &["--model", "fenton-karma", "--state", "v_gate"],
            "NAME=FILE",
        ),
        (&["--model", "fenton-karma", "--state", &small], "v_gate"),
        (
            &["--model", "mitchell-schaeffer", "--preset", "br"],
            "--preset br",
        ),
        (&[], "--w0 is required"),
        (
            &[
                "--model",
                "fenton-karma",
                "--scheme",
                "rush-larsen",
                "--bands-per-thread",
                "0",
            ],
            "--bands-per-thread",
        ),
    ];
    for (flags, expected) in cases {
        let mut args = vec!["--v0", &v0, "--steps", "1", "--out"];
        let out_dir = path(&dir, "out");
        args.push(&out_dir);
        args.extend_from_slice(flags);
        let out = rigid(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flags:?} ran");
        assert!(stderr.contains(expected), "{flags:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{flags:?}: {stderr}");
    }
}

#[test]
fn bands_per_thread_changes_the_band_count_and_no_bit() {
    // 64 x 256: bands of at least 4096 cells (64 rows), so 2 threads make 2 bands by
    // default and 4 with two per thread
    let dir = common::fresh_dir("rigid_models", "bands");
    let (nx, ny) = (64, 256);
    let v: Vec<f64> = (0..nx * ny)
        .map(|c| {
            if c % nx < 10 && c / nx < 100 {
                0.9
            } else {
                0.0
            }
        })
        .collect();
    let w: Vec<f64> = (0..nx * ny).map(|c| 0.1 * ((c / nx) % 3) as f64).collect();
    npy::write(dir.join("v0.npy"), &[ny, nx], &v).unwrap();
    npy::write(dir.join("w0.npy"), &[ny, nx], &w).unwrap();
    let (v0, w0) = (path(&dir, "v0.npy"), path(&dir, "w0.npy"));
    let run = |name: &str, extra: &[&str]| {
        let out_dir = path(&dir, name);
        let mut args = vec!["--v0", &v0, "--w0", &w0, "--steps", "57", "--threads", "2"];
        args.extend_from_slice(&["--out", &out_dir]);
        args.extend_from_slice(extra);
        let out = rigid(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let fields =
            ["v.npy", "w.npy"].map(|f| std::fs::read(Path::new(&out_dir).join(f)).unwrap());
        (stdout, fields)
    };
    let (default, default_fields) = run("default", &[]);
    let (two, two_fields) = run("two", &["--bands-per-thread", "2"]);
    assert!(default.contains("\"bands\": 2,"), "{default}");
    assert!(two.contains("\"bands\": 4,"), "{two}");
    assert!(default_fields == two_fields, "the same bits");
    let v_end = npy::read(Path::new(&path(&dir, "two")).join("v.npy")).unwrap();
    assert_ne!(v_end.data, v, "the run changed the field");
}
