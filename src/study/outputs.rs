//! The files of a coupled case and of the pre-run: pictures, the `Cmax` plot, probes,
//! VTK, JSON summaries, checkpoints of states.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::analysis::CmaxTrace;
use crate::coupled::{state_arrays, CoupledState};
use crate::electrics::tissue::TissueState;
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::io::{self, Checkpoint, HeatMapStyle, Lattice, Metadata};
use crate::ionic::IonicModel;
use crate::real::Real;

use super::measurements::FineDisplacement;
use super::Simulation;

/// Writes a coupled or electrical state as a checkpoint (arrays `v`, `states` and, for
/// a coupled state, `displacement`).
///
/// # Errors
/// I/O errors.
pub fn write_checkpoint(
    path: &Path,
    meta: Metadata,
    tissue: &TissueState,
    displacement: Option<&[f64]>,
) -> Result<()> {
    let mut chk = state_arrays::tissue(Checkpoint::new(meta), tissue);
    if let Some(u) = displacement {
        chk = chk.with_array(state_arrays::DISPLACEMENT, u.to_vec());
    }
    chk.write(path)
}

/// Reads a coupled state written by [`write_checkpoint`] or
/// [`CoupledState::to_checkpoint`] (e.g. the periodic `checkpoint.chk` of a run), for
/// a model `model` (in any precision `T`) on `grid`.
///
/// # Errors
/// [`Error::Format`] for a bad file, missing arrays or another grid,
/// [`Error::ShapeMismatch`] if it does not fit `model`.
pub fn read_coupled_state<T: Real, M: IonicModel<T> + ?Sized>(
    path: &Path,
    grid: &Grid,
    mechanics_grid: &Grid,
    model: &M,
) -> Result<CoupledState> {
    CoupledState::from_checkpoint(&Checkpoint::read(path)?, grid, mechanics_grid, model)
}

/// Writes the pictures of a finished case into `out` (see [`Simulation::write_pictures`]).
pub(super) fn write_pictures(simulation: &Simulation, out: &Path) -> Result<()> {
    let settings = simulation.settings();
    let (grid, state) = (&simulation.grid, &simulation.state);
    let (recorder, analysis) = (&simulation.recorder, &simulation.summary.analysis);
    let tissue = &state.tissue;
    let w = tissue.state_field(0);
    field_png(
        &out.join("v_end.png"),
        grid,
        tissue.v(),
        &format!("v at t = {:.0}", tissue.t()),
    )?;
    field_png(
        &out.join("w_end.png"),
        grid,
        &w,
        &format!("w at t = {:.0}", tissue.t()),
    )?;
    // the frames at the first, middle and last confirmed Cmax peaks (Figs. 2-6 B-D)
    let peaks: Vec<_> = analysis.indicators.peaks.iter().map(|p| p.0).collect();
    let chosen = pick_three(&peaks);
    for (k, t) in chosen.iter().enumerate() {
        if let Some((tc, c, frame)) = recorder
            .peak_frames()
            .find(|(tc, _, _)| (tc - t).abs() < 1e-9)
        {
            field_png(
                &out.join(format!("v_peak_{}.png", k + 1)),
                grid,
                frame,
                &format!("v at Cmax peak t = {tc:.0} (Cmax = {c:.3})"),
            )?;
        }
    }
    let title = format!(
        "Cmax(t), beta = {}, Gs = {}: {}",
        settings.beta,
        settings.gs,
        analysis.indicators.classification.label()
    );
    plot_cmax(&out.join("cmax.png"), recorder.trace(), analysis, &title)?;
    io::deformed_grid(
        out.join("deformed_grid.png"),
        &simulation.mechanics_grid,
        &state.displacement,
        &io::DeformedGridStyle {
            labels: io::Labels::titled(format!(
                "deformed (x{}) over relaxed, t = {:.0}",
                settings.output.amplify,
                tissue.t()
            )),
            amplification: settings.output.amplify,
            ..Default::default()
        },
    )?;
    let deformation = &simulation.deformation;
    let mut u_fine = vec![0.0; 2 * grid.len()];
    FineDisplacement::new(grid, &simulation.mechanics_grid)?
        .prolong(&state.displacement, &mut u_fine)?;
    io::VtkFrame::new(grid)
        .displaced(&u_fine)
        .at_time(tissue.t())
        .scalar("v", tissue.v())
        .scalar("w", &w)
        .scalar("J", deformation.jacobian())
        .scalar("Ic", deformation.fibre_invariant())
        .vector("u", &u_fine)
        .write(out.join("fields_end.vts"))
}

/// Draws `Cmax(t)` of `trace` with its peaks (`analysis`) marked, titled `title`, into
/// the PNG `path` (the `cmax.png` of `run` and `analyze`; Figs. 2–6 A).
///
/// # Errors
/// Drawing or I/O errors.
pub fn plot_cmax(
    path: &Path,
    trace: &CmaxTrace,
    analysis: &crate::analysis::AnalysisSummary,
    title: &str,
) -> Result<()> {
    let samples = trace.samples();
    let t: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let c: Vec<f64> = samples.iter().map(|s| s.peak.cmax).collect();
    let markers: Vec<[f64; 2]> = analysis
        .indicators
        .peaks
        .iter()
        .map(|p| [p.0, p.1])
        .collect();
    io::line_plot(
        path,
        &[io::Series::new("Cmax", &t, &c).with_markers(&markers)],
        &io::LinePlotStyle {
            labels: io::Labels::new(title, "t", "Cmax"),
            ..Default::default()
        },
    )
}

pub(super) fn pick_three(peaks: &[f64]) -> Vec<f64> {
    match peaks.len() {
        0 => vec![],
        n if n <= 3 => peaks.to_vec(),
        n => vec![peaks[0], peaks[n / 2], peaks[n - 1]],
    }
}

pub(super) fn write_probes(path: &Path, probes: &[[f64; 2]], rows: &[Vec<f64>]) -> Result<()> {
    let mut text = String::from("t");
    for k in 0..probes.len() {
        text.push_str(&format!(",v{k},w{k}"));
    }
    text.push('\n');
    for row in rows {
        let line: Vec<String> = row.iter().map(|x| format!("{x}")).collect();
        text.push_str(&line.join(","));
        text.push('\n');
    }
    io::write_atomic(path, text.as_bytes())
}

/// Flat index of the node nearest to `p` (periodic).
pub fn nearest_node(grid: &Grid, p: [f64; 2]) -> usize {
    let [x0, y0] = grid.origin();
    let i = ((p[0] - x0) / grid.h()).round() as isize;
    let j = ((p[1] - y0) / grid.h()).round() as isize;
    grid.wrap(i, j)
}

pub(super) fn field_png(path: &Path, grid: &Grid, values: &[f64], title: &str) -> Result<()> {
    io::heat_map(
        path,
        &Lattice::of_grid(grid),
        values,
        &HeatMapStyle::titled(title),
    )
}

pub(super) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_vec_pretty(value).map_err(|e| Error::Config(e.to_string()))?;
    text.write_all(b"\n").map_err(|e| Error::io(path, e))?;
    io::write_atomic(path, &text)
}

pub(super) fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))
}
