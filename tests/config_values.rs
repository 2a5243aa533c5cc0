//! Failure class 4 of the hardening issue (in part): configuration values that no
//! table checks alone are refused when the file is read, and again after the command
//! line changed them, with the key's name.
#![cfg(feature = "cli")]

mod common;

use std::process::Command;

use cardiomech::study::Config;

#[test]
fn bad_values_are_refused_with_the_key_name_when_read() {
    let dir = tempfile::tempdir().unwrap();
    for (text, key) in [
        ("[activation]\nbeta = nan\n", "beta"),
        ("[activation]\nbeta = inf\n", "beta"),
        ("[sac]\ngs = -0.1\n", "gs"),
        (
            "[ionic]\nmodel = \"mitchell-schaeffer\"\ntau_in = -1.0\n",
            "tau_in",
        ),
        ("[output]\nprobes = [[1e9, 0.0]]\n", "[output] probes"),
        ("[output]\nprobes = [[nan, 0.0]]\n", "[output] probes"),
        ("[output]\nprobes = [[0.0, 100.0]]\n", "[output] probes"), // the end is outside
        ("[output]\nprobes = [[-100.5, 0.0]]\n", "[output] probes"),
        ("[coupling]\nt_end = -1.0\n", "t_end"),
        // shorter than one mechanics interval (50 x 0.02): nothing to simulate
        ("[coupling]\nt_end = 0.49\n", "t_end"),
        ("[coupling]\nmechanics_interval = 100000\n", "t_end"),
        // the tips' delay: whole mechanics intervals (1 time unit here), finite, >= 0
        ("[output]\ntip_delay = -1.0\n", "[output] tip_delay"),
        ("[output]\ntip_delay = 2.5\n", "[output] tip_delay"),
        ("[output]\ntip_delay = 0.4\n", "[output] tip_delay"),
        ("[output]\ntip_delay = nan\n", "[output] tip_delay"),
        ("[output]\ntip_delay = 1e300\n", "[output] tip_delay"),
        // spiral segments that lay nothing on the 200 x 200 tissue [-100, 100)^2
        (
            "[prerun.protocol]\nkind = \"broken-wave\"\n[prerun.protocol.segments.excited]\nx = [500.0, 580.0]\ny = [0.0, 4.0]\n",
            "[prerun.protocol.segments.excited]",
        ),
        (
            "[prerun.protocol]\nkind = \"broken-wave\"\n[prerun.protocol.segments.refractory]\nx = [-40.0, 40.0]\ny = [-300.0, -297.0]\n",
            "[prerun.protocol.segments.refractory]",
        ),
        (
            "[prerun.protocol]\nkind = \"literal\"\n[prerun.protocol.segments.excited]\nx = [0.2, 0.4]\ny = [0.2, 0.4]\n",
            "contains no node",
        ),
    ] {
        let file = dir.path().join("bad.toml");
        std::fs::write(&file, text).unwrap();
        let e = Config::from_toml_file(&file).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("bad.toml"), "{text}: {e}");
    }
    // the corners of the domain are inside
    let file = dir.path().join("good.toml");
    std::fs::write(
        &file,
        "[output]\nprobes = [[-100.0, -100.0], [99.5, 99.5]]\n",
    )
    .unwrap();
    assert!(Config::from_toml_file(&file).is_ok());
}

#[test]
fn a_bad_flag_is_refused_with_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cardiomech"))
        .args(["run", "--beta", "nan", "--t-end", "1"])
        .arg("--out")
        .arg(dir.path().join("run"))
        .arg("--init")
        .arg(dir.path().join("init"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("`beta` = NaN"), "{stderr}");
    assert!(
        !dir.path().join("init").exists(),
        "refused before the pre-run"
    );
}

#[test]
fn runs_and_sweeps_of_no_interval_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let (init, out) = (p("init"), p("out"));
    for args in [
        vec!["run", "--t-end", "0.3", "--init", &init, "--out", &out],
        vec![
            "sweep", "--t-end", "0.3", "--beta", "0.1", "--gs", "0.1", "--init", &init, "--out",
            &out,
        ],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_cardiomech"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(
            stderr.contains("`t_end` = 0.3") && stderr.contains("simulate nothing"),
            "{stderr}"
        );
    }
    assert!(
        !dir.path().join("init").exists(),
        "refused before the pre-run"
    );
}

