//! Heat maps (with optional contour lines) and categorical maps of values on a lattice.
//!
//! Conventions of every map: the value at sample `(x_i, y_j)` (flat index `j * nx + i`)
//! fills the cell of size `step_x x step_y` centred on it, so the axes span
//! [`Axis::cell_span`](super::lattice::Axis::cell_span); `y` increases upwards (row
//! `j = 0` is at the bottom, as in the paper's figures); cells are square in pixels;
//! ticks are in physical units (grid coordinates or parameter values). Non-finite
//! values are drawn in light grey ([`NO_DATA`]) and left out of automatic colour
//! ranges and of contours.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::colormap::{ColorRange, Colormap, Rgb, NO_DATA, PALETTE};
use super::contour::{contour_segments, Segment};
use super::figure::{
    axes, below_title, color, colorbar, nice_levels, render, text, tick_label, Area, AxesStyle,
    Chart, Drawn, Labels, COLORBAR_WIDTH, MARGIN, TICK_FONT, X_LABEL_AREA, Y_LABEL_AREA,
};
use super::lattice::Lattice;
use crate::error::{Error, Result};

/// Which contour lines a heat map draws.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Contours {
    /// None.
    #[default]
    None,
    /// About this many "nice" levels (multiples of 1, 2, 2.5 or 5 times a power of ten)
    /// inside the colour range.
    Count(usize),
    /// These levels.
    Levels(Vec<f64>),
}

impl Contours {
    fn levels(&self, (lo, hi): (f64, f64)) -> Result<Vec<f64>> {
        match self {
            Contours::None => Ok(Vec::new()),
            Contours::Count(n) => Ok(nice_levels(lo, hi, *n)),
            Contours::Levels(levels) => {
                for &l in levels {
                    crate::error::ensure_finite("contour level", l)?;
                }
                Ok(levels.clone())
            }
        }
    }
}

/// Appearance of a heat map.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMapStyle {
    /// Title and axis labels.
    pub labels: Labels,
    /// Label of the colour bar (the quantity and its unit).
    pub value_label: Option<String>,
    /// Colour map.
    pub colormap: Colormap,
    /// Ends of the colour scale.
    pub range: ColorRange,
    /// Contour lines (black, labelled with their level, and marked on the colour bar).
    pub contours: Contours,
    /// Target length in pixels of the longer side of the plotting area; each cell gets
    /// `max(1, round(size / max(nx, ny)))` pixels per side.
    pub size: u32,
    /// Line segments drawn over the map, each in its colour (e.g. tip trajectories).
    pub overlay: Vec<(Segment, Rgb)>,
}

impl Default for HeatMapStyle {
    /// No title, axes `X`, `Y`, viridis with an automatic range, no contours, 600 px.
    fn default() -> Self {
        Self {
            labels: Labels::default(),
            value_label: None,
            colormap: Colormap::Viridis,
            range: ColorRange::Auto,
            contours: Contours::None,
            size: 600,
            overlay: Vec::new(),
        }
    }
}

impl HeatMapStyle {
    /// The default style with the title `title`.
    pub fn titled(title: impl Into<String>) -> Self {
        Self {
            labels: Labels::titled(title),
            ..Self::default()
        }
    }

    /// The style for signed data: [`Colormap::RdBu`], [`ColorRange::Symmetric`].
    pub fn diverging(mut self) -> Self {
        self.colormap = Colormap::RdBu;
        self.range = ColorRange::Symmetric;
        self
    }
}

