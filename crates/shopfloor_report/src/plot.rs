//! PNG plots (plotters, bitmap backend) with an embedded DejaVu Sans font, so text renders the
//! same on every machine: line charts (learning curves), bar charts with confidence intervals,
//! trajectories drawn over the floor map, and galleries of floor maps (a scenario
//! distribution's drawn worlds).

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use shopfloor_core::floor_map::{FloorMap, SolidKind};

/// Why a picture could not be written: the file, and what failed.
#[derive(Debug, thiserror::Error)]
#[error("writing {}: {failure}", path.display())]
pub struct PlotError {
    /// The picture's path.
    pub path: PathBuf,
    /// What failed.
    pub failure: PlotFailure,
}

/// What failed while drawing or writing a picture.
#[derive(Debug, thiserror::Error)]
pub enum PlotFailure {
    /// Nothing to draw: no finite points, no bars, no cells or no maps.
    #[error("nothing to plot ({0})")]
    Empty(&'static str),
    /// The drawing backend failed (plotters: text layout, the bitmap encoder).
    #[error("drawing failed: {0}")]
    Draw(String),
    /// Moving the finished picture into place failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotFailure {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotFailure::Draw(e.to_string())
    }
}

/// What drawing a picture into its temp file gives.
type Drawn = Result<(), PlotFailure>;

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn ensure_font() {
    REGISTER.call_once(|| {
        if register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            tracing::warn!("embedded plot font failed to load; text may be missing");
        }
    });
}

/// A palette that stays readable on white.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// One line of a line chart.
#[derive(Debug, Clone)]
pub struct Line {
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub colour: RGBColor,
    /// Stroke width in pixels.
    pub width: u32,
}

fn bounds(points: impl Iterator<Item = (f64, f64)>) -> Option<((f64, f64), (f64, f64))> {
    let mut b: Option<((f64, f64), (f64, f64))> = None;
    for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        b = Some(match b {
            None => ((x, x), (y, y)),
            Some(((x0, x1), (y0, y1))) => ((x0.min(x), x1.max(x)), (y0.min(y), y1.max(y))),
        });
    }
    b.map(|((x0, x1), (y0, y1))| {
        let pad = |a: f64, b: f64| if b > a { (b - a) * 0.05 } else { 1.0 };
        let (px, py) = (pad(x0, x1), pad(y0, y1));
        ((x0, x1.max(x0 + 1e-9)), (y0 - py, y1 + py + 0.0 * px))
    })
}

/// Draws a picture into a temp file beside `path` with `draw`, then moves it into place, so a
/// killed run never leaves a half-written PNG; errors name `path`.
fn write_png(path: &Path, draw: impl FnOnce(&Path) -> Drawn) -> Result<(), PlotError> {
    let tmp = shopfloor_core::io::temp_path_keeping_extension(path);
    let drawn = draw(&tmp);
    shopfloor_core::io::commit_temp(&tmp, path, drawn).map_err(|failure| PlotError {
        path: path.to_path_buf(),
        failure,
    })
}

/// Draws lines into a PNG.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Line],
) -> Result<(), PlotError> {
    write_png(path, |tmp| {
        draw_line_chart(tmp, title, x_label, y_label, lines)
    })
}

