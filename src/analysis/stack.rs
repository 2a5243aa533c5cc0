//! The analysis of a whole stack of maps at once (`cardiomech analyze`): frame 0 the
//! reference, frame `k` at time `k dt`.

use crate::error::{ensure_positive, Error, Result};
use crate::grid::Grid;

use super::{AnalysisConfig, CmaxTrace};

/// Correlates every frame of `frames`, a C-ordered stack of shape `(count, ny, nx)`
/// (frame `k` at `frames[k nx ny..(k + 1) nx ny]`, node `(i, j)` of a frame at
/// `j nx + i`), with its first frame, frame `k` recorded at time `k dt`, on a grid of
/// spacing 1 (`Cmax` and the shifts in nodes do not depend on the spacing). The trace
/// holds one sample per frame, the reference's (`Cmax = 1`) included; its
/// [`CmaxTrace::summary`] is the `summary.json` of `cardiomech analyze`.
///
/// # Errors
/// [`Error::ShapeMismatch`] for an empty shape or `frames` of another length;
/// [`Error::InvalidParameter`] for `dt` not finite and positive or a uniform first
/// frame; [`Error::NonFinite`] for a NaN or infinity (the index into the frame); as
/// [`CmaxTrace::try_new`].
pub fn analyze_stack(
    frames: &[f64],
    (count, ny, nx): (usize, usize, usize),
    dt: f64,
    config: &AnalysisConfig,
) -> Result<CmaxTrace> {
    let dt = ensure_positive("dt", dt)?;
    let frame_len = nx.checked_mul(ny).filter(|&n| n > 0 && count > 0);
    let Some(frame_len) = frame_len.filter(|n| n.checked_mul(count) == Some(frames.len())) else {
        return Err(Error::ShapeMismatch {
            what: "frames",
            expected: "a non-empty stack of maps (T, ny, nx) holding T ny nx values".into(),
            found: format!("shape ({count}, {ny}, {nx}) with {} values", frames.len()),
        });
    };
    let grid = Grid::try_new(nx, ny, 1.0, [0.0, 0.0])?;
    let mut frames = frames.chunks_exact(frame_len);
    let reference = frames.next().expect("the stack has at least one frame");
    let mut trace = CmaxTrace::try_new(&grid, reference, config)?;
    trace.reserve(count);
    for (k, frame) in std::iter::once(reference).chain(frames).enumerate() {
        trace.record(k as f64 * dt, frame)?;
    }
    Ok(trace)
}
