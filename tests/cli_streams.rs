//! Failure class 2 of the hardening issue: every command that prints, with its stdout a
//! full device (`> /dev/full`) or a closed pipe (`| head -c1`), never panics: a full
//! device is a one-line error naming stdout (exit code 1), a closed pipe silences stdout
//! and the command still does its work (exit code 0), as for Unix tools.
#![cfg(all(feature = "cli", target_os = "linux"))]

mod common;

use std::fs::File;
use std::path::Path;
use std::process::{Command, Output, Stdio};

use cardiomech::io::npy;

/// Every printing command on small inputs in `dir` (each a fresh output directory).
fn commands(dir: &Path) -> Vec<(&'static str, Vec<String>)> {
    let p = |name: &str| dir.join(name).to_string_lossy().into_owned();
    npy::write(dir.join("v0.npy"), &[16, 16], &[0.0; 16 * 16]).unwrap();
    // the potential of `mech`: on the small configuration's 40 x 40 grid
    npy::write(dir.join("v40.npy"), &[40, 40], &[0.5; 40 * 40]).unwrap();
    let frames: Vec<f64> = (0..4 * 8 * 8).map(|k| ((k * 7) % 11) as f64).collect();
    npy::write(dir.join("frames.npy"), &[4, 8, 8], &frames).unwrap();
    let mut config = common::small_config();
    config.coupling.t_end = 4.0;
    std::fs::write(dir.join("small.toml"), config.to_toml()).unwrap();
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    vec![
        ("config", s(&["config", "--print-default"])),
        ("cell", s(&["cell", "--t-end", "5", "--out", &p("cell")])),
        (
            "rigid",
            s(&[
                "rigid",
                "--v0",
                &p("v0.npy"),
                "--w0",
                &p("v0.npy"),
                "--steps",
                "3",
            ])
            .into_iter()
            .chain(s(&["--warmup", "0", "--out", &p("rigid")]))
            .collect(),
        ),
        (
            "analyze",
            s(&["analyze", &p("frames.npy"), "--out", &p("analyze")]),
        ),
        (
            "mech",
            s(&["mech", "--potential", &p("v40.npy"), "--beta", "0.1"])
                .into_iter()
                .chain(s(&["--config", &p("small.toml"), "--out", &p("mech")]))
                .collect(),
        ),
        (
            "init",
            s(&["init", "--config", &p("small.toml"), "--out", &p("init")]),
        ),
        (
            "run",
            s(&["run", "--config", &p("small.toml"), "--init", &p("init")])
                .into_iter()
                .chain(s(&["--out", &p("run")]))
                .collect(),
        ),
        (
            "sweep",
            s(&[
                "sweep",
                "--beta",
                "0.1",
                "--gs",
                "0.1",
                "--config",
                &p("small.toml"),
            ])
            .into_iter()
            .chain(s(&["--init", &p("init"), "--out", &p("sweep")]))
            .collect(),
        ),
    ]
}

fn run_with_stdout(args: &[String], stdout: Stdio) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cardiomech"))
        .args(args)
        .stdout(stdout)
        .stderr(Stdio::piped())
        .output()
        .expect("the binary runs")
}

#[test]
fn a_full_stdout_is_a_one_line_error_for_every_command() {
    let dir = tempfile::tempdir().unwrap();
    for (name, args) in commands(dir.path()) {
        let out = run_with_stdout(&args, File::create("/dev/full").unwrap().into());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        let last = stderr.lines().last().unwrap_or_default();
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(
            last.starts_with("error: <stdout>: ") && last.contains("No space left"),
            "{name}: {stderr}"
        );
    }
}

#[test]
fn a_closed_stdout_silences_the_output_not_the_work() {
    let dir = tempfile::tempdir().unwrap();
    for (name, args) in commands(dir.path()) {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = run_with_stdout(&args, writer.into());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    for written in [
        "cell",
        "rigid/v.npy",
        "analyze/cmax.csv",
        "init/state.chk",
        "run/cmax.csv",
    ] {
        assert!(dir.path().join(written).exists(), "{written}");
    }
}
