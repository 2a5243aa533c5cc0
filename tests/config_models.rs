//! Models chosen in the configuration: `[ionic]`, `[material]`, `[activation]` and
//! `[sac]` parse into the library's types, refuse unknown keys, print as a person would
//! write them, refuse the keys of the older layout with where they moved, and
//! `cardiomech run --config F` runs every shipped ionic model with every material to
//! the end, with its outputs.
#![cfg(feature = "cli")]

mod common;

use std::path::Path;
use std::process::Command;

use cardiomech::constitutive::HolzapfelOgden;
use cardiomech::coupled::SacForm;
use cardiomech::ionic::MitchellSchaeffer;
use cardiomech::study::{ActivationChoice, Config, IonicChoice, MaterialChoice, MOVED_KEYS};

fn parse(text: &str) -> Result<Config, String> {
    Config::from_toml_str(text)
}

#[test]
fn each_model_table_parses_into_the_library_types() {
    let config = parse(
        r#"
        [ionic]
        model = "mitchell-schaeffer"
        tau_close = 140.0
        [material]
        kind = "holzapfel-ogden"
        [material.passive]
        a = 2000.0
        b = 8.0
        a_f = 600000.0
        b_f = 16.0
        [activation]
        kind = "saturating"
        beta = 0.2
        gamma_max = 0.4
        [sac]
        kind = "none"
        gs = 0.3
        "#,
    )
    .unwrap();
    let expected = MitchellSchaeffer {
        tau_close: 140.0,
        ..MitchellSchaeffer::default()
    };
    assert_eq!(config.ionic, IonicChoice::MitchellSchaeffer(expected));
    let MaterialChoice::HolzapfelOgden { passive, .. } = config.material else {
        panic!("{:?}", config.material)
    };
    assert_eq!(
        passive,
        HolzapfelOgden::try_new(2000.0, 8.0, 600000.0, 16.0).unwrap()
    );
    assert!(matches!(config.activation, ActivationChoice::Saturating(_)));
    assert_eq!(config.beta(), 0.2);
    assert_eq!((config.sac.form, config.gs()), (SacForm::None, 0.3));
    // a table without its tag is of the default kind
    let untagged = parse("[activation]\nbeta = 0.2\n[material.passive]\nmu = 1000.0\n").unwrap();
    assert_eq!(untagged.activation.name(), "linear");
    assert_eq!(untagged.beta(), 0.2);
    assert_eq!(untagged.material.name(), "neo-hookean-penalty");
    assert_ne!(untagged.material, MaterialChoice::default());
    // the defaults are the paper's
    let default = parse("").unwrap();
    assert_eq!(default, Config::default());
    assert_eq!((default.beta(), default.gs()), (0.15, 0.15));
}

#[test]
fn each_choice_is_named_by_its_tag() {
    let tag = |value: toml::Table, key: &str| value[key].as_str().unwrap().to_string();
    let config = parse(
        "[ionic]\nmodel = \"mitchell-schaeffer\"\n[material]\nkind = \"holzapfel-ogden\"\n\
         [activation]\nkind = \"saturating\"\nbeta = 0.2\ngamma_max = 0.4\n",
    )
    .unwrap();
    for config in [Config::default(), config] {
        let ionic = toml::Table::try_from(config.ionic).unwrap();
        assert_eq!(tag(ionic, "model"), config.ionic.name());
        let material = toml::Table::try_from(config.material).unwrap();
        assert_eq!(tag(material, "kind"), config.material.name());
        let activation = toml::Table::try_from(config.activation).unwrap();
        assert_eq!(tag(activation, "kind"), config.activation.name());
    }
}

#[test]
fn unknown_keys_and_kinds_are_refused_with_their_name() {
    for (text, word) in [
        (
            "[ionic]\nmodel = \"mitchell-schaeffer\"\ntau = 1.0\n",
            "tau",
        ),
        ("[ionic]\nmodel = \"hodgkin-huxley\"\n", "hodgkin-huxley"),
        ("[material]\nkind = \"rubber\"\n", "rubber"),
        (
            "[material]\nkind = \"holzapfel-ogden\"\nmu = 2000.0\n",
            "mu",
        ),
        ("[activation]\nkind = \"linear\"\nbeta = 0.1\nn = 2\n", "n"),
        (
            "[activation]\nkind = \"saturating\"\nbeta = 0.1\ngamma_max = 1.5\n",
            "gamma_max",
        ),
        ("[sac]\nkind = \"quadratic\"\n", "quadratic"),
    ] {
        let e = parse(text).unwrap_err();
        assert!(e.contains(word), "{text}: {e}");
    }
}

#[test]
fn keys_of_the_older_layout_say_where_they_moved() {
    for (old, new) in MOVED_KEYS {
        let (table, key) = old.rsplit_once('.').unwrap();
        let text = format!("[{table}]\n{key} = 1.0\n");
        let e = parse(&text).unwrap_err();
        assert!(
            e.contains(&format!("[{table}] {key}")) && e.contains(new),
            "{text}: {e}"
        );
    }
    // a whole old table, as files of the first layout have it
    let e = parse("[electrics.model]\nk = 8.0\n").unwrap_err();
    assert!(e.contains("[ionic]"), "{e}");
    let e = parse("[coupling]\nbeta = 0.2\ngs = 0.1\n").unwrap_err();
    assert!(e.contains("[activation] beta"), "{e}");
}

