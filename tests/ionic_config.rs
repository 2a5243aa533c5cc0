//! The ionic models with published parameter sets in the configuration (`[ionic]
//! model = "fenton-karma" / "bueno-orovio"`, `preset`, overriding keys) and in
//! `cardiomech cell` (`--model`, `--preset`, `--s1s2`); the Rush–Larsen scheme's
//! contract (which models support it, that a gate takes its exact exponential).
#![cfg(feature = "cli")]

use std::process::Command;

use cardiomech::ionic::cell::{CellRun, HeldStretch};
use cardiomech::ionic::{
    AlievPanfilov, BuenoOrovio, FentonKarma, IonicModel, MitchellSchaeffer, Presets, Scheme,
};
use cardiomech::study::{Config, IonicChoice, Preset};

#[test]
fn a_preset_with_overrides_parses_and_round_trips() {
    let config = Config::from_toml_str(
        "[ionic]\nmodel = \"fenton-karma\"\npreset = \"mbr\"\ntau_d = 0.41\n",
    )
    .unwrap();
    let expected = FentonKarma {
        tau_d: 0.41,
        ..FentonKarma::MODIFIED_BEELER_REUTER
    };
    assert_eq!(
        config.ionic,
        IonicChoice::FentonKarma(Preset {
            preset: "mbr",
            parameters: expected
        })
    );
    // without a preset: the first set; integers are numbers
    let default =
        Config::from_toml_str("[ionic]\nmodel = \"bueno-orovio\"\ntau_o1 = 400\n").unwrap();
    assert_eq!(
        default.ionic,
        IonicChoice::BuenoOrovio(Preset::named("epi").unwrap())
    );
    // the printed form holds the preset and every parameter, and reads back the same
    for text in [
        "[ionic]\nmodel = \"bueno-orovio\"\npreset = \"endo\"\ntau_si = 3.0\n",
        "[ionic]\nmodel = \"fenton-karma\"\npreset = \"gp\"\n",
    ] {
        let config = Config::from_toml_str(text).unwrap();
        for printed in [config.to_toml(), config.to_toml_complete()] {
            assert!(printed.contains("preset = "), "{printed}");
            assert_eq!(Config::from_toml_str(&printed).unwrap(), config);
        }
    }
    // every preset of both models parses by name
    for (name, parameters) in FentonKarma::PRESETS {
        let text = format!("[ionic]\nmodel = \"fenton-karma\"\npreset = \"{name}\"\n");
        let config = Config::from_toml_str(&text).unwrap();
        assert_eq!(
            config.ionic,
            IonicChoice::FentonKarma(Preset {
                preset: name,
                parameters: *parameters
            })
        );
        config.validate().unwrap();
    }
    for (name, parameters) in BuenoOrovio::PRESETS {
        let text = format!("[ionic]\nmodel = \"bueno-orovio\"\npreset = \"{name}\"\n");
        let config = Config::from_toml_str(&text).unwrap();
        assert_eq!(
            config.ionic,
            IonicChoice::BuenoOrovio(Preset {
                preset: name,
                parameters: *parameters
            })
        );
        config.validate().unwrap();
    }
}

#[test]
fn the_examples_of_the_configuration_page_parse_and_validate() {
    let page = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/docs/configuration.md"
    ))
    .unwrap();
    let blocks: Vec<&str> = page
        .split("```toml\n")
        .skip(1)
        .map(|rest| &rest[..rest.find("```").unwrap()])
        .collect();
    assert!(blocks.len() >= 2);
    for text in &blocks {
        let config = Config::from_toml_str(text).unwrap_or_else(|e| panic!("{e}: {text}"));
        config.validate().unwrap();
    }
    let bueno_orovio = blocks
        .iter()
        .map(|text| Config::from_toml_str(text).unwrap())
        .find_map(|config| match config.ionic {
            IonicChoice::BuenoOrovio(ionic) => Some((config, ionic)),
            _ => None,
        })
        .unwrap();
    let (config, ionic) = bueno_orovio;
    assert_eq!(ionic.preset, "endo");
    assert_eq!(
        ionic.parameters,
        BuenoOrovio {
            tau_si: 3.0,
            ..BuenoOrovio::ENDO
        }
    );
    assert_eq!(config.tissue.scheme, Scheme::RushLarsen);
}

