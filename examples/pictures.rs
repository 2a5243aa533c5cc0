//! Renders every kind of picture and file of `cardiomech::io` from synthetic data into
//! `out/pictures/` (or the directory given as the first argument), to look at them:
//!
//! ```text
//! cargo run --example pictures [DIR]
//! ```
//!
//! - `spiral_v.png`, `spiral_w.png`: heat maps of a synthetic spiral pair (viridis);
//! - `displacement_x.png`: a signed field (diverging map, symmetric range);
//! - `deformed_grid.png`: a 50 x 50 mechanics grid, displacement x5 (as Fig. 1C);
//! - `cmax.png`: a Cmax-like series with its peaks marked; `probes.png`: two series;
//! - `trend.png`: a 9 x 11 (beta, Gs) map with contours; `classification.png`;
//! - `frame.vts` + `run.pvd`: the spiral on the deformed grid for ParaView.

use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

use cardiomech::io::{
    category_map, deformed_grid, heat_map, line_plot, stability_categories, write_pvd, Axis,
    CategoryMapStyle, Contours, DeformedGridStyle, HeatMapStyle, Labels, Lattice, LinePlotStyle,
    Series, VtkFrame,
};
use cardiomech::{Grid, Result};

fn main() -> Result<()> {
    let dir = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("out/pictures"), PathBuf::from);
    std::fs::create_dir_all(&dir).map_err(|e| cardiomech::Error::io(&dir, e))?;
    let electrical = Grid::paper_electrical();
    let mechanics = electrical.coarsen(4)?;
    let (v, w) = spiral_pair(&electrical);
    maps(&dir, &electrical, &v, &w)?;
    let u = displacement(&mechanics);
    deformed_grid(
        dir.join("deformed_grid.png"),
        &mechanics,
        &u,
        &DeformedGridStyle {
            labels: Labels::titled("deformed grid over the relaxed one (u x 5)"),
            ..DeformedGridStyle::default()
        },
    )?;
    series(&dir)?;
    parameter_maps(&dir)?;
    let v_mech: Vec<f64> = (0..mechanics.len())
        .map(|k| {
            let (i, j) = mechanics.ij(k);
            v[electrical.idx(4 * i, 4 * j)]
        })
        .collect();
    VtkFrame::new(&mechanics)
        .displaced(&u)
        .at_time(600.0)
        .scalar("v", &v_mech)
        .vector("u", &u)
        .write(dir.join("frame.vts"))?;
    write_pvd(dir.join("run.pvd"), &[(600.0, Path::new("frame.vts"))])?;
    println!("pictures written to {}", dir.display());
    Ok(())
}

/// A counter-rotating spiral pair on the torus: phase = angle about each core plus
/// a radial term, `v` a narrow pulse of the phase, `w` the same pulse delayed.
fn spiral_pair(grid: &Grid) -> (Vec<f64>, Vec<f64>) {
    let wavelength = 60.0;
    let phase = |x: f64, y: f64| {
        let a = (y - 0.0).atan2(x + 40.0) - (x + 40.0).hypot(y) * TAU / wavelength;
        let b = -(y - 0.0).atan2(x - 40.0) - (x - 40.0).hypot(y) * TAU / wavelength;
        a + b
    };
    let pulse = |p: f64| 0.5 * (1.0 + p.cos()).powi(3) / 4.0;
    let v = grid.sample(|x, y| pulse(phase(x, y)));
    let w = grid.sample(|x, y| 2.2 * pulse(phase(x, y) - 1.2));
    (v, w)
}

fn maps(dir: &Path, grid: &Grid, v: &[f64], w: &[f64]) -> Result<()> {
    let lattice = Lattice::of_grid(grid);
    let style = |title: &str, value: &str| HeatMapStyle {
        value_label: Some(value.into()),
        ..HeatMapStyle::titled(title)
    };
    heat_map(
        dir.join("spiral_v.png"),
        &lattice,
        v,
        &style("v at t = 600", "v"),
    )?;
    heat_map(
        dir.join("spiral_w.png"),
        &lattice,
        w,
        &style("w at t = 600", "w"),
    )?;
    let signed = grid.sample(|x, y| (TAU * x / 200.0).sin() * (TAU * y / 100.0).cos() * 0.3);
    heat_map(
        dir.join("displacement_x.png"),
        &lattice,
        &signed,
        &style("u_X (signed)", "u_X").diverging(),
    )
}