/// Draws [`line_chart`]'s picture into the temp file `tmp`.
fn draw_line_chart(tmp: &Path, title: &str, x_label: &str, y_label: &str, lines: &[Line]) -> Drawn {
    ensure_font();
    let ((x0, x1), (y0, y1)) = bounds(lines.iter().flat_map(|l| l.points.iter().copied()))
        .ok_or(PlotFailure::Empty("no finite points"))?;
    let root = BitMapBackend::new(tmp, (960, 540)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()?;
    let mut any_label = false;
    for l in lines {
        let style = ShapeStyle::from(&l.colour).stroke_width(l.width);
        let series = chart.draw_series(LineSeries::new(l.points.iter().copied(), style))?;
        if !l.label.is_empty() {
            any_label = true;
            let c = l.colour;
            series.label(l.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
            });
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// Moving average over a trailing window (shorter at the start).
pub fn moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let w = window.max(1);
    let mut out = Vec::with_capacity(values.len());
    let mut sum = 0.0;
    for (i, v) in values.iter().enumerate() {
        sum += v;
        if i >= w {
            sum -= values[i - w];
        }
        out.push(sum / (i + 1).min(w) as f64);
    }
    out
}

/// A learning curve like the paper's Figures 7, 8 and 10: raw episode rewards in light grey and
/// their moving average in colour, for one or more runs.
pub fn learning_curves(
    path: &Path,
    title: &str,
    runs: &[(String, Vec<f64>)],
    window: usize,
) -> Result<(), PlotError> {
    let mut lines = Vec::new();
    for (i, (label, rewards)) in runs.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let raw: Vec<(f64, f64)> = rewards
            .iter()
            .enumerate()
            .map(|(k, r)| (k as f64 + 1.0, *r))
            .collect();
        let faded = if runs.len() == 1 {
            RGBColor(170, 170, 170)
        } else {
            RGBColor(
                (colour.0 as u16 * 2 / 5 + 153) as u8,
                (colour.1 as u16 * 2 / 5 + 153) as u8,
                (colour.2 as u16 * 2 / 5 + 153) as u8,
            )
        };
        lines.push(Line {
            label: String::new(),
            points: raw,
            colour: faded,
            width: 1,
        });
        let ma = moving_average(rewards, window);
        lines.push(Line {
            label: format!("{label} (moving average, {window})"),
            points: ma
                .iter()
                .enumerate()
                .map(|(k, r)| (k as f64 + 1.0, *r))
                .collect(),
            colour,
            width: 3,
        });
    }
    // Raw series first so the averages draw on top.
    lines.sort_by_key(|l| l.width);
    line_chart(path, title, "episode", "reward", &lines)
}

/// One bar with its confidence interval.
#[derive(Debug, Clone)]
pub struct Bar {
    /// Label under the bar.
    pub label: String,
    /// Height.
    pub value: f64,
    /// Lower end of the interval.
    pub lo: f64,
    /// Upper end of the interval.
    pub hi: f64,
}

/// A bar chart with error bars.
pub fn bar_chart(path: &Path, title: &str, y_label: &str, bars: &[Bar]) -> Result<(), PlotError> {
    write_png(path, |tmp| draw_bar_chart(tmp, title, y_label, bars))
}

/// Draws [`bar_chart`]'s picture into the temp file `tmp`.
fn draw_bar_chart(tmp: &Path, title: &str, y_label: &str, bars: &[Bar]) -> Drawn {
    ensure_font();
    if bars.is_empty() {
        return Err(PlotFailure::Empty("no bars"));
    }
    let top = bars
        .iter()
        .map(|b| b.hi.max(b.value))
        .fold(f64::NEG_INFINITY, f64::max);
    let bottom = bars
        .iter()
        .map(|b| b.lo.min(b.value))
        .fold(0.0f64, f64::min);
    let span = (top - bottom).max(1e-9);
    let root = BitMapBackend::new(tmp, (960, 540)).into_drawing_area();
    root.fill(&WHITE)?;
    let n = bars.len();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n as f64, bottom..top + 0.1 * span)?;
    let labels: Vec<String> = bars.iter().map(|b| b.label.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&|x| {
            let i = (x - 0.5).round();
            if (x - 0.5 - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        })
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()?;
    for (i, b) in bars.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        let x = i as f64;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x + 0.15, 0.0f64.max(bottom)), (x + 0.85, b.value)],
            c.mix(0.8).filled(),
        )))?;
        chart.draw_series(std::iter::once(ErrorBar::new_vertical(
            x + 0.5,
            b.lo,
            b.value,
            b.hi,
            BLACK.stroke_width(2),
            12,
        )))?;
    }
    root.present()?;
    Ok(())
}

/// A grid of percentages (rows x columns, `None` for an empty cell) drawn as coloured cells
/// with their values written in: red at 0%, yellow at 50%, green at 100%.
pub fn heatmap(
    path: &Path,
    title: &str,
    rows: &[String],
    columns: &[String],
    cells: &[Vec<Option<f64>>],
) -> Result<(), PlotError> {
    write_png(path, |tmp| draw_heatmap(tmp, title, rows, columns, cells))
}

fn heat_colour(pct: f64) -> RGBColor {
    let t = (pct / 100.0).clamp(0.0, 1.0);
    let (r, g) = if t < 0.5 {
        (1.0, t * 2.0)
    } else {
        (2.0 - t * 2.0, 1.0)
    };
    RGBColor((60.0 + 180.0 * r) as u8, (60.0 + 160.0 * g) as u8, 70)
}