#[test]
fn unknown_keys_presets_and_bad_values_are_refused_naming_them() {
    let refused = |text: &str, what: &str| {
        let message = Config::from_toml_str(text).unwrap_err();
        assert!(message.contains(what), "{message:?} does not name {what}");
        assert!(!message.contains('\n'), "{message:?} is not one line");
    };
    refused("[ionic]\nmodel = \"fenton-karma\"\ntau_x = 1.0\n", "tau_x");
    refused(
        "[ionic]\nmodel = \"bueno-orovio\"\npreset = \"rv\"\n",
        "`rv`",
    );
    refused("[ionic]\nmodel = \"bueno-orovio\"\npreset = 3\n", "preset");
    let negative = Config::from_toml_str("[ionic]\nmodel = \"bueno-orovio\"\ntau_fi = -0.1\n")
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(negative.contains("tau_fi"), "{negative}");
    let negative = Config::from_toml_str("[ionic]\nmodel = \"fenton-karma\"\ntau_d = 0\n")
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(negative.contains("tau_d"), "{negative}");
}

#[test]
fn rush_larsen_is_supported_exactly_by_the_models_with_gates() {
    let rl = Scheme::RushLarsen;
    assert!(!IonicModel::<f64>::supports(&AlievPanfilov::default(), rl));
    assert!(IonicModel::<f64>::check_step(&AlievPanfilov::default(), rl, 0.02).is_err());
    for supports in [
        IonicModel::<f64>::supports(&MitchellSchaeffer::default(), rl),
        IonicModel::<f64>::supports(&FentonKarma::default(), rl),
        IonicModel::<f64>::supports(&BuenoOrovio::default(), rl),
        IonicModel::<f32>::supports(&BuenoOrovio::default(), rl),
    ] {
        assert!(supports);
    }
    // a model of the user's without gates: forward Euler only
    struct Decay;
    impl IonicModel for Decay {
        fn name(&self) -> &str {
            "decay"
        }
        fn state_names(&self) -> &[&'static str] {
            &["x"]
        }
        fn resting_state(&self) -> (f64, Vec<f64>) {
            (0.0, vec![0.0])
        }
        fn rates(&self, v: f64, s: &[f64], ds: &mut [f64]) -> f64 {
            ds[0] = -s[0];
            -v
        }
    }
    assert!(!Decay.supports(rl) && Decay.supports(Scheme::ExplicitEuler));
    assert!(Decay.check_step(rl, 0.1).is_err());
    // gates that are not ascending state indices are refused at the check, not a panic
    struct BadGates;
    impl IonicModel for BadGates {
        fn name(&self) -> &str {
            "bad-gates"
        }
        fn state_names(&self) -> &[&'static str] {
            &["x"]
        }
        fn resting_state(&self) -> (f64, Vec<f64>) {
            (0.0, vec![0.0])
        }
        fn rates(&self, _: f64, s: &[f64], ds: &mut [f64]) -> f64 {
            ds[0] = -s[0];
            0.0
        }
        fn gates(&self) -> &[usize] {
            &[3]
        }
    }
    let message = BadGates.check_step(rl, 0.1).unwrap_err().to_string();
    assert!(
        message.contains("bad-gates") && message.contains("[3]"),
        "{message}"
    );
}

#[test]
fn a_gate_takes_its_exact_exponential_at_any_time_step() {
    // Mitchell-Schaeffer at v = 0 stays at v = 0 (dv/dt = h v^2 (1 - v) / tau_in - v /
    // tau_out), and its gate opens as h(t) = 1 - (1 - h0) exp(-t / tau_open): Rush-Larsen
    // is exact for it, even for dt >> tau_open, where forward Euler overshoots h = 1
    let model = MitchellSchaeffer::default();
    for dt in [1.0, 50.0, 500.0] {
        let run = |scheme| {
            CellRun {
                dt,
                t_end: 1000.0,
                scheme,
                stretch: HeldStretch::NONE,
            }
            .run(&model, 0.0, &[0.0])
            .unwrap()
        };
        let trace = run(Scheme::RushLarsen);
        for (t, h) in trace.t.iter().zip(trace.state(0)) {
            let exact = 1.0 - (-t / model.tau_open).exp();
            assert!((h - exact).abs() < 1e-14, "dt {dt}, t {t}: {h} vs {exact}");
        }
        if dt > 2.0 * model.tau_open {
            assert!(run(Scheme::ExplicitEuler).state(0).any(|h| h > 1.0));
        }
    }
}

