//! Figures of the linear analysis: a stability chart over a two-parameter grid (the
//! largest Floquet exponent as a colour map, the instability tongues in red) and mode
//! shapes (each body a circle at its place in the plane, its displacement an arrow, its
//! rotation an arc at the rim).

use super::{
    chart_on, configure_axes, ensure_font, render, title_size, DrawResult, Figure, PlotError,
};
use super::{PlotFiles, CHART_HEIGHT, PALETTE, TITLE_HEIGHT, WIDTH};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A stability chart's data: the grid's axes and the largest exponent at every point
/// (`values[i][j]` at `x[i]`, `y[j]`; NaN where the analysis failed).
#[derive(Clone, Debug)]
pub struct StabilityMap<'a> {
    /// Title of the figure.
    pub title: &'a str,
    /// The first axis: label (quantity and unit) and values.
    pub x: (&'a str, &'a [f64]),
    /// The second axis: label and values.
    pub y: (&'a str, &'a [f64]),
    /// Largest Floquet exponent (1/s) at each point, row per x value.
    pub values: &'a [Vec<f64>],
    /// Exponents within this of 0 count as neutral, 1/s (the analysis's resolution).
    pub tolerance: f64,
}

/// Draws a stability chart to `<stem>.png` and `<stem>.svg`: a cell per grid point,
/// blue shades where every solution decays (darker: faster), red shades where one grows
/// (darker: faster), white where the largest exponent is neutral, grey where the analysis
/// failed.
pub fn plot_stability_map(stem: &Path, map: &StabilityMap<'_>) -> Result<PlotFiles, PlotError> {
    if map.x.1.is_empty() || map.y.1.is_empty() {
        return Err(PlotError::Empty(
            "a stability chart needs two axes with values".into(),
        ));
    }
    if map.values.len() != map.x.1.len() {
        return Err(PlotError::LengthMismatch {
            what: "stability chart rows".into(),
            got: map.values.len(),
            expected: map.x.1.len(),
        });
    }
    if let Some(row) = map.values.iter().find(|r| r.len() != map.y.1.len()) {
        return Err(PlotError::LengthMismatch {
            what: "a stability chart row".into(),
            got: row.len(),
            expected: map.y.1.len(),
        });
    }
    ensure_font()?;
    render(stem, &MapFigure { map })
}

struct MapFigure<'a, 'b> {
    map: &'a StabilityMap<'b>,
}

/// Cell edges around grid values: midpoints between neighbours, half a step beyond the
/// ends (a single value gets a unit-width cell).
fn edges(v: &[f64]) -> Vec<f64> {
    if v.len() == 1 {
        return vec![v[0] - 0.5, v[0] + 0.5];
    }
    let mut e = Vec::with_capacity(v.len() + 1);
    e.push(v[0] - 0.5 * (v[1] - v[0]));
    for w in v.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    let k = v.len() - 1;
    e.push(v[k] + 0.5 * (v[k] - v[k - 1]));
    e
}

/// The colour of an exponent on a scale where `top` is the largest magnitude.
fn shade(value: f64, tolerance: f64, top: f64) -> RGBColor {
    if !value.is_finite() {
        return RGBColor(170, 170, 170);
    }
    if value.abs() <= tolerance || top <= 0.0 {
        return WHITE;
    }
    let s = (value.abs() / top).clamp(0.0, 1.0).sqrt();
    let mix = |a: u8| (255.0 - s * (255.0 - a as f64)).round() as u8;
    if value > 0.0 {
        RGBColor(mix(178), mix(24), mix(43))
    } else {
        RGBColor(mix(33), mix(102), mix(172))
    }
}

