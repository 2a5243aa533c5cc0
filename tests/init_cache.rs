//! Failure class 8 of the hardening issue: a cached initial condition of another
//! configuration is never silently recomputed over; each configuration keeps its own
//! cache (`load_or_run_init`).

mod common;

use std::path::Path;

use cardiomech::ionic::Kernel;
use cardiomech::study::{self, Config, INIT_STATE, OTHER_CONFIGURATIONS};

fn bytes(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap()
}

/// Every `state.chk` under `dir`, sorted.
fn caches(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().unwrap() == INIT_STATE {
                found.push(p.strip_prefix(dir).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    found.sort();
    found
}

#[test]
fn each_configuration_keeps_its_own_cache_and_none_is_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    let a = common::small_config();
    let b = Config {
        prerun: cardiomech::electrics::Prerun {
            t_end: 50.0,
            ..a.prerun
        },
        ..a.clone()
    };
    let other_kernel = match Kernel::Auto.resolve() {
        Kernel::Divide => Kernel::DivisionFree,
        _ => Kernel::Divide,
    };
    let c = Config {
        tissue: cardiomech::electrics::Tissue {
            kernel: other_kernel,
            ..a.tissue
        },
        ..a.clone()
    };
    let state_a = study::load_or_run_init(&a, dir).unwrap();
    assert_eq!(caches(dir), [INIT_STATE]);
    let a_bytes = bytes(&dir.join(INIT_STATE));
    let mut seen = vec![INIT_STATE.to_string()];
    for (k, config) in [&b, &c].into_iter().enumerate() {
        let state = study::load_or_run_init(config, dir).unwrap();
        assert_ne!(
            state, state_a,
            "configuration {k} has its own initial condition"
        );
        assert_eq!(
            bytes(&dir.join(INIT_STATE)),
            a_bytes,
            "the first cache is kept"
        );
        let now = caches(dir);
        assert_eq!(now.len(), seen.len() + 1, "{now:?}");
        let new: Vec<_> = now.iter().filter(|p| !seen.contains(p)).collect();
        assert!(new[0].starts_with(OTHER_CONFIGURATIONS), "{new:?}");
        let new_bytes = bytes(&dir.join(new[0]));
        // asked again, the same cache is read, not recomputed
        assert_eq!(study::load_or_run_init(config, dir).unwrap(), state);
        assert_eq!(bytes(&dir.join(new[0])), new_bytes);
        assert_eq!(caches(dir).len(), now.len());
        seen = now;
    }
    assert_eq!(study::load_or_run_init(&a, dir).unwrap(), state_a);
    assert_eq!(caches(dir).len(), 3);
}
