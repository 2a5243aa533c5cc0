//! Luo–Rudy 1991 in the configuration (`[ionic] model = "luo-rudy-1991"`), in
//! `cardiomech cell` (`--model luo-rudy-1991`, `--s1s2`), in the pre-run in both
//! precisions and in a short coupled run with the normalising activation law
//! (`[activation] kind = "normalised"`) and the SAC's reversal potential (`[sac]
//! reversal`). The single-cell verification is in `tests/ionic_models.rs`.
#![cfg(feature = "cli")]

use std::process::Command;

use cardiomech::ionic::{IonicModel, LuoRudy1991, Scheme};
use cardiomech::kinematics::{ActivationLaw, NormalisedActivation};
use cardiomech::study::{ActivationChoice, Config, IonicChoice};

#[test]
fn the_configuration_chooses_luo_rudy_1991_with_overrides_and_round_trips() {
    let config =
        Config::from_toml_str("[ionic]\nmodel = \"luo-rudy-1991\"\ng_si = 0.05\nk_o = 7.0\n")
            .unwrap();
    let expected = LuoRudy1991 {
        g_si: 0.05,
        k_o: 7.0,
        ..LuoRudy1991::PAPER
    };
    assert_eq!(config.ionic, IonicChoice::LuoRudy1991(expected));
    assert_eq!(config.ionic.name(), "luo-rudy-1991");
    config.validate().unwrap();
    // written out and read back: the same parameters
    let written = config.to_toml_complete();
    assert_eq!(Config::from_toml_str(&written).unwrap().ionic, config.ionic);
    // the default parameters are the paper's
    let paper = Config::from_toml_str("[ionic]\nmodel = \"luo-rudy-1991\"\n").unwrap();
    assert_eq!(paper.ionic, IonicChoice::LuoRudy1991(LuoRudy1991::PAPER));
    // a higher [K]o depolarises the rest (E_K1 rises): its own resting state
    let (v7, _) = expected.rest().unwrap();
    let (v54, _) = LuoRudy1991::PAPER.rest().unwrap();
    assert!(v7 > v54 + 5.0, "{v7} vs {v54}");
}

#[test]
fn bad_luo_rudy_1991_keys_and_values_are_refused_in_one_line_naming_them() {
    let refused = |text: &str, what: &str| {
        let message = match Config::from_toml_str(text) {
            Err(message) => message,
            Ok(config) => config.validate().unwrap_err().to_string(),
        };
        assert!(message.contains(what), "{message:?} does not name {what}");
        assert!(!message.contains('\n'), "{message:?} is not one line");
    };
    refused("[ionic]\nmodel = \"luo-rudy-1991\"\ng_nak = 1.0\n", "g_nak");
    refused("[ionic]\nmodel = \"luo-rudy-1991\"\ng_na = -1.0\n", "g_na");
    refused("[ionic]\nmodel = \"luo-rudy-1991\"\nk_o = 0.0\n", "k_o");
    refused(
        "[ionic]\nmodel = \"luo-rudy-1991\"\ntemperature = nan\n",
        "temperature",
    );
    refused(
        "[ionic]\nmodel = \"luo-rudy-1991\"\npreset = \"x\"\n",
        "preset",
    );
    refused(
        "[activation]\nkind = \"normalised\"\nbeta = 0.2\nv_rest = 40.0\nv_peak = -84.0\n",
        "v_peak",
    );
    refused(
        "[activation]\nkind = \"normalised\"\nbeta = 1.5\nv_rest = -84.0\nv_peak = 40.0\n",
        "beta",
    );
    refused(
        "[activation]\nkind = \"normalised\"\nbeta = 0.2\nv_rest = -84.0\n",
        "v_peak",
    );
    refused("[sac]\nreversal = inf\n", "reversal");
}