impl Figure for MapFigure<'_, '_> {
    fn size(&self) -> (u32, u32) {
        (WIDTH, TITLE_HEIGHT + CHART_HEIGHT)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let m = self.map;
        let body = root.titled(m.title, ("sans-serif", 22))?;
        let (xe, ye) = (edges(m.x.1), edges(m.y.1));
        let x_range = (xe[0].min(xe[xe.len() - 1]), xe[0].max(xe[xe.len() - 1]));
        let y_range = (ye[0].min(ye[ye.len() - 1]), ye[0].max(ye[ye.len() - 1]));
        let mut chart = chart_on(&body, x_range, y_range)?;
        configure_axes(&mut chart, m.x.0, m.y.0)?;
        let top = m
            .values
            .iter()
            .flatten()
            .filter(|v| v.is_finite())
            .fold(0.0_f64, |a, v| a.max(v.abs()));
        for (i, row) in m.values.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                let colour = shade(v, m.tolerance, top);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(xe[i], ye[j]), (xe[i + 1], ye[j + 1])],
                    colour.filled(),
                )))?;
            }
        }
        let legend = [
            (shade(top, m.tolerance, top), "growing".to_string()),
            (
                shade(-top, m.tolerance, top),
                format!("decaying (darkest: |exponent| {top:.3e} 1/s)"),
            ),
            (WHITE, "neutral".to_string()),
            (RGBColor(170, 170, 170), "analysis failed".to_string()),
        ];
        for (colour, label) in legend {
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                .label(label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.filled())
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()?;
        Ok(())
    }
}

/// One body of a mode-shape figure: where it sits, how big it is drawn, and its
/// displacement in the mode (x, y in metres; rotation in radians).
#[derive(Clone, Debug)]
pub struct ShapeBody {
    /// The body's name.
    pub name: String,
    /// Centre in the plane, m.
    pub position: [f64; 2],
    /// Radius drawn, m.
    pub radius: f64,
    /// Modal displacement [x, y], any common scale.
    pub displacement: [f64; 2],
    /// Modal rotation, same scale as the displacement divided by a length (rad).
    pub rotation: f64,
}

/// Draws one mode shape to `<stem>.png` and `<stem>.svg`: bodies as circles, the
/// largest displacement arrow scaled to a fifth of the picture's size, rotations as
/// arcs at the rim (angle proportional to the rotation times the radius on the same
/// scale).
pub fn plot_mode_shape(
    stem: &Path,
    title: &str,
    bodies: &[ShapeBody],
) -> Result<PlotFiles, PlotError> {
    let finite = bodies.iter().all(|b| {
        b.position
            .iter()
            .chain(&b.displacement)
            .all(|v| v.is_finite())
            && b.radius.is_finite()
            && b.rotation.is_finite()
    });
    if bodies.is_empty() || !finite {
        return Err(PlotError::Empty(format!(
            "mode shape '{title}' has no finite bodies"
        )));
    }
    ensure_font()?;
    render(stem, &ShapeFigure { title, bodies })
}

struct ShapeFigure<'a> {
    title: &'a str,
    bodies: &'a [ShapeBody],
}

impl Figure for ShapeFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (WIDTH, TITLE_HEIGHT + WIDTH * 3 / 4)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = root.titled(self.title, ("sans-serif", title_size(self.title)))?;
        let extent = self
            .bodies
            .iter()
            .map(|b| b.position[0].abs().max(b.position[1].abs()) + b.radius)
            .fold(0.0_f64, f64::max)
            .max(1e-3);
        // Square axes: the drawing area is 4:3, so x spans 4/3 of y.
        let half = 1.15 * extent;
        let mut chart = chart_on(&body, (-half * 4.0 / 3.0, half * 4.0 / 3.0), (-half, half))?;
        configure_axes(&mut chart, "x [m]", "y [m]")?;
        let largest = self
            .bodies
            .iter()
            .map(|b| {
                b.displacement[0]
                    .hypot(b.displacement[1])
                    .max((b.rotation * b.radius).abs())
            })
            .fold(0.0_f64, f64::max);
        let scale = if largest > 0.0 {
            0.2 * extent / largest
        } else {
            0.0
        };
        for (i, b) in self.bodies.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            let outline: Vec<(f64, f64)> = (0..=72)
                .map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / 72.0;
                    (
                        b.position[0] + b.radius * a.cos(),
                        b.position[1] + b.radius * a.sin(),
                    )
                })
                .collect();
            chart.draw_series(LineSeries::new(
                outline,
                RGBColor(120, 120, 120).stroke_width(1),
            ))?;
            let (x0, y0) = (b.position[0], b.position[1]);
            let (dx, dy) = (scale * b.displacement[0], scale * b.displacement[1]);
            if dx.hypot(dy) > 1e-3 * extent {
                chart.draw_series(arrow((x0, y0), (x0 + dx, y0 + dy), extent, colour))?;
            }
            // The rotation: an arc at the rim, its length the rim's modal travel.
            let sweep = scale * b.rotation;
            if (sweep * b.radius).abs() > 1e-3 * extent {
                let arc: Vec<(f64, f64)> = (0..=24)
                    .map(|k| {
                        let a = std::f64::consts::FRAC_PI_2 + sweep * k as f64 / 24.0;
                        (x0 + 0.8 * b.radius * a.cos(), y0 + 0.8 * b.radius * a.sin())
                    })
                    .collect();
                chart.draw_series(LineSeries::new(arc, colour.stroke_width(3)))?;
            }
            chart.draw_series(std::iter::once(
                EmptyElement::at((x0, y0 - 0.35 * b.radius))
                    + Text::new(b.name.clone(), (-20, 0), ("sans-serif", 12)),
            ))?;
        }
        Ok(())
    }
}

