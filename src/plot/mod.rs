//! Plots (PNG and SVG) of signals, spectra, stiffness tables and sweep trends.
//!
//! Every function writes the same figure twice, `<stem>.png` (for quick looks) and
//! `<stem>.svg` (for papers), in the style of the thesis figures: white background, thin
//! lines, axes labelled with quantity and unit. Non-finite points are skipped (a line breaks
//! there rather than joining across the gap); a series with nothing finite to draw, or
//! mismatched lengths, is an error, never a panic. The font is the bundled DejaVu Sans, so
//! plots render the same on machines without system fonts.

mod data;
mod linear;

pub use linear::{plot_mode_shape, plot_stability_map, ShapeBody, StabilityMap};

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use data::{decimate, finite_runs, padded, si_prefix, span, split_unit, tick_label};

/// The font every plot uses, registered under the family name "sans-serif".
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
/// Width of every figure, pixels.
const WIDTH: u32 = 1000;
/// Height of one stacked panel, pixels.
const PANEL_HEIGHT: u32 = 260;
/// Height of a single-chart figure, pixels.
const CHART_HEIGHT: u32 = 500;
/// Height reserved for the figure title, pixels.
const TITLE_HEIGHT: u32 = 40;
/// Blank margin around each chart, pixels.
const MARGIN: u32 = 12;
/// Height of the x tick labels and axis label under each chart, pixels.
const X_LABEL_AREA: u32 = 45;
/// Width of the y tick labels and axis label left of each chart, pixels.
const Y_LABEL_AREA: u32 = 85;
/// Height of one legend row, pixels (13 px text plus spacing).
const LEGEND_ROW: u32 = 18;
/// Line colours in order of use (the MATLAB default order, as in the thesis figures).
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 189),
    RGBColor(217, 83, 25),
    RGBColor(237, 177, 32),
    RGBColor(126, 47, 142),
    RGBColor(119, 172, 48),
    RGBColor(77, 190, 238),
    RGBColor(162, 20, 47),
];

/// Why a plot could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// There is nothing (finite) to draw; the message says what was empty.
    #[error("nothing to plot: {0}")]
    Empty(String),
    /// A data series does not match the length of its x values.
    #[error("{what} has {got} values but x has {expected}")]
    LengthMismatch {
        /// Which series.
        what: String,
        /// Its length.
        got: usize,
        /// The length of x.
        expected: usize,
    },
    /// The bundled font could not be registered.
    #[error("cannot register the bundled plot font")]
    Font,
    /// Drawing or writing a file failed (e.g. its directory does not exist).
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The file being written.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
}

/// The two files a plot function wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlotFiles {
    /// `<stem>.png`.
    pub png: PathBuf,
    /// `<stem>.svg`.
    pub svg: PathBuf,
}

/// One panel of [`plot_tables`]: several curves over the shared x, overlaid, with a legend
/// when there is more than one.
#[derive(Clone, Copy, Debug)]
pub struct TablePanel<'a> {
    /// Axis label of the panel, quantity and unit, e.g. `"k_sp [N/m]"`.
    pub y_label: &'a str,
    /// The curves: legend label and values (one per x).
    pub lines: &'a [(&'a str, &'a [f64])],
    /// Intervals of x to shade (e.g. the passages of a damaged tooth), with a note.
    pub spans: &'a [(f64, f64)],
}

/// The note a panel with shaded intervals carries.
const SPAN_NOTE: &str = "shaded: tooth cycles unlike the others";

/// Time series, one stacked panel per series (`(name, unit, values)`), against time `t` in
/// seconds. Each panel's axis reads `name [unit]`.
pub fn plot_time_series(
    path_stem: &Path,
    title: &str,
    t: &[f64],
    series: &[(&str, &str, &[f64])],
) -> Result<PlotFiles, PlotError> {
    if series.is_empty() {
        return Err(PlotError::Empty("no time series".into()));
    }
    let panels = series
        .iter()
        .map(|(name, unit, y)| Panel::new(format!("{name} [{unit}]"), vec![line(name, t, y)?]))
        .collect::<Result<Vec<_>, PlotError>>()?;
    render(
        path_stem,
        &Stacked {
            title,
            x_label: "Time [s]",
            panels,
        },
    )
}

