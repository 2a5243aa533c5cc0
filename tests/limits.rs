//! Failure class 1 of the hardening issue: sizes that overflow or exhaust memory, and
//! thread counts far beyond the machine. Every such input is refused at once with a
//! one-line error naming what the user wrote; none panics, aborts or hangs.
#![cfg(feature = "cli")]

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs the binary with `args` (and `env`), fails the test if it takes more than 60 s
/// (a hang), and returns its exit code and stderr.
fn run(args: &[&str], env: &[(&str, &str)]) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_cardiomech"))
        .args(args)
        .envs(env.iter().copied())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let deadline = Instant::now() + Duration::from_secs(60);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("{args:?} {env:?} hangs");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Exit code 1 and a single `error: ...` line containing every one of `needles`.
fn assert_refused(args: &[&str], env: &[(&str, &str)], needles: &[&str]) {
    let (code, stderr) = run(args, env);
    assert_eq!(code, Some(1), "{args:?} {env:?}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "{args:?} {env:?}: {stderr}");
    assert!(stderr.starts_with("error: "), "{args:?}: {stderr}");
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "{args:?} {env:?}: {stderr} lacks {needle}"
        );
    }
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A valid little-endian float64 NPY file of `shape` holding `values` (the product of
/// the shape need not match: that is what the readers must check).
fn write_npy(file: &Path, shape: &str, values: usize) {
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend(std::iter::repeat_n(0u8, 8 * values));
    std::fs::write(file, bytes).unwrap();
}

#[test]
fn thread_counts_beyond_the_limit_are_refused_by_every_flag() {
    let dir = tempfile::tempdir().unwrap();
    let v0 = dir.path().join("v0.npy");
    write_npy(&v0, "(8, 8)", 64);
    let (v0, out) = (path(&v0), path(dir.path()));
    for n in ["0", "1025", "100000", "18446744073709551615"] {
        let rigid = [
            "rigid",
            "--v0",
            v0,
            "--w0",
            v0,
            "--steps",
            "1",
            "--threads",
            n,
        ];
        let limit = "between 1 and 1024";
        let rigid = [&rigid[..], &["--out", out]].concat();
        assert_refused(&rigid, &[], &["--threads", limit]);
        let sweep = [
            "sweep", "--beta", "0.1", "--gs", "0.1", "--jobs", n, "--out", out,
        ];
        assert_refused(&sweep, &[], &["jobs", limit]);
    }
    for n in ["1025", "99999999"] {
        let env = [("RAYON_NUM_THREADS", n)];
        assert_refused(
            &["config", "--print-default"],
            &env,
            &["RAYON_NUM_THREADS", n],
        );
    }
    // the limit itself is accepted
    let (code, stderr) = run(
        &["config", "--print-default"],
        &[("RAYON_NUM_THREADS", "8")],
    );
    assert_eq!(code, Some(0), "{stderr}");
}

#[test]
fn grids_beyond_the_memory_are_refused_before_anything_is_allocated() {
    let dir = tempfile::tempdir().unwrap();
    let (init, out) = (dir.path().join("init"), dir.path().join("out"));
    for (side, needle) in [
        ("100000", "GiB needed"),
        ("100000000", "nx x ny"),
        ("4294967296", "too large"),
    ] {
        let config = dir.path().join(format!("grid{side}.toml"));
        let text = format!("[tissue.grid]\nnx = {side}\nny = {side}\nh = 1.0\n");
        std::fs::write(&config, text).unwrap();
        let c = path(&config);
        let (i, o) = (path(&init), path(&out));
        let needles: &[&str] = if needle == "too large" {
            &[needle, side]
        } else {
            &[needle, "[tissue.grid] nx x ny"]
        };
        assert_refused(&["init", "--config", c, "--out", i], &[], needles);
        assert_refused(
            &["run", "--config", c, "--init", i, "--out", o],
            &[],
            needles,
        );
        let sweep = ["sweep", "--beta", "0.1", "--gs", "0.1", "--config", c];
        assert_refused(
            &[&sweep[..], &["--init", i, "--out", o]].concat(),
            &[],
            needles,
        );
    }
    assert!(!init.join("state.chk").exists(), "nothing computed");
}

#[test]
fn runs_longer_than_the_memory_can_record_are_refused_before_the_pre_run() {
    let dir = tempfile::tempdir().unwrap();
    let (init, out) = (dir.path().join("init"), dir.path().join("out"));
    let (i, o) = (path(&init), path(&out));
    for (t_end, needle) in [
        ("1e300", "overflow any memory estimate"),
        ("1e15", "GiB needed"),
        ("1e12", "GiB needed"),
    ] {
        let needles = [needle, "recorded mechanics intervals", "t_end"];
        assert_refused(
            &["run", "--t-end", t_end, "--init", i, "--out", o],
            &[],
            &needles,
        );
        let sweep = ["sweep", "--beta", "0.1", "--gs", "0.1", "--t-end", t_end];
        assert_refused(
            &[&sweep[..], &["--init", i, "--out", o]].concat(),
            &[],
            &needles,
        );
    }
    assert!(!init.exists(), "nothing computed");
}

#[test]
fn npy_shapes_beyond_the_file_or_the_addresses_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for (k, (shape, needle)) in [
        (
            "(4294967296, 4294967296)",
            "more values than any file can hold",
        ),
        (
            "(4611686018427387904, 4)",
            "more values than any file can hold",
        ),
        ("(100000, 100000)", "truncated"),
        ("(3, 8, 8)", "truncated"),
    ]
    .into_iter()
    .enumerate()
    {
        let file = dir.path().join(format!("a{k}.npy"));
        write_npy(&file, shape, 2);
        let f = path(&file);
        assert_refused(&["analyze", f, "--out", path(&out)], &[], &[needle]);
        let rigid = [
            "rigid",
            "--v0",
            f,
            "--w0",
            f,
            "--steps",
            "1",
            "--out",
            path(&out),
        ];
        assert_refused(&rigid, &[], &[needle]);
    }
}
