//! Shared plumbing of the PNG figures: the embedded font, rendering into memory and
//! writing the PNG atomically, layout constants, tick labels, the colour bar.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};

use super::colormap::{Colormap, Rgb};
use crate::error::{Error, Result};

/// DejaVu Sans, embedded so figures need no system fonts (licence in
/// `assets/LICENSE-DejaVu.txt`).
const FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
/// The family the font is registered under.
const FAMILY: &str = "sans-serif";

/// Margin around a plotting area, pixels.
pub(crate) const MARGIN: u32 = 14;
/// Height of the band under a plot holding the x tick labels and the x label.
pub(crate) const X_LABEL_AREA: u32 = 52;
/// Width of the band left of a plot holding the y tick labels and the y label.
pub(crate) const Y_LABEL_AREA: u32 = 76;
/// Height of the title band.
pub(crate) const TITLE_HEIGHT: u32 = 34;
/// Width of the colour bar panel.
pub(crate) const COLORBAR_WIDTH: u32 = 118;
/// Font sizes (pixels): tick labels, axis labels, title.
pub(crate) const TICK_FONT: f64 = 15.0;
pub(crate) const LABEL_FONT: f64 = 17.0;
pub(crate) const TITLE_FONT: f64 = 20.0;
/// Downward shift that centres tick labels on their ticks: plotters' ab_glyph layout
/// box puts text about 0.2 em too high.
pub(crate) const TEXT_DROP: i32 = 3;
/// Largest side of a figure, pixels (protects against absurd sizes).
const MAX_SIDE: u32 = 16_384;

/// The drawing area of a figure.
pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// What drawing on an [`Area`] can fail with.
pub(crate) type DrawError =
    DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;
/// A chart with `f64` axes on an [`Area`].
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
/// Result of a drawing step.
pub(crate) type Drawn<T = ()> = std::result::Result<T, DrawError>;

/// Titles and axis labels of a figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Labels {
    /// Title drawn above the plot (none if `None`).
    pub title: Option<String>,
    /// Label of the horizontal axis.
    pub x: String,
    /// Label of the vertical axis.
    pub y: String,
}

impl Default for Labels {
    /// No title, axes `X` and `Y` (material coordinates).
    fn default() -> Self {
        Self {
            title: None,
            x: "X".into(),
            y: "Y".into(),
        }
    }
}

impl Labels {
    /// Title `title` and axis labels `x`, `y`.
    pub fn new(title: impl Into<String>, x: impl Into<String>, y: impl Into<String>) -> Self {
        Self {
            title: Some(title.into()),
            x: x.into(),
            y: y.into(),
        }
    }

    /// The default axes `X`, `Y` with the title `title`.
    pub fn titled(title: impl Into<String>) -> Self {
        Self {
            title: Some(title.into()),
            ..Self::default()
        }
    }

    /// Height of the title band (zero without a title).
    pub(crate) fn title_height(&self) -> u32 {
        if self.title.is_some() {
            TITLE_HEIGHT
        } else {
            0
        }
    }
}

/// Black text of `size` pixels in the embedded font.
pub(crate) fn text(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK)
}

/// A plotters colour.
pub(crate) fn color(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Draws a figure of `width x height` pixels with `draw` and writes it to `path` as a
/// PNG (RGB, 8 bits), atomically.
///
/// # Errors
/// [`Error::InvalidParameter`] for a size of zero or above the limit;
/// [`Error::Format`] naming `path` if drawing fails; [`Error::Io`] if writing fails.
pub(crate) fn render(
    path: &Path,
    (width, height): (u32, u32),
    draw: impl FnOnce(&Area) -> Drawn,
) -> Result<()> {
    for side in [width, height] {
        if side == 0 || side > MAX_SIDE {
            return Err(Error::InvalidParameter {
                name: "figure size",
                value: side as f64,
                reason: "each side must be between 1 and 16384 pixels",
            });
        }
    }
    register_embedded_font().map_err(|reason| Error::format(path, reason))?;
    let mut rgb = vec![255u8; 3 * width as usize * height as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        draw(&root)
            .and_then(|()| root.present())
            .map_err(|e| Error::format(path, format!("cannot draw the figure: {e}")))?;
    }
    let png = encode_png(&rgb, width, height)
        .map_err(|e| Error::format(path, format!("cannot encode PNG: {e}")))?;
    super::write_atomic(path, &png)
}

fn register_embedded_font() -> std::result::Result<(), String> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT_BYTES).is_ok());
    if ok {
        Ok(())
    } else {
        Err("the embedded font could not be loaded".into())
    }
}