fn draw_heatmap(
    tmp: &Path,
    title: &str,
    rows: &[String],
    columns: &[String],
    cells: &[Vec<Option<f64>>],
) -> Drawn {
    ensure_font();
    if rows.is_empty() || columns.is_empty() {
        return Err(PlotFailure::Empty("no cells"));
    }
    let (cell_w, cell_h, left, top) = (110u32, 30u32, 190u32, 110u32);
    let size = (
        left + cell_w * columns.len() as u32 + 20,
        top + cell_h * rows.len() as u32 + 20,
    );
    let root = BitMapBackend::new(tmp, size).into_drawing_area();
    root.fill(&WHITE)?;
    root.draw_text(
        title,
        &("sans-serif", 20).into_font().color(&BLACK),
        (10, 8),
    )?;
    let small = ("sans-serif", 13).into_font().color(&BLACK);
    for (j, c) in columns.iter().enumerate() {
        let x = (left + cell_w * j as u32 + 4) as i32;
        // Two lines of at most 14 characters each, so long labels fit above their column.
        let (a, b) = c.split_at(c.len().min(14));
        root.draw_text(a, &small, (x, top as i32 - 40))?;
        root.draw_text(b, &small, (x, top as i32 - 22))?;
    }
    for (i, r) in rows.iter().enumerate() {
        let y = (top + cell_h * i as u32) as i32;
        root.draw_text(r, &small, (10, y + 8))?;
        for (j, v) in cells.get(i).into_iter().flatten().enumerate() {
            let x = (left + cell_w * j as u32) as i32;
            let rect = [(x, y), (x + cell_w as i32 - 2, y + cell_h as i32 - 2)];
            match v {
                Some(pct) => {
                    root.draw(&Rectangle::new(rect, heat_colour(*pct).filled()))?;
                    root.draw_text(&format!("{pct:.0}%"), &small, (x + 38, y + 8))?;
                }
                None => root.draw(&Rectangle::new(rect, RGBColor(230, 230, 230).filled()))?,
            }
        }
    }
    root.present()?;
    Ok(())
}

/// A trajectory to draw over the floor map.
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// Positions in order.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub colour: RGBColor,
    /// Whether the episode ended in a failure (marked with a cross at the end).
    pub failed: bool,
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// The floor map (walls, obstacles, gate posts in their colours with the gate order) with
/// trajectories on top, like the paper's Figures 9 and 12.
pub fn floor_plot(
    path: &Path,
    title: &str,
    map: &FloorMap,
    trajectories: &[Trajectory],
) -> Result<(), PlotError> {
    write_png(path, |tmp| draw_floor_plot(tmp, title, map, trajectories))
}

/// One panel of a [`floor_gallery`]: a caption, a floor map and trajectories on it.
pub type Panel = (String, FloorMap, Vec<Trajectory>);

/// A grid of floor maps, each with its caption and trajectories (the drawn worlds of a scenario
/// distribution), `columns` wide, every panel at the same scale so sizes compare.
pub fn floor_gallery(
    path: &Path,
    title: &str,
    maps: &[Panel],
    columns: usize,
) -> Result<(), PlotError> {
    if maps.is_empty() {
        return Err(PlotError {
            path: path.to_path_buf(),
            failure: PlotFailure::Empty("a gallery needs at least one map"),
        });
    }
    write_png(path, |tmp| {
        draw_floor_gallery(tmp, title, maps, columns.max(1))
    })
}

fn draw_floor_gallery(tmp: &Path, title: &str, maps: &[Panel], columns: usize) -> Drawn {
    ensure_font();
    let columns = columns.min(maps.len());
    let rows = maps.len().div_ceil(columns);
    let (max_x, max_y) = maps.iter().fold((0.0f64, 0.0f64), |(x, y), (_, m, _)| {
        (x.max(m.size.x), y.max(m.size.y))
    });
    // 16 pixels a metre, fewer for warehouse-sized floors (a panel at most 1,000 pixels).
    let scale = 16.0f64.min(1000.0 / max_x.max(max_y).max(1.0));
    let panel = (
        ((max_x + 1.0) * scale) as u32 + 20,
        ((max_y + 1.0) * scale) as u32 + 36,
    );
    let root = BitMapBackend::new(tmp, (panel.0 * columns as u32, panel.1 * rows as u32 + 40))
        .into_drawing_area();
    root.fill(&WHITE)?;
    let (head, body) = root.split_vertically(40);
    head.draw_text(
        title,
        &("sans-serif", 22).into_font().color(&BLACK),
        (10, 8),
    )?;
    for (area, (caption, map, trajectories)) in body.split_evenly((rows, columns)).iter().zip(maps)
    {
        let o = map.origin;
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 14))
            .margin(6)
            .build_cartesian_2d(o.x - 0.5..o.x + max_x + 0.5, o.y - 0.5..o.y + max_y + 0.5)?;
        draw_map(&mut chart, map, 11)?;
        draw_trajectories(&mut chart, trajectories)?;
    }
    root.present()?;
    Ok(())
}