/// A smooth periodic displacement, about 0.8 length units at most.
fn displacement(grid: &Grid) -> Vec<f64> {
    let [lx, ly] = grid.extent();
    (0..grid.len())
        .flat_map(|k| {
            let (i, j) = grid.ij(k);
            let [x, y] = grid.coords(i, j);
            let (sx, sy) = ((TAU * x / lx).sin(), (TAU * y / ly).sin());
            [
                0.8 * sx * (TAU * y / ly).cos(),
                -0.5 * sy * (TAU * x / lx).cos(),
            ]
        })
        .collect()
}

fn series(dir: &Path) -> Result<()> {
    let t: Vec<f64> = (0..=600).map(f64::from).collect();
    let cmax: Vec<f64> = t
        .iter()
        .map(|t| 0.8 + 0.18 * (0.5 + 0.5 * (TAU * t / 42.0).cos()).powi(2) * (-t / 1500.0).exp())
        .collect();
    let peaks: Vec<[f64; 2]> = (1..t.len() - 1)
        .filter(|&k| cmax[k] > cmax[k - 1] && cmax[k] >= cmax[k + 1])
        .map(|k| [t[k], cmax[k]])
        .collect();
    line_plot(
        dir.join("cmax.png"),
        &[Series::new("Cmax", &t, &cmax).with_markers(&peaks)],
        &LinePlotStyle {
            labels: Labels::new("correlation with the initial map", "t", "Cmax"),
            ..LinePlotStyle::default()
        },
    )?;
    let probe_v: Vec<f64> = t
        .iter()
        .map(|t| (0.5 + 0.5 * (TAU * t / 42.0).cos()).powi(8))
        .collect();
    let probe_w: Vec<f64> = t
        .iter()
        .map(|t| 1.8 * (0.5 + 0.5 * (TAU * (t - 8.0) / 42.0).cos()).powi(4))
        .collect();
    line_plot(
        dir.join("probes.png"),
        &[
            Series::new("v", &t, &probe_v),
            Series::new("w", &t, &probe_w),
        ],
        &LinePlotStyle {
            labels: Labels::new("probe at (0, 0)", "t", ""),
            ..LinePlotStyle::default()
        },
    )
}

fn parameter_maps(dir: &Path) -> Result<()> {
    let lattice = Lattice::new(
        Axis::inclusive(0.05, 0.45, 0.05)?,
        Axis::inclusive(0.0, 0.5, 0.05)?,
    );
    let point = |k: usize| lattice.point(k % lattice.nx(), k / lattice.nx());
    let trend: Vec<f64> = (0..lattice.len())
        .map(|k| {
            let [b, g] = point(k);
            -0.002 * (b * b * 40.0 + g * 3.0 + b * g * 10.0)
        })
        .collect();
    heat_map(
        dir.join("trend.png"),
        &lattice,
        &trend,
        &HeatMapStyle {
            labels: Labels::new("trend of the Cmax peaks", "beta", "Gs"),
            value_label: Some("slope".into()),
            contours: Contours::Count(5),
            ..HeatMapStyle::default()
        },
    )?;
    let classes: Vec<usize> = (0..lattice.len())
        .map(|k| {
            let [b, g] = point(k);
            if b + 0.8 * g < 0.33 {
                0
            } else if g > 0.38 && b > 0.15 {
                2
            } else {
                1
            }
        })
        .collect();
    category_map(
        dir.join("classification.png"),
        &lattice,
        &classes,
        &stability_categories(),
        &CategoryMapStyle {
            labels: Labels::new("classification", "beta", "Gs"),
            ..CategoryMapStyle::default()
        },
    )
}
