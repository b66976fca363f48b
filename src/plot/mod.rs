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

use data::{decimate, finite_runs, padded, span, tick_label};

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
}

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
                .map(|(name, y)| line(name, x, y))
                .collect::<Result<Vec<_>, _>>()?;
            Panel::new(p.y_label.to_string(), lines)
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

/// An amplitude spectrum from 0 to `f_max` Hz (all of it if `f_max` is not finite and
/// positive), amplitude in `unit`, with a labelled vertical dashed line at each marker
/// `(frequency, label)` that falls inside, e.g. the mesh frequency and its harmonics.
pub fn plot_spectrum(
    path_stem: &Path,
    title: &str,
    freqs: &[f64],
    amps: &[f64],
    unit: &str,
    markers: &[(f64, &str)],
    f_max: f64,
) -> Result<PlotFiles, PlotError> {
    let spectrum = line("the spectrum", freqs, amps)?;
    let f_max = if f_max.is_finite() && f_max > 0.0 {
        f_max
    } else {
        span(spectrum.points.iter().map(|p| p.0))
            .ok_or_else(|| PlotError::Empty("the spectrum has no finite frequencies".into()))?
            .1
    };
    let points: Vec<(f64, f64)> = spectrum
        .points
        .into_iter()
        .filter(|(f, a)| *f <= f_max && a.is_finite())
        .collect();
    let a_max = span(points.iter().map(|p| p.1))
        .ok_or_else(|| {
            PlotError::Empty(format!("the spectrum has no finite line below {f_max} Hz"))
        })?
        .1;
    let markers = markers
        .iter()
        .filter(|(f, _)| f.is_finite() && *f >= 0.0 && *f <= f_max)
        .map(|(f, label)| (*f, label.to_string()))
        .collect();
    render(
        path_stem,
        &SpectrumFigure {
            title,
            y_label: format!("Amplitude [{unit}]"),
            points,
            f_max,
            a_top: if a_max > 0.0 { 1.12 * a_max } else { 1.0 },
            markers,
        },
    )
}

/// Trends of an indicator (`y_label`) against a sweep variable (`x_label`, e.g. crack
/// level), one line with point markers per case and a legend. Each line's points are drawn
/// in order of x.
pub fn plot_trends<S: AsRef<str>>(
    path_stem: &Path,
    title: &str,
    x_label: &str,
    lines: &[(S, Vec<(f64, f64)>)],
    y_label: &str,
) -> Result<PlotFiles, PlotError> {
    if lines.is_empty() {
        return Err(PlotError::Empty("no trend lines".into()));
    }
    let lines = lines
        .iter()
        .map(|(label, points)| {
            let mut points = points.clone();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            Line {
                label: label.as_ref().to_string(),
                points,
            }
        })
        .collect();
    render(
        path_stem,
        &TrendFigure {
            title,
            x_label,
            panel: Panel::new(y_label.to_string(), lines)?,
        },
    )
}

/// One curve: legend label and points (possibly non-finite; drawn as finite runs).
struct Line {
    label: String,
    points: Vec<(f64, f64)>,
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
    })
}

/// One chart: its curves, y label and axis ranges (from the finite points).
struct Panel {
    y_label: String,
    lines: Vec<Line>,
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
        Ok(Panel {
            y_label,
            lines,
            x_range: padded(x, 0.0),
            y_range: padded(y, 0.05),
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
        let body = root.titled(self.title, ("sans-serif", 22))?;
        for (area, panel) in body
            .split_evenly((self.panels.len(), 1))
            .iter()
            .zip(&self.panels)
        {
            let legend = panel.lines.len() > 1;
            draw_chart(area, panel, panel.x_range, self.x_label, legend, false)?;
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
        let body = root.titled(self.title, ("sans-serif", 22))?;
        // Room for the markers at the ends.
        let x_range = padded(self.panel.x_range, 0.03);
        draw_chart(&body, &self.panel, x_range, self.x_label, true, true)
    }
}

/// An amplitude spectrum with labelled dashed markers.
struct SpectrumFigure<'a> {
    title: &'a str,
    y_label: String,
    points: Vec<(f64, f64)>,
    f_max: f64,
    a_top: f64,
    markers: Vec<(f64, String)>,
}

impl Figure for SpectrumFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (WIDTH, TITLE_HEIGHT + CHART_HEIGHT)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = root.titled(self.title, ("sans-serif", 22))?;
        let mut chart = chart_on(&body, (0.0, self.f_max), (0.0, self.a_top))?;
        configure_axes(&mut chart, "Frequency [Hz]", &self.y_label)?;
        let marker_style = RGBColor(110, 110, 110).stroke_width(1);
        for (f, label) in &self.markers {
            chart.draw_series(DashedLineSeries::new(
                vec![(*f, 0.0), (*f, self.a_top)],
                6,
                4,
                marker_style,
            ))?;
            chart.draw_series(std::iter::once(
                EmptyElement::at((*f, self.a_top))
                    + Text::new(label.clone(), (3, 2), ("sans-serif", 13)),
            ))?;
        }
        chart.draw_series(LineSeries::new(
            decimate(&self.points, 2 * WIDTH as usize),
            PALETTE[0].stroke_width(1),
        ))?;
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
    markers: bool,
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
    for (i, l) in panel.lines.iter().enumerate() {
        let style = PALETTE[i % PALETTE.len()].stroke_width(1);
        let point_size = if markers { 3 } else { 0 };
        for (k, run) in finite_runs(&l.points).enumerate() {
            let series =
                LineSeries::new(decimate(run, 2 * WIDTH as usize), style).point_size(point_size);
            let drawn = chart.draw_series(series)?;
            if legend && k == 0 {
                drawn
                    .label(l.label.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
        }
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
            "x_signal [m]",
            "y_signal [m]",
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
        let files = plot_spectrum(
            &dir.path().join("spectrum"),
            "Spectrum of x_signal",
            &freqs,
            &amps,
            "m",
            &[(11.97, "f_m"), (23.94, "2f_m"), (400.0, "far")],
            60.0,
        )
        .unwrap();
        let svg = check_files(&files);
        for label in ["Frequency [Hz]", "Amplitude [m]", "f_m", "2f_m"] {
            assert!(svg.contains(label), "SVG lacks {label}");
        }
        assert!(!svg.contains(">far<"), "a marker beyond f_max was drawn");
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
                },
                TablePanel {
                    y_label: "k_rp [N/m]",
                    lines: &[("healthy", &healthy)],
                },
            ],
        )
        .unwrap();
        let svg = check_files(&files);
        for label in ["Mesh cycle [-]", "k_sp [N/m]", "k_rp [N/m]", "cracked"] {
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
            plot_spectrum(&stem, "s", &[], &[], "m", &[], 10.0),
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