/// Mesh-stiffness (or any) tables over a shared `x`: one stacked panel per [`TablePanel`],
/// its curves overlaid.
pub fn plot_tables(
    path_stem: &Path,
    title: &str,
    x: &[f64],
    x_label: &str,
    series: &[TablePanel],
) -> Result<PlotFiles, PlotError> {
    if series.is_empty() {
        return Err(PlotError::Empty("no table panels".into()));
    }
    let panels = series
        .iter()
        .map(|p| {
            if p.lines.is_empty() {
                return Err(PlotError::Empty(format!(
                    "panel '{}' has no lines",
                    p.y_label
                )));
            }
            let lines = p
                .lines
                .iter()
                .enumerate()
                .map(|(i, (name, y))| {
                    line(name, x, y).map(|l| Line {
                        look: Look::plain(i),
                        ..l
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            Panel::new(p.y_label.to_string(), lines).map(|mut panel| {
                panel.spans = p.spans.to_vec();
                panel
            })
        })
        .collect::<Result<Vec<_>, PlotError>>()?;
    render(
        path_stem,
        &Stacked {
            title,
            x_label,
            panels,
        },
    )
}

/// The amplitude axis of a spectrum plot.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
pub enum SpectrumScale {
    /// Amplitude in the signal's unit (with an SI prefix).
    #[default]
    Linear,
    /// 20 log10 of the amplitude over the largest line plotted, floored at -120 dB.
    Db,
}

/// What a spectrum plot shows besides the spectrum.
#[derive(Clone, Copy, Debug)]
pub struct SpectrumMarks<'a> {
    /// The signal's unit.
    pub unit: &'a str,
    /// The window the spectrum was computed with, named on the amplitude axis.
    pub window: &'a str,
    /// Linear or dB amplitude.
    pub scale: SpectrumScale,
    /// Upper frequency, Hz (all of the spectrum if not finite and positive).
    pub f_max: f64,
    /// Labelled dashed lines, e.g. the mesh frequency and its harmonics.
    pub lines: &'a [(f64, &'a str)],
    /// Unlabelled dotted lines, e.g. the sidebands f_m +- k f_c.
    pub sidebands: &'a [f64],
}

/// Floor of a dB spectrum below its largest line, dB.
const DB_FLOOR: f64 = -120.0;

/// An amplitude spectrum from 0 to `marks.f_max` Hz, linear or in dB, with a labelled
/// vertical dashed line at each of `marks.lines` and a dotted one at each of
/// `marks.sidebands` that falls inside; the window is named on the amplitude axis.
pub fn plot_spectrum(
    path_stem: &Path,
    title: &str,
    freqs: &[f64],
    amps: &[f64],
    marks: &SpectrumMarks,
) -> Result<PlotFiles, PlotError> {
    let spectrum = line("the spectrum", freqs, amps)?;
    let f_max = if marks.f_max.is_finite() && marks.f_max > 0.0 {
        marks.f_max
    } else {
        span(spectrum.points.iter().map(|p| p.0))
            .ok_or_else(|| PlotError::Empty("the spectrum has no finite frequencies".into()))?
            .1
    };
    let mut points: Vec<(f64, f64)> = spectrum
        .points
        .into_iter()
        .filter(|(f, a)| *f <= f_max && a.is_finite())
        .collect();
    let a_max = span(points.iter().map(|p| p.1.abs()))
        .ok_or_else(|| {
            PlotError::Empty(format!("the spectrum has no finite line below {f_max} Hz"))
        })?
        .1;
    let window = marks.window;
    let (y_label, y_range) = match marks.scale {
        SpectrumScale::Linear => {
            let (factor, unit) = si_prefix(marks.unit, a_max);
            points.iter_mut().for_each(|p| p.1 *= factor);
            let top = if a_max > 0.0 {
                1.12 * a_max * factor
            } else {
                1.0
            };
            (format!("Amplitude [{unit}], {window} window"), (0.0, top))
        }
        SpectrumScale::Db => {
            let (factor, unit) = si_prefix(marks.unit, a_max);
            let reference = if a_max > 0.0 { a_max } else { 1.0 };
            points
                .iter_mut()
                .for_each(|p| p.1 = (20.0 * (p.1.abs() / reference).log10()).max(DB_FLOOR));
            let label = format!(
                "Amplitude [dB re {} {unit}], {window} window",
                tick_label(reference * factor, reference * factor)
            );
            let lowest = points.iter().map(|p| p.1).fold(0.0, f64::min);
            (label, ((lowest - 5.0).max(DB_FLOOR), 5.0))
        }
    };
    let inside = |f: &f64| f.is_finite() && *f >= 0.0 && *f <= f_max;
    let lines = marks
        .lines
        .iter()
        .filter(|(f, _)| inside(f))
        .map(|(f, label)| (*f, label.to_string()))
        .collect();
    let sidebands = marks.sidebands.iter().copied().filter(inside).collect();
    render(
        path_stem,
        &SpectrumFigure {
            title,
            y_label,
            points,
            f_max,
            y_range,
            markers: lines,
            sidebands,
        },
    )
}

/// Trends of an indicator (`y_label`) against a sweep variable (`x_label`, e.g. crack
/// level), one line per case with its own colour and marker shape, and a legend. Each
/// line's points are drawn in order of x.
pub fn plot_trends<S: AsRef<str>>(
    path_stem: &Path,
    title: &str,
    x_label: &str,
    lines: &[(S, Vec<(f64, f64)>)],
    y_label: &str,
) -> Result<PlotFiles, PlotError> {
    plot_trends_with_reference(path_stem, title, x_label, lines, &[], y_label)
}

/// A published trend for [`plot_trends_with_reference`]: the index of the computed line
/// it belongs to, its legend label and its points.
pub type ReferenceLine<S> = (usize, S, Vec<(f64, f64)>);

/// [`plot_trends`] with published values overlaid: each `(line, label, points)` of
/// `reference` is drawn dashed with hollow markers in the colour and shape of
/// `lines[line]`, so a case's computed and published trends read as a pair.
pub fn plot_trends_with_reference<S: AsRef<str>>(
    path_stem: &Path,
    title: &str,
    x_label: &str,
    lines: &[(S, Vec<(f64, f64)>)],
    reference: &[ReferenceLine<S>],
    y_label: &str,
) -> Result<PlotFiles, PlotError> {
    if lines.is_empty() {
        return Err(PlotError::Empty("no trend lines".into()));
    }
    let sorted = |points: &[(f64, f64)]| {
        let mut points = points.to_vec();
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        points
    };
    let computed = lines.iter().enumerate().map(|(i, (label, points))| Line {
        label: label.as_ref().to_string(),
        points: sorted(points),
        look: Look::marked(i, false),
    });
    let published =
        reference
            .iter()
            .filter(|(i, _, _)| *i < lines.len())
            .map(|(i, label, points)| Line {
                label: label.as_ref().to_string(),
                points: sorted(points),
                look: Look::marked(*i, true),
            });
    render(
        path_stem,
        &TrendFigure {
            title,
            x_label,
            panel: Panel::new(y_label.to_string(), computed.chain(published).collect())?,
        },
    )
}

/// One curve: legend label, points (possibly non-finite; drawn as finite runs) and look.
struct Line {
    label: String,
    points: Vec<(f64, f64)>,
    look: Look,
}

/// How a curve is drawn: its colour (an index into the palette), its marker shape (an
/// index into [`MARKERS`]) if it has markers, and whether it is a published reference
/// (dashed, hollow markers) rather than a computed result.
#[derive(Clone, Copy, Debug)]
struct Look {
    colour: usize,
    marker: Option<usize>,
    reference: bool,
}

impl Look {
    /// A plain line in the `i`-th colour.
    fn plain(i: usize) -> Look {
        Look {
            colour: i,
            marker: None,
            reference: false,
        }
    }

    /// The `i`-th colour and marker shape; dashed and hollow if `reference`.
    fn marked(i: usize, reference: bool) -> Look {
        Look {
            colour: i,
            marker: Some(i),
            reference,
        }
    }

    fn colour(&self) -> RGBColor {
        PALETTE[self.colour % PALETTE.len()]
    }
}

/// Marker shapes in order of use, as polygon vertices in pixels around the point: circle,
/// square, triangle, diamond, inverted triangle, pentagon.
const MARKERS: [&[(f64, f64)]; 6] = [
    &[
        (1.0, 0.0),
        (0.866, 0.5),
        (0.5, 0.866),
        (0.0, 1.0),
        (-0.5, 0.866),
        (-0.866, 0.5),
        (-1.0, 0.0),
        (-0.866, -0.5),
        (-0.5, -0.866),
        (0.0, -1.0),
        (0.5, -0.866),
        (0.866, -0.5),
    ],
    &[(0.8, 0.8), (-0.8, 0.8), (-0.8, -0.8), (0.8, -0.8)],
    &[(0.0, -1.1), (1.0, 0.7), (-1.0, 0.7)],
    &[(0.0, -1.2), (1.0, 0.0), (0.0, 1.2), (-1.0, 0.0)],
    &[(0.0, 1.1), (1.0, -0.7), (-1.0, -0.7)],
    &[
        (0.0, -1.1),
        (1.05, -0.34),
        (0.65, 0.89),
        (-0.65, 0.89),
        (-1.05, -0.34),
    ],
];

/// Marker radius, pixels.
const MARKER_SIZE: f64 = 4.5;

/// The vertices of marker `shape`, in pixels; closed (first vertex repeated) for an
/// outline.
fn marker_vertices(shape: usize, closed: bool) -> Vec<(i32, i32)> {
    let v = MARKERS[shape % MARKERS.len()];
    let mut out: Vec<(i32, i32)> = v
        .iter()
        .map(|(x, y)| {
            (
                (x * MARKER_SIZE).round() as i32,
                (y * MARKER_SIZE).round() as i32,
            )
        })
        .collect();
    if closed {
        out.push(out[0]);
    }
    out
}

/// Pairs `x` with `y`, checking the lengths.
fn line(label: &str, x: &[f64], y: &[f64]) -> Result<Line, PlotError> {
    if y.len() != x.len() {
        return Err(PlotError::LengthMismatch {
            what: format!("series '{label}'"),
            got: y.len(),
            expected: x.len(),
        });
    }
    Ok(Line {
        label: label.to_string(),
        points: x.iter().copied().zip(y.iter().copied()).collect(),
        look: Look::plain(0),
    })
}

/// One chart: its curves, y label and axis ranges (from the finite points).
struct Panel {
    y_label: String,
    lines: Vec<Line>,
    /// Intervals of x shaded behind the curves.
    spans: Vec<(f64, f64)>,
    x_range: (f64, f64),
    y_range: (f64, f64),
}

impl Panel {
    /// A panel of `lines`; an error naming it if it has no finite point.
    fn new(y_label: String, lines: Vec<Line>) -> Result<Panel, PlotError> {
        let finite = || {
            lines
                .iter()
                .flat_map(|l| l.points.iter())
                .filter(|(x, y)| x.is_finite() && y.is_finite())
        };
        let (Some(x), Some(y)) = (span(finite().map(|p| p.0)), span(finite().map(|p| p.1))) else {
            return Err(PlotError::Empty(format!(
                "'{y_label}' has no finite points"
            )));
        };
        // An SI prefix on the unit, so the axis reads 2.3 µm rather than 2.3e-6 m.
        let (factor, y_label) = match split_unit(&y_label) {
            Some((quantity, unit)) => {
                let (factor, unit) = si_prefix(unit, y.0.abs().max(y.1.abs()));
                (factor, format!("{quantity} [{unit}]"))
            }
            None => (1.0, y_label),
        };
        let mut lines = lines;
        if factor != 1.0 {
            for l in &mut lines {
                l.points.iter_mut().for_each(|p| p.1 *= factor);
            }
        }
        Ok(Panel {
            y_label,
            lines,
            spans: Vec::new(),
            x_range: padded(x, 0.0),
            y_range: padded((y.0 * factor, y.1 * factor), 0.05),
        })
    }
}

/// The result type of drawing on backend `DB`.
type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A figure that can be drawn on any backend, so PNG and SVG come from the same code.
trait Figure {
    /// Size in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws the figure on a white `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Panels stacked vertically under one title.
struct Stacked<'a> {
    title: &'a str,
    x_label: &'a str,
    panels: Vec<Panel>,
}

impl Figure for Stacked<'_> {
    fn size(&self) -> (u32, u32) {
        (
            WIDTH,
            TITLE_HEIGHT + PANEL_HEIGHT * self.panels.len() as u32,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = root.titled(self.title, ("sans-serif", title_size(self.title)))?;
        for (area, panel) in body
            .split_evenly((self.panels.len(), 1))
            .iter()
            .zip(&self.panels)
        {
            let legend = panel.lines.len() > 1;
            draw_chart(area, panel, panel.x_range, self.x_label, legend)?;
        }
        Ok(())
    }
}

/// Indicator trends: one panel, lines with markers and a legend.
struct TrendFigure<'a> {
    title: &'a str,
    x_label: &'a str,
    panel: Panel,
}