fn encode_png(
    rgb: &[u8],
    width: u32,
    height: u32,
) -> std::result::Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

/// Draws the title (if any) and returns the area below it.
pub(crate) fn below_title<'a>(root: &Area<'a>, labels: &Labels) -> Drawn<Area<'a>> {
    let Some(title) = &labels.title else {
        return Ok(root.clone());
    };
    let (band, rest) = root.split_vertically(TITLE_HEIGHT);
    let (w, h) = band.dim_in_pixel();
    let style = text(TITLE_FONT).pos(Pos::new(HPos::Center, VPos::Center));
    band.draw_text(title, &style, (w as i32 / 2, h as i32 / 2 + 2))?;
    Ok(rest)
}

/// Draws `label` reading upwards, centred at `(x, y)` of `area`.
pub(crate) fn vertical_label(area: &Area, label: &str, (x, y): (i32, i32)) -> Drawn {
    let style = text(LABEL_FONT)
        .transform(FontTransform::Rotate270)
        .pos(Pos::new(HPos::Center, VPos::Center));
    area.draw_text(label, &style, (x, y))
}

/// How [`axes`] draws a chart's frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct AxesStyle {
    /// Light grid lines behind the data (line plots), or ticks only (maps, the deformed
    /// grid).
    pub grid_lines: bool,
    /// About how many tick labels along X and along Y.
    pub labels: (usize, usize),
    /// Margin right of the plotting area (pixels).
    pub margin_right: u32,
}

/// The chart of `body` over `[x0, x1] x [y0, y1]` with its axes drawn in `style`: ticks,
/// tick labels, the axis descriptions of `labels` (the Y one on `root`, rotated).
pub(crate) fn axes<'a, 'b>(
    root: &Area<'b>,
    body: &'a Area<'b>,
    labels: &Labels,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    style: AxesStyle,
) -> Drawn<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(body)
        .margin_top(MARGIN)
        .margin_right(style.margin_right)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let fx = |v: &f64| tick_label(*v, x1 - x0);
    let fy = |v: &f64| tick_label(*v, y1 - y0);
    let mut mesh = chart.configure_mesh();
    if style.grid_lines {
        mesh.light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215));
    } else {
        mesh.disable_mesh();
    }
    mesh.x_labels(style.labels.0)
        .y_labels(style.labels.1)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style(text(TICK_FONT))
        .axis_desc_style(text(LABEL_FONT))
        .x_desc(labels.x.as_str())
        .y_label_offset(TEXT_DROP)
        .draw()?;
    y_axis_label(root, &chart, &labels.y)?;
    Ok(chart)
}

/// Draws the y-axis label of `chart` in the band left of its plotting area (`root` is
/// the whole canvas).
pub(crate) fn y_axis_label(root: &Area, chart: &Chart, label: &str) -> Drawn {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let x = xr.start - Y_LABEL_AREA as i32 + 14;
    vertical_label(root, label, (x, (yr.start + yr.end) / 2))
}

/// A tick label for `v` on an axis spanning `span`: enough decimals to tell ticks apart
/// (nice ticks are about `span / 5` apart), no `-0`.
pub(crate) fn tick_label(v: f64, span: f64) -> String {
    let span = span.abs();
    if span == 0.0 || !span.is_finite() {
        return format!("{v}");
    }
    if !(1e-4..1e6).contains(&span) {
        return format!("{v:.2e}");
    }
    let decimals = (-(span / 5.0).log10().floor()).clamp(0.0, 8.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        format!("{:.decimals$}", 0.0)
    } else {
        s
    }
}

/// "Nice" contour or tick levels strictly inside `(lo, hi)`: multiples of a step of
/// 1, 2 or 5 times a power of ten, about `count` of them.
pub(crate) fn nice_levels(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    if count == 0 || !(hi > lo) {
        return Vec::new();
    }
    let raw = (hi - lo) / (count as f64 + 1.0);
    let power = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * power)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * power);
    let first = (lo / step).floor() as i64 + 1;
    (first..)
        .map(|k| k as f64 * step)
        .take_while(|&v| v < hi)
        .filter(|&v| v > lo)
        .map(|v| if v.abs() < 1e-12 * step { 0.0 } else { v })
        .collect()
}