fn cell(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cardiomech"))
        .arg("cell")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn cell_runs_every_model_from_rest_with_its_named_columns() {
    let dir = tempfile::tempdir().unwrap();
    for (model, columns) in [
        ("mitchell-schaeffer", "t,v,h"),
        ("fenton-karma", "t,v,v_gate,w_gate"),
        ("bueno-orovio", "t,v,v_gate,w_gate,s"),
    ] {
        let out = dir.path().join(format!("{model}.csv"));
        let output = cell(&[
            "--model",
            model,
            "--t-end",
            "400",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(output.status.success(), "{output:?}");
        let text = std::fs::read_to_string(&out).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(columns));
        let first: Vec<f64> = lines
            .next()
            .unwrap()
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(first[1], 0.0, "{model} starts at rest");
        let stdout = String::from_utf8(output.stdout).unwrap();
        assert!(
            stdout.contains("APD90 2"),
            "{model}: one action potential: {stdout}"
        );
    }
    // Aliev-Panfilov, the default, keeps its flags and columns
    let out = dir.path().join("ap.csv");
    let output = cell(&[
        "--v0",
        "0.3",
        "--w0",
        "0",
        "--k",
        "8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{output:?}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("t,v,w\n0,0.3,0\n"), "{}", &text[..40]);
}

#[test]
fn cell_s1s2_writes_the_restitution_curve_and_bad_input_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fk.csv");
    let output = cell(&[
        "--model",
        "fenton-karma",
        "--preset",
        "mbr",
        "--t-end",
        "50",
        "--dt",
        "0.05",
        "--out",
        out.to_str().unwrap(),
        "--s1s2",
        "400:2:300,200,180,100",
    ]);
    assert!(output.status.success(), "{output:?}");
    let csv = std::fs::read_to_string(dir.path().join("restitution.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows[0], "s2,di,apd90,apd90_s1");
    assert_eq!(rows.len(), 5);
    // S2 = 100 falls inside the last S1 action potential: no response, empty fields
    assert!(rows[4].starts_with("100,,,"), "{}", rows[4]);
    assert!(dir.path().join("restitution.png").exists());
    for (args, named) in [
        (
            vec!["--model", "bueno-orovio", "--s1s2", "1000:x:300"],
            "--s1s2",
        ),
        (
            vec!["--model", "bueno-orovio", "--s1s2", "1000:8"],
            "--s1s2",
        ),
        (
            vec!["--model", "bueno-orovio", "--preset", "rv"],
            "--preset rv",
        ),
        (vec!["--preset", "epi"], "--preset epi"),
        (vec!["--model", "fenton-karma", "--w0", "0.1"], "--w0"),
    ] {
        let mut args = args;
        args.extend(["--out", out.to_str().unwrap()]);
        let output = cell(&args);
        assert!(!output.status.success());
        let stderr = String::from_utf8(output.stderr).unwrap();
        assert!(stderr.contains(named), "{args:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

#[test]
fn the_configured_models_run_the_prerun_in_both_precisions() {
    for model in ["fenton-karma", "bueno-orovio"] {
        for precision in ["f64", "f32"] {
            let text = format!(
                "[tissue]\nscheme = \"rush-larsen\"\ndt = 0.05\nconductivity = [0.1, 0.1]\n\
                 [prerun]\nt_end = 5.0\nprecision = \"{precision}\"\n[tissue.grid]\nnx = 40\nny = 8\n\
                 h = 0.5\norigin = [0.0, 0.0]\n[prerun.protocol]\nkind = \"plane-wave\"\n\
                 width = 2.0\nw_r = 0.0\n[ionic]\nmodel = \"{model}\"\n"
            );
            let config = Config::from_toml_str(&text).unwrap();
            let state = cardiomech::study::prerun_state(&config).unwrap();
            // the band of 2 mm fired and the wave is on its way: just beyond it
            // excited, 10 mm away not yet
            let v = state.v();
            assert!(
                v[4] > 0.9 && v[20] < 0.1,
                "{model} {precision}: {:?}",
                &v[..24]
            );
            assert_eq!(
                state.n_states(),
                if model == "fenton-karma" { 2 } else { 3 }
            );
        }
    }
}