/// A run too short to classify (fewer samples than the vanishing window and fewer peaks
/// than a periodic class needs) is not called aperiodic from nothing: its class is
/// `insufficient-data`, in `summary.json` and on the run line.
#[test]
fn runs_too_short_to_classify_say_insufficient_data() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    std::fs::write(p("small.toml"), common::small_config().to_toml()).unwrap();
    let (config, init) = (p("small.toml"), p("init"));
    for t_end in ["1", "3", "30"] {
        let out = p(&format!("out{t_end}"));
        let o = Command::new(env!("CARGO_BIN_EXE_cardiomech"))
            .args(["run", "--config", &config, "--init", &init, "--out", &out])
            .args(["--beta", "0", "--gs", "0", "--t-end", t_end])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(stdout.contains(": insufficient-data ("), "{stdout}");
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(format!("{out}/summary.json")).unwrap()).unwrap();
        assert_eq!(summary["classification"], "insufficient-data", "{t_end}");
        assert!(summary["cycles"].as_u64().unwrap() < 5, "{t_end}");
    }
}

/// A grid table without `origin` centres the domain (the refined configurations of
/// `docs/convergence/` need only `nx`, `ny`, `h`); a written origin is kept, and the
/// printed configuration names it, so that it parses back to the same grid.
#[test]
fn a_grid_without_origin_is_centred() {
    use cardiomech::study::Config;
    let centred: Config = toml::from_str("[tissue.grid]\nnx = 400\nny = 300\nh = 0.5\n").unwrap();
    let grid = centred.tissue.grid;
    assert_eq!(grid.origin(), [-100.0, -75.0]);
    assert_eq!(Config::default().tissue.grid.origin(), [-100.0, -100.0]);
    let placed: Config =
        toml::from_str("[tissue.grid]\nnx = 40\nny = 40\nh = 1.0\norigin = [0.0, 5.0]\n").unwrap();
    assert_eq!(placed.tissue.grid.origin(), [0.0, 5.0]);
    let printed = toml::to_string(&centred).unwrap();
    let back: Config = toml::from_str(&printed).unwrap();
    assert_eq!(back.tissue.grid, grid);
    // the other keys stay required, with their name in the message
    let err = toml::from_str::<Config>("[tissue.grid]\nnx = 40\nh = 1.0\n").unwrap_err();
    assert!(err.to_string().contains("ny"), "{err}");
}

/// The resolution presets: `paper` is the default configuration, `refined` is level L3
/// of `docs/convergence.md` (its file there) and keeps the physical protocol: one
/// mechanics solve per time unit, mechanics spacing 2 in length units; an unknown name
/// is refused naming `--preset`.
#[test]
fn the_resolution_presets_are_the_documented_levels() {
    use cardiomech::study::{Config, Resolution};
    assert_eq!(Resolution::Paper.config(), Config::default());
    let refined = Resolution::from_name("refined").unwrap().config();
    let l3 = Config::from_toml_file(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/convergence/L3.toml"),
    )
    .unwrap();
    assert_eq!(refined, l3);
    let grid = refined.tissue.grid;
    assert_eq!(
        (grid.nx() as f64 * grid.h(), grid.origin()),
        (200.0, [-100.0, -100.0])
    );
    let mechanics_dt = refined.coupling.mechanics_interval as f64 * refined.tissue.dt;
    assert!((mechanics_dt - 1.0).abs() < 1e-12);
    assert_eq!(refined.mechanics.spacing as f64 * grid.h(), 2.0);
    let err = Resolution::from_name("converged").unwrap_err().to_string();
    assert!(err.contains("--preset") && err.contains("refined"), "{err}");
    let printed = Command::new(env!("CARGO_BIN_EXE_cardiomech"))
        .args(["config", "--preset", "refined"])
        .output()
        .unwrap();
    assert!(printed.status.success());
    let back: Config = toml::from_str(&String::from_utf8(printed.stdout).unwrap()).unwrap();
    assert_eq!(back, refined);
}