/// Draws a vertical colour bar for `colormap` over `(lo, hi)` in `panel`, aligned with
/// a plot whose plotting area starts `MARGIN` below the panel top and ends
/// `X_LABEL_AREA` above its bottom; `marks` (contour levels) are drawn as black lines.
pub(crate) fn colorbar(
    panel: &Area,
    colormap: Colormap,
    (lo, hi): (f64, f64),
    label: Option<&str>,
    marks: &[f64],
) -> Drawn {
    let span = hi - lo;
    let mut chart = ChartBuilder::on(panel)
        .margin_top(MARGIN)
        .margin_bottom(X_LABEL_AREA)
        .margin_left(10)
        .margin_right(4)
        .right_y_label_area_size(COLORBAR_WIDTH - 10 - 4 - 24)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    let fmt = |v: &f64| tick_label(*v, span);
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .set_tick_mark_size(LabelAreaPosition::Right, 5)
        .y_labels(7)
        .y_label_formatter(&fmt)
        .y_label_offset(TEXT_DROP)
        .label_style(text(TICK_FONT))
        .draw()?;
    if let Some(label) = label {
        let (width, _) = panel.dim_in_pixel();
        let (_, yr) = chart.plotting_area().get_pixel_range();
        let top = panel.get_pixel_range().1.start;
        vertical_label(
            panel,
            label,
            (width as i32 - 14, (yr.start + yr.end) / 2 - top),
        )?;
    }
    const SLICES: usize = 256;
    chart.draw_series((0..SLICES).map(|k| {
        let a = lo + span * k as f64 / SLICES as f64;
        let b = lo + span * (k + 1) as f64 / SLICES as f64;
        let c = colormap.rgb((k as f64 + 0.5) / SLICES as f64);
        Rectangle::new([(0.0, a), (1.0, b)], color(c).filled())
    }))?;
    chart.draw_series(
        marks
            .iter()
            .map(|&m| PathElement::new(vec![(0.0, m), (1.0, m)], BLACK.stroke_width(2))),
    )?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.stroke_width(1),
    )))?;
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Decodes a PNG file: (width, height, RGB bytes).
    pub(crate) fn decode_png(path: &Path) -> (u32, u32, Vec<u8>) {
        let file = std::fs::File::open(path).unwrap();
        let mut reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    #[test]
    fn tick_labels_are_short_and_distinct() {
        assert_eq!(tick_label(-100.0, 200.0), "-100");
        assert_eq!(tick_label(0.05, 0.45), "0.05");
        assert_eq!(tick_label(0.30000000000000004, 0.45), "0.30");
        assert_eq!(tick_label(-1e-17, 0.45), "0.00");
        assert_eq!(tick_label(0.4, 1.0), "0.4");
        assert_eq!(tick_label(3e-6, 1e-5), "3.00e-6");
    }

    #[test]
    fn nice_levels_are_round_and_inside() {
        assert_eq!(
            nice_levels(0.0, 1.0, 4),
            vec![0.2, 0.4, 0.6000000000000001, 0.8]
        );
        let l = nice_levels(-0.37, 1.9, 5);
        assert!(l.iter().all(|&v| v > -0.37 && v < 1.9));
        assert!(l.contains(&0.0));
        assert!(nice_levels(1.0, 1.0, 3).is_empty());
    }

    #[test]
    fn render_writes_a_png_of_the_requested_size() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("blank.png");
        render(&p, (31, 17), |root| root.fill(&WHITE)).unwrap();
        let (w, h, rgb) = decode_png(&p);
        assert_eq!((w, h), (31, 17));
        assert!(rgb.iter().all(|&b| b == 255));
        assert!(render(&p, (0, 10), |_| Ok(())).is_err());
        let bad = dir.path().join("missing/dir/x.png");
        assert!(matches!(
            render(&bad, (4, 4), |_| Ok(())),
            Err(Error::Io { .. })
        ));
    }
}