/// An arrow from `a` to `b` (shaft and two head strokes).
fn arrow(
    a: (f64, f64),
    b: (f64, f64),
    extent: f64,
    colour: RGBColor,
) -> Vec<PathElement<(f64, f64)>> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy);
    let head = (0.04 * extent).min(0.4 * len);
    let (ux, uy) = (dx / len, dy / len);
    let side = |s: f64| {
        let (c, n) = (0.866, 0.5 * s);
        (
            b.0 - head * (c * ux - n * uy),
            b.1 - head * (c * uy + n * ux),
        )
    };
    let style = colour.stroke_width(2);
    vec![
        PathElement::new(vec![a, b], style),
        PathElement::new(vec![side(1.0), b, side(-1.0)], style),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stability_map_draws_every_cell_and_rejects_ragged_rows() {
        let dir = tempfile::tempdir().unwrap();
        let x = [1.0, 2.0, 3.0];
        let y = [10.0, 20.0];
        let values = vec![vec![-1.0, 0.0], vec![2.0, f64::NAN], vec![-0.5, 1.0]];
        let files = plot_stability_map(
            &dir.path().join("chart"),
            &StabilityMap {
                title: "Stability chart",
                x: ("speed [rpm]", &x),
                y: ("damping [N s/m]", &y),
                values: &values,
                tolerance: 1e-6,
            },
        )
        .unwrap();
        let svg = std::fs::read_to_string(&files.svg).unwrap();
        assert!(svg.contains("speed [rpm]") && svg.contains("growing"));
        let ragged = vec![vec![-1.0], vec![2.0, 1.0], vec![0.0, 0.0]];
        let err = plot_stability_map(
            &dir.path().join("bad"),
            &StabilityMap {
                title: "t",
                x: ("a", &x),
                y: ("b", &y),
                values: &ragged,
                tolerance: 0.0,
            },
        )
        .unwrap_err();
        assert!(matches!(err, PlotError::LengthMismatch { .. }), "{err}");
    }

    #[test]
    fn cell_edges_bracket_the_values() {
        assert_eq!(edges(&[1.0, 2.0, 4.0]), vec![0.5, 1.5, 3.0, 5.0]);
        assert_eq!(edges(&[3.0]), vec![2.5, 3.5]);
    }

    #[test]
    fn mode_shape_draws_bodies_and_refuses_nan() {
        let dir = tempfile::tempdir().unwrap();
        let bodies = vec![
            ShapeBody {
                name: "a".into(),
                position: [0.0, 0.0],
                radius: 0.03,
                displacement: [1.0, 0.0],
                rotation: 0.0,
            },
            ShapeBody {
                name: "b".into(),
                position: [0.08, 0.0],
                radius: 0.05,
                displacement: [0.0, 0.5],
                rotation: 10.0,
            },
        ];
        let files = plot_mode_shape(&dir.path().join("mode"), "Mode 1", &bodies).unwrap();
        assert!(std::fs::metadata(&files.png).unwrap().len() > 0);
        let mut bad = bodies.clone();
        bad[0].displacement[0] = f64::NAN;
        assert!(plot_mode_shape(&dir.path().join("bad"), "Mode 1", &bad).is_err());
    }
}
