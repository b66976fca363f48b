//! Mode-shape figures: each mode's shape mapped back onto the model's bodies (their
//! places in the plane, x, y and rotation from the coordinates they own) and drawn with
//! [`crate::plot::plot_mode_shape`].

use super::{LinearModel, ModalAnalysis};
use crate::model::Coord;
use crate::plot::{plot_mode_shape, ShapeBody};
use std::path::Path;

/// Radius drawn for a body without a base radius, as a fraction of the model's extent.
const DEFAULT_RADIUS_FRACTION: f64 = 0.08;

/// The bodies of `lm` with their share of one mode shape (one value per coordinate); a
/// body with no coordinate in the shape is drawn at rest.
pub fn body_shapes(lm: &LinearModel, shape: &[f64]) -> Vec<ShapeBody> {
    let bodies = &lm.model.bodies;
    let extent = bodies
        .iter()
        .map(|b| b.position[0].hypot(b.position[1]) + b.base_radius.unwrap_or(0.0))
        .fold(0.0_f64, f64::max)
        .max(1e-2);
    let mut out: Vec<ShapeBody> = bodies
        .iter()
        .map(|b| ShapeBody {
            name: b.name.clone(),
            position: b.position,
            radius: b
                .base_radius
                .filter(|r| *r > 0.0)
                .unwrap_or(DEFAULT_RADIUS_FRACTION * extent),
            displacement: [0.0, 0.0],
            rotation: 0.0,
        })
        .collect();
    for (coord, value) in lm.coords.iter().zip(shape) {
        for &(body, kind) in &coord.members {
            let Some(b) = out.get_mut(body) else { continue };
            match kind {
                Coord::X => b.displacement[0] = *value,
                Coord::Y => b.displacement[1] = *value,
                Coord::Rot => b.rotation = *value,
            }
        }
    }
    out
}

/// Draws the first `count` non-rigid modes to `dir/mode_<k>.png` and `.svg`; returns how
/// many were drawn.
pub fn plot_mode_shapes(
    dir: &Path,
    lm: &LinearModel,
    analysis: &ModalAnalysis,
    count: usize,
) -> Result<usize, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut drawn = 0;
    for m in analysis.modes.iter().filter(|m| !m.rigid).take(count) {
        let title = format!(
            "Mode {}: {:.1} Hz, {} (multiplicity {})",
            m.index,
            m.frequency_hz,
            m.kind.name(),
            m.multiplicity
        );
        let bodies = body_shapes(lm, &m.shape);
        plot_mode_shape(&dir.join(format!("mode_{}", m.index)), &title, &bodies)
            .map_err(|e| format!("mode {} shape plot: {e}", m.index))?;
        drawn += 1;
    }
    Ok(drawn)
}
