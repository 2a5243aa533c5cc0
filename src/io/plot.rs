//! Line plots of time series and pictures of the deformed grid.

use std::path::Path;

use plotters::prelude::*;

use super::colormap::PALETTE;
use super::figure::{
    axes, below_title, color, render, text, AxesStyle, Chart, Drawn, Labels, MARGIN, TICK_FONT,
    X_LABEL_AREA, Y_LABEL_AREA,
};
use crate::error::{ensure_finite, ensure_non_negative, Error, Result};
use crate::grid::{check_finite, Grid};

/// One curve of a line plot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Series<'a> {
    /// Legend entry (no legend if every series has an empty label).
    pub label: &'a str,
    /// Abscissae.
    pub x: &'a [f64],
    /// Ordinates, one per abscissa.
    pub y: &'a [f64],
    /// Points `[x, y]` marked with a dot (e.g. the local maxima of `Cmax`).
    pub markers: &'a [[f64; 2]],
}

impl<'a> Series<'a> {
    /// The curve `y(x)` called `label`, without markers.
    pub fn new(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Self {
            label,
            x,
            y,
            markers: &[],
        }
    }

    /// The same curve with `markers`.
    pub fn with_markers(mut self, markers: &'a [[f64; 2]]) -> Self {
        self.markers = markers;
        self
    }

    fn check(&self) -> Result<()> {
        if self.x.len() != self.y.len() {
            return Err(Error::ShapeMismatch {
                what: "line plot series",
                expected: format!("{} ordinates (one per abscissa)", self.x.len()),
                found: format!("{} ordinates", self.y.len()),
            });
        }
        check_finite("line plot abscissae", self.x)?;
        check_finite("line plot ordinates", self.y)?;
        check_finite("line plot markers", self.markers.as_flattened())
    }

    fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.x
            .iter()
            .copied()
            .zip(self.y.iter().copied())
            .chain(self.markers.iter().map(|m| (m[0], m[1])))
    }
}

/// Appearance of a line plot.
#[derive(Clone, Debug, PartialEq)]
pub struct LinePlotStyle {
    /// Title and axis labels.
    pub labels: Labels,
    /// Vertical range; automatic (data range plus 5 %) if `None`.
    pub y_range: Option<(f64, f64)>,
    /// Width and height of the image, pixels.
    pub size: (u32, u32),
}

impl Default for LinePlotStyle {
    /// No title, axes `t` and empty, automatic range, 900 x 420 px.
    fn default() -> Self {
        Self {
            labels: Labels {
                title: None,
                x: "t".into(),
                y: String::new(),
            },
            y_range: None,
            size: (900, 420),
        }
    }
}

/// Writes a plot of `series` (colours from [`PALETTE`], in order) to the PNG file
/// `path`, with light grid lines and a legend in the upper right corner.
///
/// # Errors
/// [`Error::InvalidParameter`] if there is no data point or the fixed range is bad;
/// [`Error::ShapeMismatch`] if a series has more abscissae than ordinates or the
/// reverse; [`Error::NonFinite`] for a non-finite value; [`Error::Format`] or
/// [`Error::Io`] naming `path` if drawing or writing fails.
pub fn line_plot(path: impl AsRef<Path>, series: &[Series], style: &LinePlotStyle) -> Result<()> {
    for s in series {
        s.check()?;
    }
    let bounds = series
        .iter()
        .flat_map(Series::points)
        .fold(None, |b: Option<[f64; 4]>, (x, y)| {
            Some(b.map_or([x, x, y, y], |[x0, x1, y0, y1]| {
                [x0.min(x), x1.max(x), y0.min(y), y1.max(y)]
            }))
        })
        .ok_or(Error::InvalidParameter {
            name: "line plot points",
            value: 0.0,
            reason: "at least one data point is needed",
        })?;
    let (x0, x1) = widen(bounds[0], bounds[1], 0.0);
    let (y0, y1) = match style.y_range {
        Some((lo, hi)) => {
            ensure_finite("line plot y range", lo)?;
            ensure_finite("line plot y range", hi)?;
            if lo >= hi {
                return Err(Error::InvalidParameter {
                    name: "line plot y range",
                    value: hi,
                    reason: "the upper end must exceed the lower end",
                });
            }
            (lo, hi)
        }
        None => widen(bounds[2], bounds[3], 0.05),
    };
    let legend = series.iter().any(|s| !s.label.is_empty());
    render(path.as_ref(), style.size, |root| {
        let body = below_title(root, &style.labels)?;
        let mut chart = axes(
            root,
            &body,
            &style.labels,
            (x0, x1),
            (y0, y1),
            LINE_PLOT_AXES,
        )?;
        for (k, s) in series.iter().enumerate() {
            draw_series(&mut chart, s, color(PALETTE[k % PALETTE.len()]))?;
        }
        if legend {
            draw_legend(&mut chart)?;
        }
        Ok(())
    })
}