#[test]
fn the_normalised_activation_and_the_sac_reversal_parse() {
    let config = Config::from_toml_str(
        "[activation]\nkind = \"normalised\"\nbeta = 0.2\nv_rest = -84.55\nv_peak = 42.8\n\
         [sac]\ngs = 0.3\nreversal = -10.0\n",
    )
    .unwrap();
    let ActivationChoice::Normalised(law) = config.activation else {
        panic!("{:?}", config.activation)
    };
    assert_eq!(
        law,
        NormalisedActivation::try_new(0.2, -84.55, 42.8).unwrap()
    );
    assert_eq!(config.activation.name(), "normalised");
    assert_eq!(config.beta(), 0.2);
    assert_eq!(law.gamma(42.8), -0.2);
    assert_eq!(law.gamma(-84.55), 0.0);
    // --beta keeps the kind and the potentials
    let mut changed = config.clone();
    changed.set_beta(0.1).unwrap();
    assert_eq!(
        changed.activation,
        ActivationChoice::Normalised(NormalisedActivation::try_new(0.1, -84.55, 42.8).unwrap())
    );
    assert_eq!((config.sac.gs, config.sac.reversal), (0.3, -10.0));
    let back = Config::from_toml_str(&config.to_toml_complete()).unwrap();
    assert_eq!((back.activation, back.sac), (config.activation, config.sac));
    // the default is the paper's reversal; a serialised default configuration (what a
    // case's identity is made of) does not name it, so it is the configuration of
    // before; the complete form (`config --print-default`, `config.toml`) shows it
    let default = Config::default();
    assert_eq!(default.sac.reversal, 1.0);
    assert!(!default.to_toml().contains("reversal"));
    assert!(default.to_toml_complete().contains("reversal = 1.0"));
}

