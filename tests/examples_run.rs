//! The downstream quick-start examples run to the end, and those that go through
//! `study::Case` write the outputs of `cardiomech run` and resume from their checkpoint
//! (a second run continues from the finished checkpoint instead of starting over).
//! `cargo test` builds the examples next to the test binaries; this runs them in a
//! temporary directory.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The built example `name` (`target/<profile>/examples/<name>`).
fn example(name: &str) -> PathBuf {
    let test = std::env::current_exe().unwrap();
    let profile = test.parent().unwrap().parent().unwrap();
    profile
        .join("examples")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX))
}

fn run(name: &str, dir: &Path) -> String {
    let out = Command::new(example(name))
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("{name}: {e} (is it built?)"));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{name}: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

#[test]
fn the_case_examples_write_every_output_and_resume() {
    for (name, out) in [
        ("coupled_custom", "out/coupled_custom"),
        ("custom_energy", "out/custom_energy"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let first = run(name, dir.path());
        let out = dir.path().join(out);
        for file in ["cmax.csv", "probes.csv", "summary.json", "fields_end.vts"] {
            assert!(out.join(file).is_file(), "{name}: {file} missing\n{first}");
        }
        let cmax = std::fs::read(out.join("cmax.csv")).unwrap();
        // the second run resumes from the finished checkpoint: same series
        let second = run(name, dir.path());
        assert_eq!(std::fs::read(out.join("cmax.csv")).unwrap(), cmax, "{name}");
        if name == "coupled_custom" {
            assert!(second.contains("resumed at t = 1000"), "{second}");
        }
    }
}

#[test]
fn the_ionic_model_example_measures_a_propagating_wave() {
    let dir = tempfile::tempdir().unwrap();
    let stdout = run("mitchell_schaeffer", dir.path());
    assert!(stdout.contains("conduction velocity"), "{stdout}");
}