/// Writes the heat map of `values` on `lattice` to the PNG file `path`, with a colour
/// bar on the right.
///
/// # Errors
/// [`Error::ShapeMismatch`] if `values` does not have one entry per sample;
/// [`Error::InvalidParameter`] for a bad fixed range or contour level;
/// [`Error::Format`] or [`Error::Io`] naming `path` if drawing or writing fails.
pub fn heat_map(
    path: impl AsRef<Path>,
    lattice: &Lattice,
    values: &[f64],
    style: &HeatMapStyle,
) -> Result<()> {
    lattice.check_len("heat map values", values)?;
    let range = style.range.resolve(values)?;
    let levels = style.contours.levels(range)?;
    let lines = levels
        .iter()
        .map(|&level| Ok((level, contour_segments(lattice, values, level)?)))
        .collect::<Result<Vec<_>>>()?;
    let layout = MapLayout::new(lattice, style.size, &style.labels, COLORBAR_WIDTH);
    let fill = |k: usize| {
        let v = values[k];
        if v.is_finite() {
            style.colormap.rgb((v - range.0) / (range.1 - range.0))
        } else {
            NO_DATA
        }
    };
    render(path.as_ref(), layout.canvas, |root| {
        let (plot_panel, bar_panel) = layout.panels(root, &style.labels)?;
        let mut chart = map_chart(root, &plot_panel, lattice, &style.labels)?;
        draw_cells(&mut chart, lattice, fill)?;
        for (level, segments) in &lines {
            draw_segments(&mut chart, segments, BLACK.stroke_width(2))?;
            label_contour(
                root,
                &chart,
                lattice,
                segments,
                &tick_label(*level, range.1 - range.0),
            )?;
        }
        for (segment, color) in &style.overlay {
            let color = RGBColor(color[0], color[1], color[2]);
            draw_segments(
                &mut chart,
                std::slice::from_ref(segment),
                color.stroke_width(2),
            )?;
        }
        draw_frame(&mut chart, lattice)?;
        colorbar(
            &bar_panel,
            style.colormap,
            range,
            style.value_label.as_deref(),
            &levels,
        )
    })
}

/// One class of a categorical map.
#[derive(Clone, Debug, PartialEq)]
pub struct Category {
    /// Name shown in the legend.
    pub name: String,
    /// Fill colour.
    pub color: Rgb,
    /// Whether the boundary of this category's region is drawn (a thick line in a
    /// darker shade, through the midpoints between samples of this class and others).
    pub outline: bool,
}

impl Category {
    /// A category without outline.
    pub fn new(name: impl Into<String>, color: Rgb) -> Self {
        Self {
            name: name.into(),
            color,
            outline: false,
        }
    }

    /// The same category with its region's boundary drawn.
    pub fn outlined(mut self) -> Self {
        self.outline = true;
        self
    }

    fn outline_color(&self) -> Rgb {
        self.color.map(|c| (c as f64 * 0.45).round() as u8)
    }
}

/// The classes of the paper's Fig. 7, in the order `[stable, unstable, vanishing]`
/// (class indices 0, 1, 2): bluish green, orange, grey; the boundary of the stable
/// region and of the vanishing region are outlined.
pub fn stability_categories() -> Vec<Category> {
    vec![
        Category::new("stable", PALETTE[2]).outlined(),
        Category::new("unstable", PALETTE[1]),
        Category::new("vanishing", [0x99, 0x99, 0x99]).outlined(),
    ]
}

/// Appearance of a categorical map.
#[derive(Clone, Debug, PartialEq)]
pub struct CategoryMapStyle {
    /// Title and axis labels.
    pub labels: Labels,
    /// Target length in pixels of the longer side of the plotting area.
    pub size: u32,
}

impl Default for CategoryMapStyle {
    /// No title, axes `X`, `Y`, 600 px.
    fn default() -> Self {
        Self {
            labels: Labels::default(),
            size: 600,
        }
    }
}

/// Width of the legend panel of a categorical map.
const LEGEND_WIDTH: u32 = 210;

