//! Gear condition indicators from the time-synchronous average, with their published
//! definitions (as collected in P. D. Samuel and D. J. Pines, "A review of vibration-based
//! techniques for helicopter transmission diagnostics", J. Sound Vib. 282, 2005):
//!
//! * **TSA** (time-synchronous average): the signal resampled to `M` points per
//!   revolution of a reference (linear interpolation) and averaged over the `R` whole
//!   revolutions of the record; components not synchronous with the revolution average
//!   out.
//! * **Orders**: line `k` of the TSA's spectrum is `k` times the revolution frequency.
//!   The mesh sits at order `Z` (the mesh frequency over the revolution frequency), its
//!   harmonics at `h Z`. Amplitudes are single-sided: `2 |X_k| / M`.
//! * **Regular signal** (Stewart 1977): the shaft orders 1 and 2 and every mesh harmonic
//!   `h Z`. The **residual signal** is the TSA without its mean and regular signal; the
//!   **difference signal** is the residual without the first-order sidebands
//!   `h Z +- 1` as well.
//! * **FM0** (Stewart 1977): peak-to-peak of the TSA over the sum of the mesh-harmonic
//!   amplitudes.
//! * **FM4** (Stewart 1977): the kurtosis of the difference signal d,
//!   `N sum (d - mean d)^4 / (sum (d - mean d)^2)^2`.
//! * **M6A** (Martin 1989): `N^2 sum (d - mean d)^6 / (sum (d - mean d)^2)^3`.
//! * **NA4** (Zakrajsek, Townsend and Decker 1993): the residual's fourth moment over the
//!   square of its variance averaged over the records of the run so far,
//!   `N sum (r - mean r)^4 / ((1/M) sum_j sum_i (r_ij - mean r_j)^2)^2`; for a single
//!   record it is the residual's kurtosis. [`na4`] takes the earlier records' variances.
//! * **SER** (sideband energy ratio, GE Bently Nevada): the sum of the amplitudes of the
//!   first six sidebands on each side of the mesh order, `Z +- j`, over the amplitude at
//!   `Z`, read here on the TSA's order spectrum (exact lines, no leakage).
//!
//! A record shorter than one revolution, or a mesh frequency that is not a whole order
//! of the revolution, gives NaN for every indicator.

use rustfft::{num_complex::Complex, FftPlanner};

/// How many sidebands on each side the sideband energy ratio adds.
const SER_SIDEBANDS: usize = 6;
/// The shaft orders the regular signal removes (the fundamental and its first harmonic).
const SHAFT_ORDERS: [usize; 2] = [1, 2];

/// The time-synchronous average of `x` (sampled at `rate` Hz) over whole revolutions at
/// `revolution_frequency` Hz, `points` samples per revolution; empty when the record
/// holds no whole revolution. Returns the average and the number of revolutions.
pub fn tsa(x: &[f64], rate: f64, revolution_frequency: f64, points: usize) -> (Vec<f64>, usize) {
    let positive = |v: f64| v > 0.0 && v.is_finite();
    if x.len() < 2 || !positive(rate) || !positive(revolution_frequency) || points == 0 {
        return (Vec::new(), 0);
    }
    let duration = (x.len() - 1) as f64 / rate;
    let revolutions = (duration * revolution_frequency + 1e-9).floor() as usize;
    if revolutions == 0 {
        return (Vec::new(), 0);
    }
    let mut avg = vec![0.0; points];
    for r in 0..revolutions {
        for (k, a) in avg.iter_mut().enumerate() {
            let t = (r as f64 + k as f64 / points as f64) / revolution_frequency;
            *a += interpolate(x, t * rate);
        }
    }
    avg.iter_mut().for_each(|a| *a /= revolutions as f64);
    (avg, revolutions)
}

/// `x` at fractional sample index `s` by linear interpolation (clamped to the record).
fn interpolate(x: &[f64], s: f64) -> f64 {
    let i = (s.floor().max(0.0) as usize).min(x.len() - 1);
    let frac = s - i as f64;
    if i + 1 >= x.len() || frac <= 1e-12 {
        return x[i];
    }
    x[i] * (1.0 - frac) + x[i + 1] * frac
}

/// The complex spectrum of one revolution (the TSA).
fn order_spectrum(x: &[f64]) -> Vec<Complex<f64>> {
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    FftPlanner::new()
        .plan_fft_forward(buf.len())
        .process(&mut buf);
    buf
}