impl Figure for TrendFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (WIDTH, TITLE_HEIGHT + CHART_HEIGHT)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = root.titled(self.title, ("sans-serif", title_size(self.title)))?;
        // Room for the markers at the ends.
        let x_range = padded(self.panel.x_range, 0.03);
        draw_chart(&body, &self.panel, x_range, self.x_label, true)
    }
}

/// An amplitude spectrum with labelled dashed markers and dotted sideband markers.
struct SpectrumFigure<'a> {
    title: &'a str,
    y_label: String,
    points: Vec<(f64, f64)>,
    f_max: f64,
    y_range: (f64, f64),
    markers: Vec<(f64, String)>,
    sidebands: Vec<f64>,
}

impl Figure for SpectrumFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (WIDTH, TITLE_HEIGHT + CHART_HEIGHT)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = root.titled(self.title, ("sans-serif", title_size(self.title)))?;
        let (y0, top) = self.y_range;
        let mut chart = chart_on(&body, (0.0, self.f_max), (y0, top))?;
        configure_axes(&mut chart, "Frequency [Hz]", &self.y_label)?;
        let sideband_style = PALETTE[1].mix(0.7).stroke_width(1);
        let sideband_top = y0 + 0.8 * (top - y0);
        for f in &self.sidebands {
            chart.draw_series(DashedLineSeries::new(
                vec![(*f, y0), (*f, sideband_top)],
                2,
                3,
                sideband_style,
            ))?;
        }
        let marker_style = RGBColor(110, 110, 110).stroke_width(1);
        for (f, label) in &self.markers {
            chart.draw_series(DashedLineSeries::new(
                vec![(*f, y0), (*f, top)],
                6,
                4,
                marker_style,
            ))?;
            chart.draw_series(std::iter::once(
                EmptyElement::at((*f, top)) + Text::new(label.clone(), (3, 2), ("sans-serif", 13)),
            ))?;
        }
        chart.draw_series(LineSeries::new(
            decimate(&self.points, 2 * WIDTH as usize),
            PALETTE[0].stroke_width(1),
        ))?;
        if !self.sidebands.is_empty() {
            let (w, h) = body.dim_in_pixel();
            body.draw(&Text::new(
                "dotted: sidebands",
                (w as i32 - 150, (h - X_LABEL_AREA - MARGIN - 22) as i32),
                ("sans-serif", 13).into_font().color(&PALETTE[1]),
            ))?;
        }
        Ok(())
    }
}