/// Writes the map of `classes` (index into `categories` per sample, layout
/// `j * nx + i`) on `lattice` to the PNG file `path`, with a legend on the right and
/// the boundaries of the outlined categories.
///
/// `classes` holds `usize` or `Option<usize>`: a sample without a class (`None`, e.g.
/// a sweep point not computed yet) is drawn in light grey ([`NO_DATA`], with a "no
/// data" legend entry) and left out of the boundaries.
///
/// # Errors
/// [`Error::ShapeMismatch`] if `classes` does not match the lattice;
/// [`Error::InvalidParameter`] if there are no categories or a class index is out of
/// range; [`Error::Format`] or [`Error::Io`] naming `path` if drawing or writing fails.
pub fn category_map<C: Copy + Into<Option<usize>>>(
    path: impl AsRef<Path>,
    lattice: &Lattice,
    classes: &[C],
    categories: &[Category],
    style: &CategoryMapStyle,
) -> Result<()> {
    let classes: Vec<Option<usize>> = classes.iter().map(|&c| c.into()).collect();
    check_classes(lattice, &classes, categories)?;
    let outlines: Vec<(Rgb, Vec<Segment>)> = categories
        .iter()
        .enumerate()
        .filter(|(_, c)| c.outline)
        .map(|(k, c)| {
            let indicator: Vec<f64> = classes
                .iter()
                .map(|&x| x.map_or(f64::NAN, |x| f64::from(u8::from(x == k))))
                .collect();
            Ok((
                c.outline_color(),
                contour_segments(lattice, &indicator, 0.5)?,
            ))
        })
        .collect::<Result<_>>()?;
    let no_data = classes.contains(&None);
    let layout = MapLayout::new(lattice, style.size, &style.labels, LEGEND_WIDTH);
    render(path.as_ref(), layout.canvas, |root| {
        let (plot_panel, legend_panel) = layout.panels(root, &style.labels)?;
        let mut chart = map_chart(root, &plot_panel, lattice, &style.labels)?;
        draw_cells(&mut chart, lattice, |k| {
            classes[k].map_or(NO_DATA, |c| categories[c].color)
        })?;
        for (rgb, segments) in &outlines {
            draw_segments(&mut chart, segments, color(*rgb).stroke_width(4))?;
        }
        draw_frame(&mut chart, lattice)?;
        draw_legend(&legend_panel, categories, no_data)
    })
}

fn check_classes(
    lattice: &Lattice,
    classes: &[Option<usize>],
    categories: &[Category],
) -> Result<()> {
    if classes.len() != lattice.len() {
        return Err(Error::ShapeMismatch {
            what: "category map classes",
            expected: format!(
                "{} values ({} x {})",
                lattice.len(),
                lattice.ny(),
                lattice.nx()
            ),
            found: format!("{} values", classes.len()),
        });
    }
    if let Some(bad) = classes.iter().flatten().find(|&&c| c >= categories.len()) {
        return Err(Error::InvalidParameter {
            name: "category index",
            value: *bad as f64,
            reason: "must be below the number of categories",
        });
    }
    Ok(())
}

/// Pixel layout of a map: square cells, axes band left and below, a side panel.
struct MapLayout {
    canvas: (u32, u32),
    plot_panel_width: u32,
}

impl MapLayout {
    fn new(lattice: &Lattice, size: u32, labels: &Labels, side_panel: u32) -> Self {
        let longest = lattice.nx().max(lattice.ny()) as f64;
        let cell = ((size as f64 / longest).round() as u32).max(1);
        let (pw, ph) = (cell * lattice.nx() as u32, cell * lattice.ny() as u32);
        let plot_panel_width = Y_LABEL_AREA + pw + MARGIN;
        Self {
            canvas: (
                plot_panel_width + side_panel,
                labels.title_height() + MARGIN + ph + X_LABEL_AREA,
            ),
            plot_panel_width,
        }
    }

    /// The plot panel and the side panel, below the title.
    fn panels<'a>(&self, root: &Area<'a>, labels: &Labels) -> Drawn<(Area<'a>, Area<'a>)> {
        let body = below_title(root, labels)?;
        Ok(body.split_horizontally(self.plot_panel_width))
    }
}

/// A chart over the cells of `lattice` with axes and tick labels.
fn map_chart<'a, 'b>(
    root: &Area<'b>,
    panel: &'a Area<'b>,
    lattice: &Lattice,
    labels: &Labels,
) -> Drawn<Chart<'a, 'b>> {
    let style = AxesStyle {
        grid_lines: false,
        labels: (8, 8),
        margin_right: MARGIN,
    };
    axes(
        root,
        panel,
        labels,
        lattice.x.cell_span(),
        lattice.y.cell_span(),
        style,
    )
}

/// Fills the cell of every sample `k` with `fill(k)`.
fn draw_cells(chart: &mut Chart, lattice: &Lattice, fill: impl Fn(usize) -> Rgb) -> Drawn {
    let (hx, hy) = (0.5 * lattice.x.step(), 0.5 * lattice.y.step());
    let nx = lattice.nx();
    chart.draw_series((0..lattice.len()).map(|k| {
        let [x, y] = lattice.point(k % nx, k / nx);
        Rectangle::new(
            [(x - hx, y + hy), (x + hx, y - hy)],
            color(fill(k)).filled(),
        )
    }))?;
    Ok(())
}

