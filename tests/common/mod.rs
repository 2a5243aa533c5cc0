//! Helpers shared by the integration tests that run whole studies on a small tissue.

use cardiomech::electrics::protocol::{BrokenWave, Protocol, Region, Segments};
use cardiomech::study::Config;
use cardiomech::Grid;

/// The default configuration on a 40 x 40 tissue (h = 2, mechanics 10 x 10) with the
/// broken-wave protocol scaled to it and a 60-unit pre-run: a spiral pair in a few
/// hundred milliseconds of stepping.
pub fn small_config() -> Config {
    let mut config = Config::default();
    config.tissue.grid = Grid::try_new(40, 40, 2.0, [-40.0, -40.0]).unwrap();
    config.prerun.t_end = 60.0;
    config.prerun.protocol = Protocol::BrokenWave(BrokenWave {
        segments: Segments {
            excited: Region {
                x: [-16.0, 16.0],
                y: [0.0, 4.0],
            },
            refractory: Region {
                x: [-16.0, 16.0],
                y: [-2.0, 1.0],
            },
            w_r: 1.0,
        },
        break_time: 30.0,
        keep_x: [-16.0, 16.0],
        keep_y_min: 2.0,
    });
    // the default probes [0, 0] and [50, 50], the second by its periodic image: probes
    // must lie inside the grid
    config.output.probes = vec![[0.0, 0.0], [-30.0, -30.0]];
    config
}

/// [`small_config`] on a 64 x 512 tissue (same spacing and protocol): at least
/// `MIN_BAND_CELLS` per band, 2 bands on two threads and 3 on three (one per thread), for
/// the tests that compare thread counts (check with [`band_layouts`]).
#[allow(dead_code)] // not every test crate that includes this module uses it
pub fn multi_band_config() -> Config {
    let mut config = small_config();
    config.tissue.grid = Grid::try_new(64, 512, 2.0, [-64.0, -512.0]).unwrap();
    config
}

/// The band layouts of the pre-run's stepper of `config` in pools of 2 and 3 threads
/// (the coupled electrics cut the grid the same way).
#[allow(dead_code)]
pub fn band_layouts(config: &Config) -> [(usize, usize); 2] {
    [2, 3].map(|threads| {
        in_pool(threads, || {
            config
                .tissue
                .paper_stepper_in::<f64>()
                .unwrap()
                .band_layout()
        })
    })
}

/// `f` in a rayon pool of `threads` threads.
#[allow(dead_code)]
pub fn in_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// A fresh, empty directory `name` of the test suite `suite` under Cargo's per-target
/// temporary directory (kept after the test, for inspection).
#[allow(dead_code)]
pub fn fresh_dir(suite: &str, name: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(suite)
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A deformation with `F = [F11, F12, F21, F22]` uniform on `grid` (given on the
/// electrical nodes themselves: a transfer of factor 1).
#[allow(dead_code)]
pub fn uniform_deformation(grid: Grid, f: [f64; 4]) -> cardiomech::transfer::Deformation {
    let mut transfer = cardiomech::transfer::Transfer::with_defaults(grid, 1).unwrap();
    let fields = f.map(|c| vec![c; grid.len()]);
    let mut out = cardiomech::transfer::Deformation::identity(grid);
    transfer
        .prolong_deformation_gradient(
            [&fields[0], &fields[1], &fields[2], &fields[3]],
            &cardiomech::conduction::FibreField::paper(),
            &mut out,
        )
        .unwrap();
    out
}