/// Single-sided amplitude of order `k` of a revolution's spectrum of `n` points (0 past
/// the Nyquist order).
fn order_amplitude(spec: &[Complex<f64>], k: usize) -> f64 {
    let n = spec.len();
    if k == 0 || 2 * k > n {
        return 0.0;
    }
    let c = if 2 * k == n { 1.0 } else { 2.0 };
    c * spec[k].norm() / n as f64
}

/// The revolution without its mean and the orders `remove(k)` selects (and their mirror
/// lines), back in the time domain.
fn without_orders(spec: &[Complex<f64>], remove: impl Fn(usize) -> bool) -> Vec<f64> {
    let n = spec.len();
    let mut buf: Vec<Complex<f64>> = spec
        .iter()
        .enumerate()
        .map(|(k, &c)| {
            let order = k.min(n - k);
            if order == 0 || remove(order) {
                Complex::new(0.0, 0.0)
            } else {
                c
            }
        })
        .collect();
    FftPlanner::new().plan_fft_inverse(n).process(&mut buf);
    buf.iter().map(|c| c.re / n as f64).collect()
}

/// The residual signal of a TSA whose mesh is at order `mesh_order`: the mean, the shaft
/// orders 1 and 2 and every mesh harmonic removed.
pub fn residual(tsa: &[f64], mesh_order: usize) -> Vec<f64> {
    let spec = order_spectrum(tsa);
    without_orders(&spec, |k| regular_order(k, mesh_order))
}

/// The difference signal: the residual without the first-order sidebands `h Z +- 1` too.
pub fn difference(tsa: &[f64], mesh_order: usize) -> Vec<f64> {
    let spec = order_spectrum(tsa);
    without_orders(&spec, |k| {
        regular_order(k, mesh_order)
            || (mesh_order > 0
                && [k + 1, k.saturating_sub(1)]
                    .iter()
                    .any(|&m| m > 0 && m.is_multiple_of(mesh_order)))
    })
}

/// Whether order `k` belongs to the regular signal (a shaft order or a mesh harmonic).
fn regular_order(k: usize, mesh_order: usize) -> bool {
    SHAFT_ORDERS.contains(&k) || (mesh_order > 0 && k.is_multiple_of(mesh_order))
}

/// The normalised `p`-th central moment `N^(p/2 - 1) sum (x - mean)^p / (sum (x -
/// mean)^2)^(p/2)`; NaN when empty or constant.
fn normalised_moment(x: &[f64], p: i32) -> f64 {
    let n = x.len() as f64;
    let mu = x.iter().sum::<f64>() / n;
    let m2: f64 = x.iter().map(|v| (v - mu).powi(2)).sum();
    let mp: f64 = x.iter().map(|v| (v - mu).powi(p)).sum();
    if x.is_empty() || m2 == 0.0 {
        return f64::NAN;
    }
    n.powi(p / 2 - 1) * mp / m2.powi(p / 2)
}

/// FM4: the kurtosis of the difference signal.
pub fn fm4(difference: &[f64]) -> f64 {
    normalised_moment(difference, 4)
}

/// M6A: the normalised sixth moment of the difference signal.
pub fn m6a(difference: &[f64]) -> f64 {
    normalised_moment(difference, 6)
}

/// NA4 of a residual `r`, with the variances (`sum (r - mean r)^2 / N`) of the earlier
/// records of the run; with none it is the kurtosis of `r`.
pub fn na4(r: &[f64], earlier_variances: &[f64]) -> f64 {
    let n = r.len() as f64;
    if r.is_empty() {
        return f64::NAN;
    }
    let mu = r.iter().sum::<f64>() / n;
    let var = r.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / n;
    let m4 = r.iter().map(|v| (v - mu).powi(4)).sum::<f64>() / n;
    let mean_var =
        (earlier_variances.iter().sum::<f64>() + var) / (earlier_variances.len() + 1) as f64;
    if mean_var == 0.0 {
        return f64::NAN;
    }
    m4 / (mean_var * mean_var)
}

/// FM0: peak-to-peak of the TSA over the sum of its mesh-harmonic amplitudes.
pub fn fm0(tsa: &[f64], mesh_order: usize) -> f64 {
    let spec = order_spectrum(tsa);
    let lines: f64 = (1..)
        .map(|h| h * mesh_order)
        .take_while(|&k| mesh_order > 0 && 2 * k <= tsa.len())
        .map(|k| order_amplitude(&spec, k))
        .sum();
    let (lo, hi) = tsa
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    if lines == 0.0 || tsa.is_empty() {
        return f64::NAN;
    }
    (hi - lo) / lines
}

