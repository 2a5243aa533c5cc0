//! Set-up shared by the benchmarks (each bench target includes it with `mod common;`).

use cardiomech::electrics::{Prerun, Tissue, TissueState};
use cardiomech::Grid;

/// The paper's rigid tissue on its 200² grid, and the state of its spiral-initiation
/// pre-run at `t = 40` (a wave already broken, so the kernels see excited, recovering
/// and resting cells).
pub fn paper_tissue_at_40() -> (Tissue, TissueState) {
    let tissue = Tissue {
        grid: Grid::try_new(200, 200, 1.0, [-100.0, -100.0]).unwrap(),
        ..Tissue::default()
    };
    let prerun = Prerun {
        t_end: 40.0,
        ..Prerun::default()
    };
    let start = prerun.run_paper_in::<f64>(&tissue).unwrap();
    (tissue, start)
}