/// Draws `panel` on `area` with x range `x_range`.
fn draw_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    x_range: (f64, f64),
    x_label: &str,
    legend: bool,
) -> DrawResult<DB> {
    let (y0, mut y1) = panel.y_range;
    if legend {
        // Head-room above the data so the legend (top right) never hides a curve.
        let legend_px = (LEGEND_ROW * panel.lines.len() as u32 + 16) as f64;
        let plot_px = (area
            .dim_in_pixel()
            .1
            .saturating_sub(2 * MARGIN + X_LABEL_AREA)) as f64;
        if plot_px > 2.0 * legend_px {
            y1 += (y1 - y0) * legend_px / (plot_px - legend_px);
        }
    }
    let mut chart = chart_on(area, x_range, (y0, y1))?;
    configure_axes(&mut chart, x_label, &panel.y_label)?;
    let shade = RGBColor(230, 60, 60).mix(0.18).filled();
    let visible = panel
        .spans
        .iter()
        .map(|&(a, b)| (a.max(x_range.0), b.min(x_range.1)))
        .filter(|(a, b)| b > a);
    chart.draw_series(visible.map(|(a, b)| Rectangle::new([(a, y0), (b, y1)], shade)))?;
    if !panel.spans.is_empty() {
        chart.draw_series(std::iter::once(
            EmptyElement::at((x_range.0, y1))
                + Text::new(
                    SPAN_NOTE,
                    (6, 4),
                    ("sans-serif", 12).into_font().color(&RGBColor(180, 40, 40)),
                ),
        ))?;
    }
    for l in &panel.lines {
        draw_line(&mut chart, l, legend)?;
    }
    if legend {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()?;
    }
    Ok(())
}

