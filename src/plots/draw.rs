//! Drawing one figure with plotters: the chart above, the legend in a strip below it (one row
//! a run, so that it never hides a curve), as SVG text or PNG bytes.
//!
//! Invariant: every range handed to plotters is finite and not empty (its ticks and its
//! mapping to pixels divide by the span), and a PNG's pixel buffer has the size its backend
//! expects (it panics otherwise).

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

use super::{Format, Metric, PlotError, Run, XAxis};

const WIDTH: u32 = 960;
/// Height of the chart, above the legend.
const CHART_HEIGHT: u32 = 560;
/// Height of a legend row.
const ROW: u32 = 26;
const FONT: &str = "sans-serif";

/// Tableau's ten colours, one a run (repeated past ten runs).
const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Registers the embedded font under the family every text uses, once.
fn register_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if *ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// One curve's points and its legend.
pub struct Curve<'a> {
    pub label: &'a str,
    pub points: Vec<(f64, f64)>,
}

/// What a figure says around its curves.
pub struct Frame<'a> {
    pub title: &'a str,
    pub x: &'a str,
    pub y: &'a str,
    /// The vertical range, else the curves' own.
    pub y_range: Option<(f64, f64)>,
    /// Mark every point, not only a curve's single one.
    pub dots: bool,
    /// The file name the figure is written to (for errors).
    pub name: &'a str,
}

/// The figure of `metric` for `runs`, encoded as `format`.
pub(super) fn figure(
    metric: Metric,
    runs: &[Run],
    x: XAxis,
    format: Format,
) -> Result<Vec<u8>, PlotError> {
    let curves: Vec<Curve> = runs
        .iter()
        .map(|run| {
            let positions = x.positions(&run.iterations);
            let points = positions
                .iter()
                .zip(&run.iterations)
                .filter_map(|(&px, it)| metric.value(it).map(|y| (px, y)))
                .collect();
            Curve {
                label: &run.label,
                points,
            }
        })
        .collect();
    let frame = Frame {
        title: metric.title(),
        x: x.description(),
        y: metric.y_description(),
        y_range: metric.fixed_range(),
        dots: metric.is_eval(),
        name: metric.field(),
    };
    lines(&frame, &curves, format)
}

/// A figure of `curves` in `frame`, encoded as `format`.
pub fn lines(frame: &Frame, curves: &[Curve], format: Format) -> Result<Vec<u8>, PlotError> {
    register_font()?;
    let fail = |message: String| PlotError::Draw {
        figure: frame.name.into(),
        message,
    };
    let xs = curves.iter().flat_map(|c| c.points.iter().map(|p| p.0));
    let x_range = range(xs, 0.02)
        .ok_or_else(|| fail("the horizontal values are too large to draw".into()))?;
    let y_range = match frame.y_range {
        Some(fixed) => fixed,
        None => range(
            curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)),
            0.05,
        )
        .ok_or_else(|| fail("the values are too large to draw".into()))?,
    };
    let size = (WIDTH, CHART_HEIGHT + ROW * curves.len() as u32 + ROW);
    let chart = Chart {
        frame,
        x_range,
        y_range,
        curves,
    };
    match format {
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
                chart.draw(&root).map_err(|e| fail(e.to_string()))?;
            }
            Ok(svg.into_bytes())
        }
        Format::Png => {
            let mut pixels = vec![0u8; size.0 as usize * size.1 as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
                chart.draw(&root).map_err(|e| fail(e.to_string()))?;
            }
            png(&pixels, size).map_err(|e| fail(e.to_string()))
        }
    }
}

/// RGB pixels as a PNG file.
fn png(pixels: &[u8], (width, height): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(pixels)?;
    writer.finish()?;
    Ok(bytes)
}