#[test]
fn the_printed_default_is_short_commented_and_parses_back() {
    let text = Config::default().to_toml_complete();
    assert_eq!(parse(&text).unwrap(), Config::default());
    assert!(text.contains("flush_below = 1e-150"), "{text}");
    assert!(text.contains("origin = [-100.0, -100.0]"), "{text}");
    assert!(text.lines().all(|line| line.len() <= 100), "{text}");
    // a comment above every top-level table
    let lines: Vec<&str> = text.lines().collect();
    for (k, line) in lines.iter().enumerate() {
        let top_level = line.starts_with('[') && !line.contains('.');
        if top_level {
            assert!(
                k > 0 && lines[k - 1].starts_with('#'),
                "{line} has no comment"
            );
        }
    }
    // and so does every other choice of models
    let other = parse(
        "[ionic]\nmodel = \"mitchell-schaeffer\"\n[material]\nkind = \"holzapfel-ogden\"\n\
         [activation]\nkind = \"saturating\"\nbeta = 0.2\ngamma_max = 0.4\n",
    )
    .unwrap();
    assert_eq!(parse(&other.to_toml_complete()).unwrap(), other);
}

/// The small tissue with the models of `ionic` and `material` (TOML table bodies).
fn write_config(dir: &Path, ionic: &str, material: &str) -> std::path::PathBuf {
    let mut text = common::small_config().to_toml_complete();
    // the protocol's refractory value for the model's recovery variable
    // (and Mitchell–Schaeffer has forward Euler only)
    let (model_table, w_r, scheme) = match ionic {
        "mitchell-schaeffer" => ("model = \"mitchell-schaeffer\"\n", 0.0, "explicit-euler"),
        _ => ("model = \"aliev-panfilov\"\n", 1.0, "semi-implicit"),
    };
    let start = text.find("[ionic]\n").unwrap();
    let end = start + text[start..].find("\n\n").unwrap();
    text.replace_range(start..end, &format!("[ionic]\n{model_table}"));
    text = text.replace("w_r = 1.0", &format!("w_r = {w_r:?}"));
    text = text.replace(
        "scheme = \"semi-implicit\"",
        &format!("scheme = \"{scheme}\""),
    );
    let start = text.find("[material]\n").unwrap();
    let rest = &text[start..];
    let end = start + rest.find("\n# ").unwrap_or(rest.len());
    text.replace_range(start..end, &format!("[material]\nkind = \"{material}\"\n"));
    let path = dir.join(format!("{ionic}-{material}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn run_with_every_ionic_model_and_material_runs_to_the_end() {
    let dir = tempfile::tempdir().unwrap();
    for ionic in ["aliev-panfilov", "mitchell-schaeffer"] {
        for material in ["neo-hookean-penalty", "holzapfel-ogden"] {
            let config = write_config(dir.path(), ionic, material);
            assert_eq!(Config::from_toml_file(&config).unwrap().ionic.name(), ionic);
            let out = dir.path().join(format!("run-{ionic}-{material}"));
            let status = Command::new(env!("CARGO_BIN_EXE_cardiomech"))
                .args(["run", "--t-end", "10", "--beta", "0.2", "--gs", "0.3"])
                .arg("--config")
                .arg(&config)
                .arg("--init")
                .arg(dir.path().join("init"))
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&status.stderr);
            assert!(status.status.success(), "{ionic} {material}: {stderr}");
            let summary: serde_json::Value =
                serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
            assert_eq!(summary["intervals"], 10, "{ionic} {material}");
            assert_eq!(summary["beta"], 0.2);
            assert_eq!(
                summary.get("kernel").is_some(),
                ionic == "aliev-panfilov",
                "{summary}"
            );
            for file in ["cmax.csv", "probes.csv", "fields_end.vts", "v_end.png"] {
                assert!(out.join(file).is_file(), "{ionic} {material}: {file}");
            }
            // the folder can be reproduced: its complete configuration, t_end, version
            assert_eq!(summary["t_end"], 10.0);
            assert_eq!(summary["version"], env!("CARGO_PKG_VERSION"));
            let written = Config::from_toml_file(out.join("config.toml")).unwrap();
            let mut expected = Config::from_toml_file(&config).unwrap();
            expected.set_beta(0.2).unwrap();
            expected.set_gs(0.3);
            expected.coupling.t_end = 10.0;
            assert_eq!(written, expected.resolved(), "{ionic} {material}");
        }
    }
    // the two models' initial conditions are kept apart in the init directory
    let by_config = dir.path().join("init").join("by-config");
    assert_eq!(std::fs::read_dir(by_config).unwrap().count(), 1);
}