/// Draws one curve (its finite runs, solid or dashed, and its markers) with its legend
/// entry.
fn draw_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    l: &Line,
    legend: bool,
) -> DrawResult<DB> {
    let colour = l.look.colour();
    let style = colour.stroke_width(1);
    for (k, run) in finite_runs(&l.points).enumerate() {
        let run = decimate(run, 2 * WIDTH as usize);
        let drawn = if l.look.reference {
            chart.draw_series(DashedLineSeries::new(run, 5, 4, style))?
        } else {
            chart.draw_series(LineSeries::new(run, style))?
        };
        if legend && k == 0 {
            let marker = l.look.marker.map(|m| marker_vertices(m, l.look.reference));
            let hollow = l.look.reference;
            drawn.label(l.label.as_str()).legend(move |(x, y)| {
                let at = EmptyElement::at((x + 10, y))
                    + PathElement::new(vec![(-10, 0), (10, 0)], style);
                let shape = marker.clone().unwrap_or_default();
                let fill = if hollow {
                    colour.mix(0.0).filled()
                } else {
                    colour.filled()
                };
                at + Polygon::new(shape.clone(), fill) + PathElement::new(shape, style)
            });
        }
    }
    if let Some(m) = l.look.marker {
        let finite = l
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        if l.look.reference {
            let outline = marker_vertices(m, true);
            chart.draw_series(finite.map(|p| {
                EmptyElement::at(p)
                    + Polygon::new(outline.clone(), WHITE.filled())
                    + PathElement::new(outline.clone(), colour.stroke_width(2))
            }))?;
        } else {
            let shape = marker_vertices(m, false);
            chart.draw_series(
                finite.map(|p| EmptyElement::at(p) + Polygon::new(shape.clone(), colour.filled())),
            )?;
        }
    }
    Ok(())
}

