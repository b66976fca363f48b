//! Signal processing: spectra and condition indicators.
//!
//! * [`Spectrum`], [`spectrum`] and [`amplitude_at`]: single-sided amplitude spectra,
//!   normalised so that a sinusoid `A sin(2 pi f t)` reads `A` at its line.
//! * [`Indicators`]: the time-domain condition indicators used in the crack studies
//!   (RMS, kurtosis, peak, crest factor, mean).
//! * [`condition`]: the time-synchronous average and the gear indicators computed from it
//!   (FM0, FM4, M6A, NA4, sideband energy ratio), with their published definitions.
//! * [`Noise`]: seeded measurement noise added to sampled signals after a run.
//!
//! Functions here never panic on bad input; they document what they return instead (an empty
//! spectrum, or NaN).

pub mod condition;
mod indicators;
mod noise;
mod spectrum;

pub use indicators::{crest_factor, kurtosis, mean, peak, peak_abs, rms, Indicators};
pub use noise::{Noise, NoiseLevel};
pub use spectrum::{amplitude_at, spectrum, Spectrum, Window};