fn cell(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cardiomech"))
        .arg("cell")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn cell_runs_luo_rudy_1991_from_rest_with_one_action_potential_and_named_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lr91.csv");
    let output = cell(&["--model", "luo-rudy-1991", "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{output:?}");
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,v,m,h,j,d,f,X,ca_i"));
    let first: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let (v_rest, s_rest) = IonicModel::<f64>::resting_state(&LuoRudy1991::default());
    assert_eq!(first[1], v_rest, "starts at rest");
    assert_eq!(&first[2..], &s_rest[..]);
    // 600 ms at dt = 0.02: 30001 samples
    assert_eq!(text.lines().count(), 1 + 30001);
    let stdout = String::from_utf8(output.stdout).unwrap();
    // one action potential: peak about +43 mV, APD90 about 367 ms
    let apd: f64 = stdout
        .split("APD90 ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!((300.0..450.0).contains(&apd), "{stdout}");
    // a stimulus too weak to fire: no action potential
    let output = cell(&[
        "--model",
        "luo-rudy-1991",
        "--stim-amplitude",
        "5",
        "--t-end",
        "100",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{output:?}");
    let stdout = String::from_utf8(output.stdout).unwrap();
    assert!(stdout.contains("APD90 none"), "{stdout}");
    // bad input: one line naming the flag
    for (args, named) in [
        (vec!["--preset", "x"], "--preset x"),
        (vec!["--k", "8"], "--k"),
        (vec!["--dt", "-0.01"], "dt"),
    ] {
        let mut args = args;
        args.extend(["--model", "luo-rudy-1991", "--out", out.to_str().unwrap()]);
        let output = cell(&args);
        assert!(!output.status.success());
        let stderr = String::from_utf8(output.stderr).unwrap();
        assert!(stderr.contains(named), "{args:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

#[test]
fn cell_s1s2_gives_the_luo_rudy_1991_restitution_curve() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lr91.csv");
    let output = cell(&[
        "--model",
        "luo-rudy-1991",
        "--t-end",
        "20",
        "--out",
        out.to_str().unwrap(),
        "--s1s2",
        "1000:3:800,500,400,300",
    ]);
    assert!(output.status.success(), "{output:?}");
    let csv = std::fs::read_to_string(dir.path().join("restitution.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows[0], ["s2", "di", "apd90", "apd90_s1"]);
    assert_eq!(rows.len(), 5);
    let apd = |row: &[&str]| row[2].parse::<f64>().ok();
    // S2 = 800, 500, 400 ms fire with shorter APDs the shorter the interval; S2 = 300 ms
    // falls inside the last S1 action potential (about 355 ms): no response
    let (a800, a500, a400) = (
        apd(&rows[1]).unwrap(),
        apd(&rows[2]).unwrap(),
        apd(&rows[3]).unwrap(),
    );
    assert!(a800 > a500 && a500 > a400, "{csv}");
    assert_eq!(&rows[4][1..], ["", "", rows[4][3]], "{csv}");
    let s1: f64 = rows[1][3].parse().unwrap();
    assert!((300.0..420.0).contains(&s1), "{csv}");
    assert!(dir.path().join("restitution.png").exists());
}

#[test]
fn the_prerun_runs_luo_rudy_1991_in_both_precisions() {
    for precision in ["f64", "f32"] {
        // tissue in mm, ms, mm^2/ms: a plane wave from the band of 2 mm
        let text = format!(
            "[tissue]\nscheme = \"rush-larsen\"\ndt = 0.02\nconductivity = [0.1, 0.1]\n\
             [prerun]\nt_end = 5.0\nprecision = \"{precision}\"\n[tissue.grid]\nnx = 80\nny = 4\n\
             h = 0.25\norigin = [0.0, 0.0]\n[prerun.protocol]\nkind = \"plane-wave\"\n\
             width = 2.0\nw_r = 0.0\n[ionic]\nmodel = \"luo-rudy-1991\"\n"
        );
        let config = Config::from_toml_str(&text).unwrap();
        assert_eq!(config.tissue.scheme, Scheme::RushLarsen);
        let state = cardiomech::study::prerun_state(&config).unwrap();
        let v = state.v();
        // the band fired and the wave is on its way: 1 mm beyond the band excited,
        // 10 mm away still at rest
        assert!(v[12] > 0.0 && v[48] < -80.0, "{precision}: {:?}", &v[..80]);
        assert_eq!(state.n_states(), 7);
    }
}

/// A short coupled run (10 ms) of Luo–Rudy 1991 on a 10 mm tissue, with the mechanics,
/// the normalising activation law and a SAC reversing at -10 mV: it runs to the end
/// and writes its outputs.
#[test]
fn a_coupled_run_with_luo_rudy_1991_runs_to_the_end() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("lr91.toml");
    std::fs::write(
        &config,
        "[tissue]\nscheme = \"rush-larsen\"\ndt = 0.02\nconductivity = [0.1, 0.05]\n\
         [prerun]\nt_end = 5.0\n[tissue.grid]\nnx = 40\nny = 40\nh = 0.25\norigin = [0.0, 0.0]\n\
         [prerun.protocol]\nkind = \"plane-wave\"\nwidth = 2.0\nw_r = 0.0\n\
         [ionic]\nmodel = \"luo-rudy-1991\"\n\
         [coupling]\nmechanics_interval = 50\nt_end = 10.0\n\
         [coupling.conductivity]\nkind = \"fixed\"\ndxx = 0.1\ndyy = 0.05\n\
         [activation]\nkind = \"normalised\"\nbeta = 0.2\nv_rest = -84.55\nv_peak = 42.8\n\
         [sac]\ngs = 0.3\nreversal = -10.0\n\
         [output]\nprobes = [[5.0, 5.0], [1.0, 1.0]]\ntips = false\nelectrodes = []\n",
    )
    .unwrap();
    let out = dir.path().join("run");
    let status = Command::new(env!("CARGO_BIN_EXE_cardiomech"))
        .args(["run", "--config"])
        .arg(&config)
        .arg("--init")
        .arg(dir.path().join("init"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert!(status.status.success(), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["intervals"], 10, "{summary}");
    for file in ["cmax.csv", "probes.csv", "fields_end.vts", "v_end.png"] {
        assert!(out.join(file).is_file(), "{file}");
    }
    let written = Config::from_toml_file(out.join("config.toml")).unwrap();
    assert_eq!(written.sac.reversal, -10.0);
    assert_eq!(written.activation.name(), "normalised");
}