/// The range of `values` widened by `margin` of its span on each side; a single value gets
/// one unit around it, no value 0 to 1. `None` when the span is not finite (or, for
/// a huge single value, empty).
fn range(values: impl Iterator<Item = f64>, margin: f64) -> Option<(f64, f64)> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let (lo, hi) = match (lo, hi) {
        (lo, hi) if lo > hi => (0.0, 1.0),
        (lo, hi) if lo == hi => (lo - 1.0, hi + 1.0),
        (lo, hi) => {
            let pad = (hi - lo) * margin;
            (lo - pad, hi + pad)
        }
    };
    ((hi - lo).is_finite() && hi > lo).then_some((lo, hi))
}

/// A tick label: four significant digits, thousands as `k`, millions as `M`.
fn tick(v: &f64) -> String {
    let (scaled, unit) = match v.abs() {
        a if a >= 1e6 => (v / 1e6, "M"),
        a if a >= 1e3 => (v / 1e3, "k"),
        _ => (*v, ""),
    };
    let magnitude = if scaled == 0.0 {
        0
    } else {
        scaled.abs().log10().floor() as i32
    };
    let decimals = (3 - magnitude).clamp(0, 12) as usize;
    let text = format!("{scaled:.decimals$}");
    let text = match text.contains('.') {
        true => text.trim_end_matches('0').trim_end_matches('.'),
        false => &text,
    };
    match text {
        "-0" => format!("0{unit}"),
        _ => format!("{text}{unit}"),
    }
}

struct Chart<'a> {
    frame: &'a Frame<'a>,
    x_range: (f64, f64),
    y_range: (f64, f64),
    curves: &'a [Curve<'a>],
}

type Drawn<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

impl Chart<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn<DB> {
        root.fill(&WHITE)?;
        let (plot, legend) = root.split_vertically(CHART_HEIGHT);
        let mut chart = ChartBuilder::on(&plot)
            .caption(self.frame.title, (FONT, 26))
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(80)
            .build_cartesian_2d(
                self.x_range.0..self.x_range.1,
                self.y_range.0..self.y_range.1,
            )?;
        chart
            .configure_mesh()
            .x_desc(self.frame.x)
            .y_desc(self.frame.y)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 18))
            .light_line_style(RGBColor(246, 246, 246))
            .draw()?;
        for (i, curve) in self.curves.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let dots = self.frame.dots || curve.points.len() == 1;
            chart.draw_series(
                LineSeries::new(curve.points.iter().copied(), colour.stroke_width(2))
                    .point_size(if dots { 3 } else { 0 }),
            )?;
            let y = (ROW / 2 + ROW * i as u32) as i32;
            legend.draw(&PathElement::new(
                vec![(96, y), (136, y)],
                colour.stroke_width(3),
            ))?;
            if dots {
                legend.draw(&Circle::new((116, y), 3, colour.stroke_width(2)))?;
            }
            let label = match curve.points.is_empty() {
                true => format!("{}: no values", curve.label),
                false => curve.label.to_string(),
            };
            legend.draw(&Text::new(
                label,
                (148, y),
                (FONT, 17)
                    .into_font()
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            ))?;
        }
        root.present()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_finite_and_not_empty() {
        let check = |values: &[f64], expected: Option<(f64, f64)>| {
            assert_eq!(range(values.iter().copied(), 0.05), expected, "{values:?}");
        };
        check(&[], Some((0.0, 1.0)));
        check(&[3.0], Some((2.0, 4.0)));
        check(&[0.0, 10.0], Some((-0.5, 10.5)));
        check(&[-f64::MAX, f64::MAX], None);
        check(&[f64::MAX], None);
    }

    #[test]
    fn ticks_are_short() {
        let cases = [
            (0.0, "0"),
            (-0.0, "0"),
            (0.25, "0.25"),
            (1.0 / 3.0, "0.3333"),
            (0.0145, "0.0145"),
            (-0.00001, "-0.00001"),
            (12.5, "12.5"),
            (100.0, "100"),
            (999.0, "999"),
            (2500.0, "2.5k"),
            (25000.0, "25k"),
            (1_250_000.0, "1.25M"),
            (-40000.0, "-40k"),
        ];
        for (v, expected) in cases {
            assert_eq!(tick(&v), expected, "{v}");
        }
    }
}