fn draw_segments(chart: &mut Chart, segments: &[Segment], style: ShapeStyle) -> Drawn {
    chart.draw_series(
        segments
            .iter()
            .map(|[a, b]| PathElement::new(vec![(a[0], a[1]), (b[0], b[1])], style)),
    )?;
    Ok(())
}

fn draw_frame(chart: &mut Chart, lattice: &Lattice) -> Drawn {
    let (x0, x1) = lattice.x.cell_span();
    let (y0, y1) = lattice.y.cell_span();
    chart.draw_series(std::iter::once(Rectangle::new(
        [(x0, y0), (x1, y1)],
        BLACK.stroke_width(1),
    )))?;
    Ok(())
}

/// Writes `label` on a white box at the midpoint of the segment farthest from the
/// lattice border (so labels of different levels rarely overlap the frame).
fn label_contour(
    root: &Area,
    chart: &Chart,
    lattice: &Lattice,
    segments: &[Segment],
    label: &str,
) -> Drawn {
    let (x0, x1) = lattice.x.cell_span();
    let (y0, y1) = lattice.y.cell_span();
    let inset = |[x, y]: [f64; 2]| {
        ((x - x0) / (x1 - x0))
            .min((x1 - x) / (x1 - x0))
            .min((y - y0) / (y1 - y0))
            .min((y1 - y) / (y1 - y0))
    };
    let midpoint = |[a, b]: &Segment| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
    let Some(best) = segments
        .iter()
        .map(midpoint)
        .max_by(|p, q| inset(*p).total_cmp(&inset(*q)))
    else {
        return Ok(());
    };
    let (px, py) = chart.backend_coord(&(best[0], best[1]));
    let style = text(TICK_FONT).pos(Pos::new(HPos::Center, VPos::Center));
    let (w, h) = root.estimate_text_size(label, &style)?;
    let (hw, hh) = (w as i32 / 2 + 3, h as i32 / 2 + 2);
    root.draw(&Rectangle::new(
        [(px - hw, py - hh), (px + hw, py + hh)],
        WHITE.mix(0.85).filled(),
    ))?;
    root.draw_text(label, &style, (px, py))
}