/// The axes of a line plot: light grid lines, about 10 x 8 ticks.
const LINE_PLOT_AXES: AxesStyle = AxesStyle {
    grid_lines: true,
    labels: (10, 8),
    margin_right: MARGIN + 6,
};

/// The axes of the deformed grid, which is itself a mesh: ticks only.
const GRID_AXES: AxesStyle = AxesStyle {
    grid_lines: false,
    labels: (11, 11),
    margin_right: MARGIN + 6,
};

/// `(lo, hi)` padded by `pad` of its span on each side; a point gets `±max(|lo|, 1)/2`.
fn widen(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    if hi > lo {
        let d = pad * (hi - lo);
        (lo - d, hi + d)
    } else {
        let d = 0.5 * lo.abs().max(1.0);
        (lo - d, hi + d)
    }
}

fn draw_series(chart: &mut Chart, s: &Series, rgb: RGBColor) -> Drawn {
    let line = chart.draw_series(LineSeries::new(
        s.x.iter().copied().zip(s.y.iter().copied()),
        rgb.stroke_width(2),
    ))?;
    if !s.label.is_empty() {
        line.label(s.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], rgb.stroke_width(2)));
    }
    chart.draw_series(
        s.markers
            .iter()
            .map(|m| Circle::new((m[0], m[1]), 5, rgb.filled())),
    )?;
    chart.draw_series(
        s.markers
            .iter()
            .map(|m| Circle::new((m[0], m[1]), 5, BLACK.stroke_width(1))),
    )?;
    Ok(())
}

/// Appearance of a deformed-grid picture.
#[derive(Clone, Debug, PartialEq)]
pub struct DeformedGridStyle {
    /// Title and axis labels.
    pub labels: Labels,
    /// Factor `A` applied to the displacement: nodes are drawn at `X + A u`.
    pub amplification: f64,
    /// Length in pixels of the longer side of the plotting area.
    pub size: u32,
}

impl Default for DeformedGridStyle {
    /// No title, axes `X`, `Y`, amplification 5 (as the paper's Fig. 1C), 600 px.
    fn default() -> Self {
        Self {
            labels: Labels::default(),
            amplification: 5.0,
            size: 600,
        }
    }
}

/// Draws the grid lines of `grid` at rest (light grey) and deformed (dark blue, nodes
/// at `X + A u`) to the PNG file `path`, with equal scales on both axes (the paper's
/// Fig. 1C).
///
/// `displacement` holds `(u_X, u_Y)` per node, interleaved: `u_X` of node `(i, j)` at
/// `2 (j nx + i)`, `u_Y` at `2 (j nx + i) + 1` (the layout of an NPY array of shape
/// `(ny, nx, 2)`). Each row and each column of nodes is drawn as a polyline; the
/// periodic edges that close a row or a column across the domain boundary are left
/// out, so the picture shows the `(nx - 1) x (ny - 1)` cells inside the domain.
///
/// # Errors
/// [`Error::ShapeMismatch`] if `displacement` does not hold two values per node;
/// [`Error::NonFinite`] for a non-finite displacement; [`Error::InvalidParameter`] for a
/// negative or non-finite amplification; [`Error::Format`] or [`Error::Io`] naming
/// `path` if drawing or writing fails.
pub fn deformed_grid(
    path: impl AsRef<Path>,
    grid: &Grid,
    displacement: &[f64],
    style: &DeformedGridStyle,
) -> Result<()> {
    if displacement.len() != 2 * grid.len() {
        return Err(Error::ShapeMismatch {
            what: "deformed grid displacement",
            expected: format!(
                "{} values ({} x {} x 2)",
                2 * grid.len(),
                grid.ny(),
                grid.nx()
            ),
            found: format!("{} values", displacement.len()),
        });
    }
    check_finite("deformed grid displacement", displacement)?;
    let a = ensure_non_negative("amplification", style.amplification)?;
    let node = |i: usize, j: usize, amp: f64| {
        let [x, y] = grid.coords(i, j);
        let k = 2 * grid.idx(i, j);
        (x + amp * displacement[k], y + amp * displacement[k + 1])
    };
    let frame = EqualAspect::around(
        (0..grid.len()).flat_map(|k| {
            let (i, j) = grid.ij(k);
            [node(i, j, 0.0), node(i, j, a)]
        }),
        0.5 * grid.h(),
        style.size,
    );
    let canvas = (
        Y_LABEL_AREA + frame.pixels.0 + MARGIN + 6,
        style.labels.title_height() + MARGIN + frame.pixels.1 + X_LABEL_AREA,
    );
    render(path.as_ref(), canvas, |root| {
        let body = below_title(root, &style.labels)?;
        let mut chart = axes(root, &body, &style.labels, frame.x, frame.y, GRID_AXES)?;
        for (amp, rgb, width, label) in [
            (0.0, RGBColor(190, 190, 190), 1, "relaxed".to_owned()),
            (a, RGBColor(20, 45, 110), 1, format!("deformed (u x {a})")),
        ] {
            let rows =
                (0..grid.ny()).map(|j| (0..grid.nx()).map(|i| node(i, j, amp)).collect::<Vec<_>>());
            let cols =
                (0..grid.nx()).map(|i| (0..grid.ny()).map(|j| node(i, j, amp)).collect::<Vec<_>>());
            let style = rgb.stroke_width(width);
            chart
                .draw_series(rows.chain(cols).map(|line| PathElement::new(line, style)))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], style));
        }
        draw_legend(&mut chart)
    })
}