/// SER: the first six sidebands on each side of the mesh order over the mesh line.
pub fn ser(tsa: &[f64], mesh_order: usize) -> f64 {
    let spec = order_spectrum(tsa);
    let mesh = order_amplitude(&spec, mesh_order);
    if mesh == 0.0 || mesh_order == 0 {
        return f64::NAN;
    }
    let sidebands: f64 = (1..=SER_SIDEBANDS)
        .map(|j| {
            order_amplitude(&spec, mesh_order + j)
                + mesh_order
                    .checked_sub(j)
                    .map_or(0.0, |k| order_amplitude(&spec, k))
        })
        .sum();
    sidebands / mesh
}

/// The TSA-based indicators of one signal, as written to `summary.json` and sweep tables.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct GearIndicators {
    /// Whole revolutions averaged.
    pub revolutions: usize,
    /// The revolution (reference) frequency, Hz.
    pub revolution_frequency: f64,
    /// The mesh order Z (mesh frequency over revolution frequency).
    pub mesh_order: usize,
    /// FM0.
    pub fm0: f64,
    /// FM4.
    pub fm4: f64,
    /// M6A.
    pub m6a: f64,
    /// NA4 of this record alone (the residual's kurtosis).
    pub na4: f64,
    /// Sideband energy ratio.
    pub ser: f64,
}

