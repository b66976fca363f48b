//! Measurement noise added to sampled signals after the integration, so it never changes
//! the dynamics: Gaussian, white or limited to a frequency band, at a stated
//! signal-to-noise ratio or an absolute RMS level, and seeded, so a seed gives the same
//! samples on every machine (ChaCha8).
//!
//! Each signal `j` of a run draws from its own stream (`ChaCha8Rng` seeded with the
//! seed, stream `j`), so adding an output does not change the noise of the others. The
//! drawn record is scaled so that its RMS is exactly the stated level: for an SNR of
//! `d` dB, `rms(noise) = std(signal) / 10^(d / 20)` (the signal's fluctuation, its mean
//! removed, against the noise). Band-limited noise is white noise with every FFT line
//! outside `[low, high]` set to zero, before the scaling.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rustfft::{num_complex::Complex, FftPlanner};

/// How loud the noise is.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum NoiseLevel {
    /// Signal-to-noise ratio in dB: 20 log10(std(signal) / rms(noise)).
    SnrDb(f64),
    /// Absolute RMS of the noise, in each signal's own (SI) unit.
    Rms(f64),
}

/// Measurement noise for every sampled signal of a run.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Noise {
    /// Its level.
    pub level: NoiseLevel,
    /// The band `(low, high)` in Hz it is limited to; None for white noise.
    pub band: Option<(f64, f64)>,
    /// The seed of its generator.
    pub seed: u64,
}

impl Noise {
    /// Adds noise to each signal sampled at `rate` Hz (signal `j` from stream `j`).
    pub fn apply(&self, signals: &mut [Vec<f64>], rate: f64) {
        for (j, x) in signals.iter_mut().enumerate() {
            let e = self.record(j as u64, x, rate);
            for (v, n) in x.iter_mut().zip(e) {
                *v += n;
            }
        }
    }

    /// The noise record of signal `x`, drawn from stream `stream`.
    pub fn record(&self, stream: u64, x: &[f64], rate: f64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(stream);
        let mut e: Vec<f64> = (0..x.len())
            .map(|_| StandardNormal.sample(&mut rng))
            .collect();
        if let Some((low, high)) = self.band {
            band_limit(&mut e, rate, low, high);
        }
        let target = match self.level {
            NoiseLevel::Rms(r) => r,
            NoiseLevel::SnrDb(d) => std_dev(x) / 10f64.powf(d / 20.0),
        };
        let have = (e.iter().map(|v| v * v).sum::<f64>() / e.len().max(1) as f64).sqrt();
        let k = if have > 0.0 { target / have } else { 0.0 };
        e.iter_mut().for_each(|v| *v *= k);
        e
    }
}

/// The population standard deviation of `x` (0 when empty).
fn std_dev(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let n = x.len() as f64;
    let mu = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / n).sqrt()
}

/// Zeroes every FFT line of `x` (sampled at `rate`) outside `[low, high]` Hz.
fn band_limit(x: &mut [f64], rate: f64, low: f64, high: f64) {
    let n = x.len();
    if n == 0 {
        return;
    }
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    let mut planner = FftPlanner::new();
    planner.plan_fft_forward(n).process(&mut buf);
    for (k, c) in buf.iter_mut().enumerate() {
        // Line k and its mirror n - k share the frequency min(k, n - k) rate / n.
        let f = k.min(n - k) as f64 * rate / n as f64;
        if f < low || f > high {
            *c = Complex::new(0.0, 0.0);
        }
    }
    planner.plan_fft_inverse(n).process(&mut buf);
    for (v, c) in x.iter_mut().zip(&buf) {
        *v = c.re / n as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::{rms, Spectrum, Window};

    fn tone(n: usize, rate: f64) -> Vec<f64> {
        (0..n)
            .map(|j| 1.0 + 2.0 * (2.0 * std::f64::consts::PI * 50.0 * j as f64 / rate).sin())
            .collect()
    }

    #[test]
    fn the_same_seed_gives_the_same_samples_and_another_does_not() {
        let noise = Noise {
            level: NoiseLevel::Rms(0.1),
            band: None,
            seed: 1,
        };
        let (mut a, mut b) = (vec![tone(1000, 1e3)], vec![tone(1000, 1e3)]);
        noise.apply(&mut a, 1e3);
        noise.apply(&mut b, 1e3);
        assert_eq!(a, b);
        let mut c = vec![tone(1000, 1e3)];
        Noise { seed: 2, ..noise }.apply(&mut c, 1e3);
        assert_ne!(a, c);
        // Two signals draw from different streams.
        let mut two = vec![vec![0.0; 100], vec![0.0; 100]];
        noise.apply(&mut two, 1e3);
        assert_ne!(two[0], two[1]);
    }

    #[test]
    fn snr_and_absolute_levels_are_met() {
        let x = tone(10_000, 1e4);
        let noise = Noise {
            level: NoiseLevel::SnrDb(20.0),
            band: None,
            seed: 3,
        };
        let e = noise.record(0, &x, 1e4);
        // std of the tone is 2 / sqrt(2); at 20 dB the noise RMS is a tenth of it.
        let snr = 20.0 * (std_dev(&x) / rms(&e)).log10();
        assert!((snr - 20.0).abs() < 1e-9, "{snr}");
        assert!((rms(&e) - 2f64.sqrt() / 10.0).abs() < 1e-9);
        let abs = Noise {
            level: NoiseLevel::Rms(0.25),
            ..noise
        };
        assert!((rms(&abs.record(0, &x, 1e4)) - 0.25).abs() < 1e-12);
        // Zero-mean Gaussian: its mean is within a few standard errors of 0.
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        assert!(mean.abs() < 5.0 * rms(&e) / 100.0, "{mean}");
    }

    #[test]
    fn band_limited_noise_has_no_power_outside_its_band() {
        let rate = 1e4;
        let x = tone(8192, rate);
        let noise = Noise {
            level: NoiseLevel::Rms(1.0),
            band: Some((1000.0, 2000.0)),
            seed: 4,
        };
        let e = noise.record(0, &x, rate);
        let s = Spectrum::compute(&e, rate, Window::Rectangular);
        let (mut inside, mut outside) = (0.0, 0.0);
        for (f, a) in s.freqs.iter().zip(&s.amps) {
            if (1000.0..=2000.0).contains(f) {
                inside += a * a;
            } else {
                outside += a * a;
            }
        }
        assert!(outside < 1e-20 * inside, "{outside} against {inside}");
        assert!((rms(&e) - 1.0).abs() < 1e-12);
    }
}
