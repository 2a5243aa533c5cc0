//! Helpers shared by the integration tests that run whole studies on a small tissue.

use cardiomech::electrics::protocol::{BrokenWave, Protocol, Region, Segments};
use cardiomech::study::Config;
use cardiomech::Grid;

/// The default configuration on a 40 x 40 tissue (h = 2, mechanics 10 x 10) with the
/// broken-wave protocol scaled to it and a 60-unit pre-run: a spiral pair in a few
/// hundred milliseconds of stepping.
pub fn small_config() -> Config {
    let mut config = Config::default();
    config.electrics.grid = Grid::try_new(40, 40, 2.0, [-40.0, -40.0]).unwrap();
    config.electrics.t_end = 60.0;
    config.electrics.protocol = Protocol::BrokenWave(BrokenWave {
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
    config
}