impl GearIndicators {
    /// Every indicator of `x` (sampled at `rate`) averaged over revolutions at
    /// `revolution_frequency` with the mesh at `mesh_frequency`; NaN when the record
    /// holds no whole revolution or the mesh is not a whole order (within 1e-6).
    pub fn compute(x: &[f64], rate: f64, revolution_frequency: f64, mesh_frequency: f64) -> Self {
        let order = mesh_frequency / revolution_frequency;
        let whole = order.round();
        let points = (rate / revolution_frequency).floor();
        let nan = GearIndicators {
            revolutions: 0,
            revolution_frequency,
            mesh_order: 0,
            fm0: f64::NAN,
            fm4: f64::NAN,
            m6a: f64::NAN,
            na4: f64::NAN,
            ser: f64::NAN,
        };
        let usable = whole >= 1.0 && (order - whole).abs() <= 1e-6 * whole && points >= 4.0 * whole;
        if !usable {
            return nan;
        }
        let z = whole as usize;
        let (avg, revolutions) = tsa(x, rate, revolution_frequency, points as usize);
        if revolutions == 0 {
            return nan;
        }
        let d = difference(&avg, z);
        GearIndicators {
            revolutions,
            revolution_frequency,
            mesh_order: z,
            fm0: fm0(&avg, z),
            fm4: fm4(&d),
            m6a: m6a(&d),
            na4: na4(&residual(&avg, z), &[]),
            ser: ser(&avg, z),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// `sum a_i cos(k_i theta)` over one revolution of `m` points.
    fn orders(m: usize, lines: &[(f64, f64)]) -> Vec<f64> {
        (0..m)
            .map(|j| {
                let th = 2.0 * PI * j as f64 / m as f64;
                lines.iter().map(|&(k, a)| a * (k * th).cos()).sum()
            })
            .collect()
    }

    #[test]
    fn tsa_keeps_the_synchronous_part_and_averages_out_the_rest() {
        // 10 samples per revolution-unit: rate 1000 Hz, revolution 2 Hz, 2 revolutions.
        let (rate, f) = (1000.0, 2.0);
        let x: Vec<f64> = (0..=1000)
            .map(|j| {
                let t = j as f64 / rate;
                (2.0 * PI * 5.0 * f * t).cos() + 0.7 * (2.0 * PI * 1.5 * f * t).cos()
            })
            .collect();
        let (avg, r) = tsa(&x, rate, f, 500);
        assert_eq!(r, 2);
        let want = orders(500, &[(5.0, 1.0)]);
        for (a, w) in avg.iter().zip(&want) {
            assert!((a - w).abs() < 1e-12, "{a} {w}");
        }
        assert_eq!(tsa(&x[..400], rate, f, 500).1, 0);
    }

    #[test]
    fn fm0_of_known_signals() {
        // One mesh tone: peak-to-peak 2 A over A.
        assert!((fm0(&orders(256, &[(8.0, 3.0)]), 8) - 2.0).abs() < 1e-12);
        // cos u + cos 2u: max 2 at u = 0, min -9/8 at cos u = -1/4; lines sum 2. The
        // samples miss the minimum by at most half a step h = 2 pi / 8192 in u, so the
        // sampled peak-to-peak is short by at most f'' h^2 / 8 = 3.75 h^2 / 8 = 2.8e-7.
        let x = orders(1 << 16, &[(8.0, 1.0), (16.0, 1.0)]);
        assert!((fm0(&x, 8) - 3.125 / 2.0).abs() < 2e-7, "{}", fm0(&x, 8));
    }

    #[test]
    fn difference_and_residual_signals_remove_the_right_orders() {
        // Mesh at 8 with a sideband at 9, a shaft line at 1 and a fault line at 3.
        let x = orders(
            256,
            &[(1.0, 0.4), (3.0, 0.5), (8.0, 2.0), (9.0, 0.3), (16.0, 1.0)],
        );
        let d = difference(&x, 8);
        let r = residual(&x, 8);
        let want_d = orders(256, &[(3.0, 0.5)]);
        let want_r = orders(256, &[(3.0, 0.5), (9.0, 0.3)]);
        for (got, want) in d.iter().zip(&want_d).chain(r.iter().zip(&want_r)) {
            assert!((got - want).abs() < 1e-12);
        }
        // The difference signal is one tone: FM4 = 3/2, M6A = (5/16) / (1/2)^3 = 5/2.
        assert!((fm4(&d) - 1.5).abs() < 1e-9);
        assert!((m6a(&d) - 2.5).abs() < 1e-9);
        // Two unit tones at orders 3 and 5 (no sum of up to four of them cancels, so over
        // a revolution they are uncorrelated to the fourth moment):
        // E[(cos u + cos v)^4] = 3/8 + 6 (1/2)(1/2) + 3/8 = 9/4, variance 1, NA4 = 9/4.
        let two = orders(256, &[(3.0, 1.0), (5.0, 1.0)]);
        assert!((na4(&two, &[]) - 2.25).abs() < 1e-9);
        // Against a quieter history (variance 1/4 as well as this record's 1), NA4 grows:
        // the mean variance is 5/8.
        assert!((na4(&two, &[0.25]) - 2.25 / (0.625f64 * 0.625)).abs() < 1e-9);
    }

    #[test]
    fn ser_of_known_sidebands() {
        // Mesh 2 at order 20, sidebands 0.3 at 19 and 21, 0.1 at 17 and 26; 0.5 at 27 is
        // the seventh sideband and does not count.
        let x = orders(
            512,
            &[
                (20.0, 2.0),
                (19.0, 0.3),
                (21.0, 0.3),
                (17.0, 0.1),
                (26.0, 0.1),
                (27.0, 0.5),
            ],
        );
        assert!((ser(&x, 20) - 0.8 / 2.0).abs() < 1e-12);
    }

    #[test]
    fn short_records_and_fractional_orders_give_nan() {
        let x = vec![1.0; 100];
        let g = GearIndicators::compute(&x, 100.0, 0.5, 10.0);
        assert!(g.fm4.is_nan() && g.fm0.is_nan() && g.revolutions == 0);
        let x: Vec<f64> = (0..1000).map(|j| (j as f64 * 0.3).sin()).collect();
        let g = GearIndicators::compute(&x, 100.0, 1.0, 10.5);
        assert!(g.ser.is_nan() && g.mesh_order == 0);
    }

    #[test]
    fn a_periodic_impulse_raises_fm4_over_a_healthy_signal() {
        let (rate, f, z) = (2048.0, 4.0, 16.0);
        let make = |fault: f64| -> Vec<f64> {
            (0..(rate as usize * 2))
                .map(|j| {
                    let t = j as f64 / rate;
                    let th = (2.0 * PI * f * t) % (2.0 * PI);
                    (z * 2.0 * PI * f * t).cos()
                        + 0.05 * (3.0 * 2.0 * PI * f * t).cos()
                        + fault * (-((th - 1.0) / 0.02).powi(2)).exp()
                })
                .collect()
        };
        let healthy = GearIndicators::compute(&make(0.0), rate, f, z * f);
        let cracked = GearIndicators::compute(&make(0.5), rate, f, z * f);
        assert_eq!(healthy.revolutions, 7);
        assert!((healthy.fm4 - 1.5).abs() < 1e-6, "{}", healthy.fm4);
        assert!(
            cracked.fm4 > 3.0 * healthy.fm4,
            "{} {}",
            cracked.fm4,
            healthy.fm4
        );
    }
}