type MapChart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Draws the floor, its solids and the numbered gates on a chart.
fn draw_map(chart: &mut MapChart<'_, '_>, map: &FloorMap, label_size: u32) -> Drawn {
    let (lo, hi) = (map.origin, map.upper());
    chart.draw_series(std::iter::once(Rectangle::new(
        [(lo.x, lo.y), (hi.x, hi.y)],
        rgb(map.floor_colour.to_u8()).mix(0.25).filled(),
    )))?;
    for solid in &map.solids {
        let outline: Vec<(f64, f64)> = solid
            .footprint
            .outline(32)
            .iter()
            .map(|p| (p.x, p.y))
            .collect();
        let colour = rgb(solid.colour.to_u8());
        let border = if matches!(solid.kind, SolidKind::Post { .. }) {
            BLACK
        } else {
            RGBColor(90, 90, 90)
        };
        chart.draw_series(std::iter::once(Polygon::new(
            outline.clone(),
            colour.filled(),
        )))?;
        let mut closed = outline;
        closed.push(closed[0]);
        chart.draw_series(std::iter::once(PathElement::new(
            closed,
            border.stroke_width(1),
        )))?;
    }
    for (g, gate) in map.gates.iter().enumerate() {
        let label_at = gate.mid - gate.forward * 0.6;
        chart.draw_series(std::iter::once(Text::new(
            format!("{}", g + 1),
            (label_at.x, label_at.y),
            ("sans-serif", label_size).into_font().color(&BLACK),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(gate.left.x, gate.left.y), (gate.right.x, gate.right.y)],
            RGBColor(120, 120, 120).stroke_width(1),
        )))?;
    }
    Ok(())
}

/// Draws trajectories: a line each, a dot at the start, a dot or (failure) a cross at the end.
fn draw_trajectories(chart: &mut MapChart<'_, '_>, trajectories: &[Trajectory]) -> Drawn {
    for t in trajectories {
        chart.draw_series(std::iter::once(PathElement::new(
            t.points.clone(),
            t.colour.stroke_width(2),
        )))?;
        if let Some(&end) = t.points.last() {
            if t.failed {
                chart.draw_series(std::iter::once(Cross::new(end, 6, RED.stroke_width(2))))?;
            } else {
                chart.draw_series(std::iter::once(Circle::new(end, 4, t.colour.filled())))?;
            }
        }
        if let Some(&start) = t.points.first() {
            chart.draw_series(std::iter::once(Circle::new(start, 3, BLACK.filled())))?;
        }
    }
    Ok(())
}

/// Draws [`floor_plot`]'s picture into the temp file `tmp`.
fn draw_floor_plot(tmp: &Path, title: &str, map: &FloorMap, trajectories: &[Trajectory]) -> Drawn {
    ensure_font();
    // 50 pixels a metre, fewer for large floors (at most about 3,000 pixels a side).
    let scale = 50.0f64.min(3000.0 / map.size.x.max(map.size.y).max(1.0));
    let w = ((map.size.x + 1.0) * scale) as u32 + 80;
    let h = ((map.size.y + 1.0) * scale) as u32 + 80;
    let (lo, hi) = (map.origin, map.upper());
    let root = BitMapBackend::new(tmp, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(lo.x - 0.5..hi.x + 0.5, lo.y - 0.5..hi.y + 0.5)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", 12))
        .draw()?;
    draw_map(&mut chart, map, 16)?;
    draw_trajectories(&mut chart, trajectories)?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_average_window() {
        assert_eq!(
            moving_average(&[1.0, 3.0, 5.0, 7.0], 2),
            vec![1.0, 2.0, 4.0, 6.0]
        );
    }
}