/// The legend of every plot: upper right, on a translucent white box with a black border.
fn draw_legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>) -> Drawn {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(text(TICK_FONT))
        .draw()?;
    Ok(())
}

/// Axis ranges around a point cloud with the same scale on both axes.
struct EqualAspect {
    x: (f64, f64),
    y: (f64, f64),
    /// Plotting area in pixels.
    pixels: (u32, u32),
}

impl EqualAspect {
    /// The bounding box of `points` plus `pad` on every side, with the longer side
    /// `size` pixels long.
    fn around(points: impl Iterator<Item = (f64, f64)>, pad: f64, size: u32) -> Self {
        let [x0, x1, y0, y1] = points.fold(
            [
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ],
            |[x0, x1, y0, y1], (x, y)| [x0.min(x), x1.max(x), y0.min(y), y1.max(y)],
        );
        let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
        let scale = size.max(1) as f64 / (x1 - x0).max(y1 - y0);
        let (pw, ph) = (
            ((x1 - x0) * scale).round().max(1.0),
            ((y1 - y0) * scale).round().max(1.0),
        );
        // recentre so that the ranges have exactly the pixel aspect
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (hx, hy) = (0.5 * pw / scale, 0.5 * ph / scale);
        Self {
            x: (cx - hx, cx + hx),
            y: (cy - hy, cy + hy),
            pixels: (pw as u32, ph as u32),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::figure::tests::decode_png;

    #[test]
    fn line_plot_writes_png_and_checks_input() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cmax.png");
        let t: Vec<f64> = (0..600).map(|k| k as f64).collect();
        let c: Vec<f64> = t.iter().map(|t| 0.9 + 0.08 * (t / 20.0).cos()).collect();
        let peaks: Vec<[f64; 2]> = (0..10)
            .map(|k| [k as f64 * 20.0 * std::f64::consts::TAU, 0.98])
            .filter(|p| p[0] < 600.0)
            .collect();
        let style = LinePlotStyle {
            labels: Labels::new("Cmax", "t", "Cmax"),
            ..LinePlotStyle::default()
        };
        line_plot(
            &p,
            &[Series::new("Cmax", &t, &c).with_markers(&peaks)],
            &style,
        )
        .unwrap();
        let (w, h, _) = decode_png(&p);
        assert_eq!((w, h), (900, 420));
        assert!(line_plot(&p, &[Series::new("x", &t, &c[1..])], &style).is_err());
        assert!(line_plot(&p, &[], &style).is_err());
        let mut nan = c.clone();
        nan[3] = f64::NAN;
        assert!(matches!(
            line_plot(&p, &[Series::new("x", &t, &nan)], &style),
            Err(Error::NonFinite { .. })
        ));
        let flat = LinePlotStyle {
            y_range: Some((1.0, 1.0)),
            ..style
        };
        assert!(line_plot(&p, &[Series::new("x", &t, &c)], &flat).is_err());
    }

    #[test]
    fn equal_aspect_keeps_scales_equal() {
        let f = EqualAspect::around([(0.0, 0.0), (200.0, 100.0)].into_iter(), 0.0, 600);
        assert_eq!(f.pixels, (600, 300));
        let sx = f.pixels.0 as f64 / (f.x.1 - f.x.0);
        let sy = f.pixels.1 as f64 / (f.y.1 - f.y.0);
        assert!((sx - sy).abs() < 1e-12 * sx);
    }

    #[test]
    fn deformed_grid_checks_its_input() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("grid.png");
        let g = Grid::try_new(8, 6, 4.0, [-16.0, -12.0]).unwrap();
        let u: Vec<f64> = (0..2 * g.len())
            .map(|k| 0.3 * ((k as f64) * 0.7).sin())
            .collect();
        deformed_grid(&p, &g, &u, &DeformedGridStyle::default()).unwrap();
        let (w, h, _) = decode_png(&p);
        assert!(w > 600 && h > 400, "{w} x {h}");
        assert!(deformed_grid(&p, &g, &u[1..], &DeformedGridStyle::default()).is_err());
        let neg = DeformedGridStyle {
            amplification: -1.0,
            ..DeformedGridStyle::default()
        };
        assert!(deformed_grid(&p, &g, &u, &neg).is_err());
    }
}
