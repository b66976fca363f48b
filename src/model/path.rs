//! Transmission-path weights: how strongly a vibration source moving past a fixed sensor
//! (a gear turning with a frame, seen by a transducer on the housing) reaches it, as a
//! function of its angle from the sensor. The language's `hann_path` and `decay_path`
//! (docs/signals.md) are these formulas, built into the expression graph by `assemble`.
//!
//! * Hann window (the planet-pass window of McFadden and Smith 1985, "An explanation
//!   for the asymmetry of the modulation sidebands about the tooth meshing frequency in
//!   epicyclic gear vibration"; also Inalpolat and Kahraman 2009): with the angle
//!   wrapped to (-pi, pi], `w(theta) = (1 + cos(2 pi min(|theta|, width/2) / width)) / 2`:
//!   1 at the sensor, 0 beyond half the window width on either side, continuous with a
//!   continuous slope.
//! * Exponential attenuation with the angular distance along the path:
//!   `w(theta) = exp(-|theta| / decay)`, with the angle wrapped to (-pi, pi].

/// An angle wrapped to (-pi, pi]: `atan2(sin theta, cos theta)`, as the graph computes it.
pub fn wrap_angle(theta: f64) -> f64 {
    theta.sin().atan2(theta.cos())
}

/// The Hann-window path weight of a source at `theta` (rad) from the sensor, for a window
/// `width` (rad) wide: 1 at the sensor, 0 when `|wrap(theta)| >= width / 2`.
pub fn hann_path(theta: f64, width: f64) -> f64 {
    let u = wrap_angle(theta).abs().min(width / 2.0);
    0.5 * (1.0 + (2.0 * std::f64::consts::PI * u / width).cos())
}

/// The attenuation path weight `exp(-|wrap(theta)| / decay)` of a source at `theta` (rad)
/// from the sensor, `decay` (rad) the angle over which it falls by a factor e.
pub fn decay_path(theta: f64, decay: f64) -> f64 {
    (-wrap_angle(theta).abs() / decay).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn hann_window_values() {
        let w = PI / 2.0;
        assert_eq!(hann_path(0.0, w), 1.0);
        // A quarter of the width away: cos(pi/2) = 0, so one half.
        assert!((hann_path(w / 4.0, w) - 0.5).abs() < 1e-15);
        assert!((hann_path(-w / 4.0, w) - 0.5).abs() < 1e-15);
        assert!(hann_path(w / 2.0, w).abs() < 1e-15);
        assert_eq!(hann_path(PI, w), 0.0);
        // One turn later the source is back at the sensor.
        assert!((hann_path(2.0 * PI + 0.1, w) - hann_path(0.1, w)).abs() < 1e-12);
    }

    #[test]
    fn decay_values() {
        assert_eq!(decay_path(0.0, 1.0), 1.0);
        assert!((decay_path(0.5, 0.5) - (-1f64).exp()).abs() < 1e-15);
        assert!((decay_path(-0.5, 0.5) - (-1f64).exp()).abs() < 1e-15);
        // The short way round: 350 degrees is 10 degrees away.
        let ten = 10f64.to_radians();
        assert!((decay_path(2.0 * PI - ten, 1.0) - (-ten).exp()).abs() < 1e-12);
    }
}
