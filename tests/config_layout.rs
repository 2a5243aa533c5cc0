//! The configuration layout of `[tissue]` and `[prerun]`, and the older `[electrics]`
//! table that held both: files, cached initial conditions and run checkpoints written
//! before the split still read as the same configuration. The fixtures are what the
//! version before the split wrote (`tests/data/electrics_layout/`): the identity of
//! the run β = Gs = 0.15 (its `checkpoint.chk`) and the key of its initial condition
//! (`state.chk` of `cardiomech init`), both on a CPU whose `auto` kernel is `divide`.

use cardiomech::electrics::Tissue;
use cardiomech::ionic::Kernel;
use cardiomech::study::Config;
use cardiomech::sweep::{SweepAxis, SweepPlan};

const RUN_IDENTITY: &str = include_str!("data/electrics_layout/run_identity.toml");
const INIT_KEY: &str = include_str!("data/electrics_layout/init_key.txt");

/// The default configuration with the kernel those fixtures resolved to.
fn default_divide() -> Config {
    Config {
        tissue: Tissue {
            kernel: Kernel::Divide,
            ..Tissue::default()
        },
        ..Config::default()
    }
}

#[test]
fn a_configuration_of_the_electrics_layout_reads_as_tissue_and_prerun() {
    assert!(RUN_IDENTITY.starts_with("[electrics]"));
    let old = Config::from_toml_str(RUN_IDENTITY).unwrap();
    assert_eq!(old, default_divide());
    // and it is written in the new layout
    let text = old.to_toml();
    assert!(text.contains("[tissue]") && text.contains("[prerun.protocol]"));
    assert!(!text.contains("electrics"), "{text}");
    assert_eq!(Config::from_toml_str(&text).unwrap(), old);
}

#[test]
fn the_key_of_an_initial_condition_is_the_text_of_the_electrics_layout() {
    assert_eq!(default_divide().init_key(), INIT_KEY);
    // every key of the pre-run and the tissue is in it
    let mut other = default_divide();
    other.prerun.t_end = 500.0;
    assert_ne!(other.init_key(), INIT_KEY);
    let mut other = default_divide();
    other.tissue.conductivity = [1.0, 1.0];
    assert_ne!(other.init_key(), INIT_KEY);
}

#[test]
fn both_layouts_at_once_and_unknown_keys_of_electrics_are_refused() {
    for (text, needle) in [
        (
            "[electrics]\ndt = 0.01\n[tissue]\ndt = 0.02\n",
            "write [tissue] or [electrics], not both",
        ),
        (
            "[electrics]\nt_end = 10.0\n[prerun]\nprecision = \"f32\"\n",
            "write [prerun] or [electrics], not both",
        ),
        (
            "[electrics]\nmechanics_interval = 5\n",
            "unknown key `mechanics_interval` in [electrics]",
        ),
        ("electrics = 3\n", "electrics must be a table"),
    ] {
        let err = Config::from_toml_str(text).unwrap_err();
        assert!(err.contains(needle), "{text}: {err}");
        assert!(!err.contains('\n'), "{err}");
    }
    // the key moved before is still named
    let err = Config::from_toml_str("[electrics.model]\nk = 8.0\n").unwrap_err();
    assert!(err.contains("[ionic]"), "{err}");
}

#[test]
fn an_older_sweep_key_names_the_key_where_it_is_now() {
    let axis = |text: &str| text.parse::<SweepAxis>().unwrap();
    let config = Config::default();
    let old = axis("electrics.t_end=100:200:100");
    assert_eq!(old.key.path(), "prerun.t_end");
    assert_eq!(old.key.get(&config).unwrap(), 600.0);
    let mut changed = config.clone();
    old.key.set(&mut changed, 100.0).unwrap();
    assert_eq!(changed.prerun.t_end, 100.0);
    assert_eq!(axis("electrics.grid.h=1").key.path(), "tissue.grid.h");
    // the key keeps the name it was given (the header of sweep.csv)
    assert_eq!(old.key.name(), "electrics.t_end");
    let err = SweepPlan::over(config, vec![old, axis("prerun.t_end=300")]).unwrap_err();
    assert!(err.to_string().contains("swept twice"), "{err}");
}