/// The chart type every figure uses.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart filling `area` with the given ranges.
fn chart_on<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
}

/// Axes with labels and compact tick labels, no grid (thesis style).
fn configure_axes<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x_label: &str,
    y_label: &str,
) -> DrawResult<DB> {
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let (x_width, y_width) = (xr.end - xr.start, yr.end - yr.start);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&|v| tick_label(*v, x_width))
        .y_label_formatter(&|v| tick_label(*v, y_width))
        .draw()
}

/// The title's font size, pixels: 22, smaller for a title too long for the figure's
/// width at that size (down to 12).
fn title_size(title: &str) -> f64 {
    let fits = 1.9 * WIDTH as f64 / title.chars().count().max(1) as f64;
    fits.clamp(12.0, 22.0)
}

/// Registers the bundled font once per process; every later call reports the first result.
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// `stem` with `.ext` appended (not replacing anything after a dot in the stem).
fn with_extension(stem: &Path, ext: &str) -> PathBuf {
    let mut name = stem.as_os_str().to_owned();
    name.push(".");
    name.push(ext);
    PathBuf::from(name)
}

/// Draws `figure` to `<stem>.png` and `<stem>.svg`.
fn render(stem: &Path, figure: &impl Figure) -> Result<PlotFiles, PlotError> {
    ensure_font()?;
    let files = PlotFiles {
        png: with_extension(stem, "png"),
        svg: with_extension(stem, "svg"),
    };
    let size = figure.size();
    let failed = |path: &Path| {
        let path = path.to_path_buf();
        move |e: String| PlotError::Draw { path, message: e }
    };
    draw_root(
        &BitMapBackend::new(&files.png, size).into_drawing_area(),
        figure,
    )
    .map_err(|e| e.to_string())
    .map_err(failed(&files.png))?;
    draw_root(
        &SVGBackend::new(&files.svg, size).into_drawing_area(),
        figure,
    )
    .map_err(|e| e.to_string())
    .map_err(failed(&files.svg))?;
    Ok(files)
}