/// Colour swatches with names (and "no data" if `no_data`), then the outline samples,
/// top to bottom.
fn draw_legend(panel: &Area, categories: &[Category], no_data: bool) -> Drawn {
    let style = text(TICK_FONT + 1.0).pos(Pos::new(HPos::Left, VPos::Center));
    let x = 16;
    let mut y = MARGIN as i32 + 14;
    let swatches = categories
        .iter()
        .map(|c| (c.name.as_str(), c.color))
        .chain(no_data.then_some(("no data", NO_DATA)));
    for (name, rgb) in swatches {
        panel.draw(&Rectangle::new(
            [(x, y - 9), (x + 18, y + 9)],
            color(rgb).filled(),
        ))?;
        panel.draw(&Rectangle::new(
            [(x, y - 9), (x + 18, y + 9)],
            BLACK.stroke_width(1),
        ))?;
        panel.draw_text(name, &style, (x + 28, y))?;
        y += 30;
    }
    for c in categories.iter().filter(|c| c.outline) {
        let line = color(c.outline_color()).stroke_width(4);
        panel.draw(&PathElement::new(vec![(x - 2, y), (x + 20, y)], line))?;
        panel.draw_text(&format!("{} boundary", c.name), &style, (x + 28, y))?;
        y += 30;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use crate::io::figure::tests::decode_png;
    use crate::io::lattice::Axis;

    #[test]
    fn field_map_has_the_layout_size_and_puts_row_zero_at_the_bottom() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.png");
        let grid = Grid::try_new(20, 10, 1.0, [0.0, 0.0]).unwrap();
        // low values in the bottom half (small j), high in the top half
        let f = grid.sample(|_, y| if y < 5.0 { 0.0 } else { 1.0 });
        let style = HeatMapStyle {
            size: 200,
            ..HeatMapStyle::titled("halves")
        };
        heat_map(&p, &Lattice::of_grid(&grid), &f, &style).unwrap();
        let (w, h, rgb) = decode_png(&p);
        let cell = 10; // round(200 / 20)
        assert_eq!(w, Y_LABEL_AREA + 20 * cell + MARGIN + COLORBAR_WIDTH);
        assert_eq!(
            h,
            super::super::figure::TITLE_HEIGHT + MARGIN + 10 * cell + X_LABEL_AREA
        );
        let pixel = |x: u32, y: u32| {
            let k = 3 * (y * w + x) as usize;
            [rgb[k], rgb[k + 1], rgb[k + 2]]
        };
        let top = super::super::figure::TITLE_HEIGHT + MARGIN;
        let x = Y_LABEL_AREA + 10 * cell;
        assert_eq!(
            pixel(x, top + 2 * cell),
            Colormap::Viridis.rgb(1.0),
            "top is high"
        );
        assert_eq!(
            pixel(x, top + 8 * cell),
            Colormap::Viridis.rgb(0.0),
            "bottom is low"
        );
    }

    #[test]
    fn parameter_map_with_contours_and_missing_points() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.png");
        let l = Lattice::new(
            Axis::inclusive(0.05, 0.45, 0.05).unwrap(),
            Axis::inclusive(0.0, 0.5, 0.05).unwrap(),
        );
        let mut f: Vec<f64> = (0..l.len())
            .map(|k| {
                let [b, g] = l.point(k % 9, k / 9);
                b * b + g
            })
            .collect();
        f[7] = f64::NAN;
        let style = HeatMapStyle {
            contours: Contours::Count(5),
            value_label: Some("trend".into()),
            labels: Labels::new("trend of the peaks", "beta", "Gs"),
            ..HeatMapStyle::default()
        };
        heat_map(&p, &l, &f, &style).unwrap();
        let (w, h, _) = decode_png(&p);
        assert!(w > 9 * 50 && h > 11 * 50);
        assert!(heat_map(&p, &l, &f[1..], &style).is_err());
        let bad = HeatMapStyle {
            contours: Contours::Levels(vec![f64::INFINITY]),
            ..style
        };
        assert!(heat_map(&p, &l, &f, &bad).is_err());
    }

    #[test]
    fn category_map_validates_classes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.png");
        let a = Axis::try_new(0.0, 1.0, 4).unwrap();
        let l = Lattice::new(a, a);
        let classes: Vec<usize> = (0..16).map(|k| (k % 4 + k / 4) / 3).collect();
        let cats = stability_categories();
        category_map(&p, &l, &classes, &cats, &CategoryMapStyle::default()).unwrap();
        let (w, _, _) = decode_png(&p);
        assert_eq!(w, Y_LABEL_AREA + 4 * 150 + MARGIN + LEGEND_WIDTH);
        let mut bad = classes.clone();
        bad[3] = 3;
        assert!(matches!(
            category_map(&p, &l, &bad, &cats, &CategoryMapStyle::default()),
            Err(Error::InvalidParameter { .. })
        ));
        assert!(category_map(&p, &l, &classes[1..], &cats, &CategoryMapStyle::default()).is_err());
    }

    #[test]
    fn category_map_draws_samples_without_class_as_no_data() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.png");
        let a = Axis::try_new(0.0, 1.0, 4).unwrap();
        let l = Lattice::new(a, a);
        let mut classes: Vec<Option<usize>> = (0..16).map(|k| Some(k % 2)).collect();
        classes[2 * 4 + 1] = None; // (i, j) = (1, 2)
        let style = CategoryMapStyle {
            labels: Labels::titled("gaps"),
            ..CategoryMapStyle::default()
        };
        let cats = stability_categories();
        category_map(&p, &l, &classes, &cats, &style).unwrap();
        let (w, _, rgb) = decode_png(&p);
        let pixel = |x: u32, y: u32| {
            let k = 3 * (y * w + x) as usize;
            [rgb[k], rgb[k + 1], rgb[k + 2]]
        };
        let top = super::super::figure::TITLE_HEIGHT + MARGIN;
        let cell = 150;
        // row j = 2 is the second from the top; sample the cell away from its outlines
        let (x, y) = (Y_LABEL_AREA + cell + cell / 2, top + cell + cell / 2);
        assert_eq!(pixel(x, y), NO_DATA);
        assert_eq!(pixel(x + cell, y), cats[0].color, "(2, 2) is class 0");
        classes[0] = Some(3);
        assert!(category_map(&p, &l, &classes, &cats, &style).is_err());
    }
}