/// White background, the figure, then write the file.
fn draw_root<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &impl Figure,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    figure.draw(root)?;
    root.present()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Both files exist and are non-empty; returns the SVG text.
    fn check_files(files: &PlotFiles) -> String {
        for p in [&files.png, &files.svg] {
            let len = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
            assert!(len > 0, "{} is missing or empty", p.display());
        }
        let png = std::fs::read(&files.png).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        std::fs::read_to_string(&files.svg).unwrap()
    }

    #[test]
    fn time_series_has_one_labelled_panel_per_series() {
        let dir = tempfile::tempdir().unwrap();
        let t: Vec<f64> = (0..3000).map(|i| i as f64 / 1000.0).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|t| 6.3e-6 * (2.0 * PI * 11.97 * t).sin())
            .collect();
        let mut y: Vec<f64> = t
            .iter()
            .map(|t| 1e-6 * (2.0 * PI * 3.0 * t).cos())
            .collect();
        y[100] = f64::NAN;
        let files = plot_time_series(
            &dir.path().join("signals"),
            "Summed displacement",
            &t,
            &[("x_signal", "m", &x), ("y_signal", "m", &y)],
        )
        .unwrap();
        assert_eq!(files.png, dir.path().join("signals.png"));
        let svg = check_files(&files);
        for label in [
            "Summed displacement",
            "x_signal [\u{b5}m]",
            "y_signal [\u{b5}m]",
            "Time [s]",
        ] {
            assert!(svg.contains(label), "SVG lacks {label}");
        }
    }

    #[test]
    fn spectrum_has_labelled_markers_inside_f_max() {
        let dir = tempfile::tempdir().unwrap();
        let freqs: Vec<f64> = (0..1500).map(|k| k as f64 / 3.0).collect();
        let amps: Vec<f64> = freqs
            .iter()
            .map(|f| 1e-6 / (1.0 + (f - 11.97f64).powi(2)))
            .collect();
        let marks = SpectrumMarks {
            unit: "m",
            window: "Hann",
            scale: SpectrumScale::Linear,
            f_max: 60.0,
            lines: &[(11.97, "f_m"), (23.94, "2f_m"), (400.0, "far")],
            sidebands: &[11.8, 12.1],
        };
        let files = plot_spectrum(
            &dir.path().join("spectrum"),
            "Spectrum of x_signal",
            &freqs,
            &amps,
            &marks,
        )
        .unwrap();
        let svg = check_files(&files);
        for label in [
            "Frequency [Hz]",
            // The largest line, 0.9991e-6 m, reads in nanometres.
            "Amplitude [nm], Hann window",
            "f_m",
            "2f_m",
            "dotted: sidebands",
        ] {
            assert!(svg.contains(label), "SVG lacks {label}");
        }
        assert!(!svg.contains(">far<"), "a marker beyond f_max was drawn");
        let db = SpectrumMarks {
            scale: SpectrumScale::Db,
            sidebands: &[],
            ..marks
        };
        let files = plot_spectrum(&dir.path().join("db"), "dB", &freqs, &amps, &db).unwrap();
        let svg = check_files(&files);
        assert!(
            svg.contains("Amplitude [dB re 999.1 nm], Hann window"),
            "dB axis label"
        );
        assert!(!svg.contains("dotted: sidebands"));
    }

    #[test]
    fn trends_overlay_published_values_with_the_line_they_belong_to() {
        let dir = tempfile::tempdir().unwrap();
        let lines = vec![("case 1".to_string(), vec![(0.0, 1e-6), (0.5, 1.4e-6)])];
        let published = vec![(
            0,
            "case 1, thesis".to_string(),
            vec![(0.0, 1.02e-6), (0.5, 1.35e-6)],
        )];
        let files = plot_trends_with_reference(
            &dir.path().join("trend"),
            "RMS",
            "crack",
            &lines,
            &published,
            "RMS [m]",
        )
        .unwrap();
        let svg = check_files(&files);
        for label in ["case 1", "case 1, thesis", "RMS [\u{b5}m]"] {
            assert!(svg.contains(label), "SVG lacks {label}");
        }
        // A reference for a line that does not exist is left out, not an error.
        let stray = vec![(3, "case 9, thesis".to_string(), vec![(0.0, 1.0)])];
        let files = plot_trends_with_reference(
            &dir.path().join("stray"),
            "RMS",
            "crack",
            &lines,
            &stray,
            "RMS [m]",
        )
        .unwrap();
        assert!(!check_files(&files).contains("case 9"));
    }

    #[test]
    fn trends_have_a_legend() {
        let dir = tempfile::tempdir().unwrap();
        let lines = vec![
            (
                "Case 1".to_string(),
                vec![(0.5, 2.0), (0.0, 1.0), (0.25, 1.5)],
            ),
            (
                "Case 8".to_string(),
                vec![(0.0, 1.2), (0.25, f64::NAN), (0.5, 2.4)],
            ),
        ];
        let files = plot_trends(
            &dir.path().join("trend"),
            "RMS vs crack level",
            "Crack level [-]",
            &lines,
            "RMS [m]",
        )
        .unwrap();
        let svg = check_files(&files);
        for label in ["Crack level [-]", "RMS [m]", "Case 1", "Case 8"] {
            assert!(svg.contains(label), "SVG lacks {label}");
        }
    }

    #[test]
    fn tables_stack_panels_and_overlay_lines() {
        let dir = tempfile::tempdir().unwrap();
        let x: Vec<f64> = (0..200).map(|i| i as f64 / 199.0).collect();
        let healthy: Vec<f64> = x.iter().map(|x| 4e8 + 1e8 * (x * 7.0).sin()).collect();
        let cracked: Vec<f64> = healthy.iter().map(|k| 0.8 * k).collect();
        let files = plot_tables(
            &dir.path().join("stiffness"),
            "Mesh stiffness",
            &x,
            "Mesh cycle [-]",
            &[
                TablePanel {
                    y_label: "k_sp [N/m]",
                    lines: &[("healthy", &healthy), ("cracked", &cracked)],
                    spans: &[(0.2, 0.3)],
                },
                TablePanel {
                    y_label: "k_rp [N/m]",
                    lines: &[("healthy", &healthy)],
                    spans: &[],
                },
            ],
        )
        .unwrap();
        let svg = check_files(&files);
        for label in [
            "Mesh cycle [-]",
            "k_sp [MN/m]",
            "k_rp [MN/m]",
            "cracked",
            SPAN_NOTE,
        ] {
            assert!(svg.contains(label), "SVG lacks {label}");
        }
    }

    #[test]
    fn bad_data_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("bad");
        let t = [0.0, 1.0, 2.0];
        let nan = [f64::NAN; 3];
        let short = [1.0, 2.0];
        let empty: [(&str, &str, &[f64]); 0] = [];
        assert!(matches!(
            plot_time_series(&stem, "t", &t, &empty),
            Err(PlotError::Empty(_))
        ));
        assert!(matches!(
            plot_time_series(&stem, "t", &t, &[("x", "m", &nan)]),
            Err(PlotError::Empty(_))
        ));
        assert!(matches!(
            plot_time_series(&stem, "t", &t, &[("x", "m", &short)]),
            Err(PlotError::LengthMismatch { .. })
        ));
        assert!(matches!(
            plot_spectrum(
                &stem,
                "s",
                &[],
                &[],
                &SpectrumMarks {
                    unit: "m",
                    window: "Hann",
                    scale: SpectrumScale::Linear,
                    f_max: 10.0,
                    lines: &[],
                    sidebands: &[],
                }
            ),
            Err(PlotError::Empty(_))
        ));
        let no_lines: [(&str, Vec<(f64, f64)>); 0] = [];
        assert!(matches!(
            plot_trends(&stem, "r", "x", &no_lines, "y"),
            Err(PlotError::Empty(_))
        ));
        assert!(matches!(
            plot_tables(
                &stem,
                "k",
                &t,
                "x",
                &[TablePanel {
                    spans: &[],
                    y_label: "k",
                    lines: &[]
                }]
            ),
            Err(PlotError::Empty(_))
        ));
        let missing_dir = dir.path().join("no/such/dir/plot");
        assert!(matches!(
            plot_time_series(&missing_dir, "t", &t, &[("x", "m", &t)]),
            Err(PlotError::Draw { .. })
        ));
    }

    #[test]
    fn constant_series_still_plots() {
        let dir = tempfile::tempdir().unwrap();
        let t = [0.0, 1.0, 2.0];
        let files = plot_time_series(
            &dir.path().join("flat"),
            "flat",
            &t,
            &[("x", "m", &[0.0; 3])],
        )
        .unwrap();
        check_files(&files);
    }
}
