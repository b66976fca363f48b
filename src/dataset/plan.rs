//! The sampling plan of a dataset: which parameters vary over which ranges, how they are
//! sampled, and each sample's values, case and noise seed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// How the parameter space is sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Sampling {
    /// Independent uniform draws per sample and parameter.
    Random,
    /// Latin hypercube: each parameter's range cut into N equal strata, each stratum
    /// used by exactly one sample (a seeded permutation per parameter), the value
    /// uniform within its stratum.
    Lhs,
}

/// One varied parameter: its `--set` path and its range in SI units.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Range {
    /// The parameter's path, as `--set` takes it (`crack`, `sun_bearing.clearance`).
    pub name: String,
    /// Lower end, SI.
    pub low: f64,
    /// Upper end, SI.
    pub high: f64,
}

/// Parses `name=LOW:HIGH` (each end a number with an optional unit, `0.05mm`).
pub fn parse_range(spec: &str) -> Result<Range, String> {
    let (name, rest) = spec
        .split_once('=')
        .ok_or_else(|| format!("--vary expects NAME=LOW:HIGH (e.g. crack=0:0.5), got `{spec}`"))?;
    let (lo, hi) = rest
        .split_once(':')
        .ok_or_else(|| format!("--vary {spec}: expected LOW:HIGH"))?;
    let value = |s: &str| -> Result<f64, String> {
        crate::lang::parser::parse_quantity(s)
            .map(|(v, _)| v)
            .map_err(|e| format!("--vary {spec}: `{s}`: {e}"))
    };
    let (low, high) = (value(lo)?, value(hi)?);
    if !(low.is_finite() && high.is_finite()) || high < low || name.trim().is_empty() {
        return Err(format!("--vary {spec}: need finite LOW <= HIGH"));
    }
    Ok(Range {
        name: name.trim().to_string(),
        low,
        high,
    })
}

/// Parses `K/N` (1-based K).
pub fn parse_shard(spec: &str) -> Result<(usize, usize), String> {
    let (k, n) = spec
        .split_once('/')
        .ok_or_else(|| format!("--shard expects K/N (e.g. 2/8), got `{spec}`"))?;
    let (k, n): (usize, usize) = match (k.trim().parse(), n.trim().parse()) {
        (Ok(k), Ok(n)) => (k, n),
        _ => return Err(format!("--shard {spec}: K and N must be whole numbers")),
    };
    if n == 0 || k == 0 || k > n {
        return Err(format!("--shard {spec}: need 1 <= K <= N"));
    }
    Ok((k, n))
}

/// Everything that decides a dataset's samples.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    /// Number of samples.
    pub samples: usize,
    /// The varied parameters.
    pub ranges: Vec<Range>,
    /// The cases, used in turn (sample i gets case i mod their number); empty: the
    /// model's default.
    pub cases: Vec<String>,
    /// How the ranges are sampled.
    pub sampling: Sampling,
    /// The master seed.
    pub seed: u64,
}

/// One sample of a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Its index, 0-based.
    pub index: usize,
    /// Its case, if the plan names cases.
    pub case: Option<String>,
    /// Its value of each range, SI, in the plan's order.
    pub values: Vec<f64>,
    /// The seed of its measurement noise.
    pub noise_seed: u64,
}

/// SplitMix64 of `x`: a well-mixed 64-bit value, to derive seeds from (seed, index).
fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

impl Plan {
    /// Every sample, in index order.
    pub fn all(&self) -> Vec<Sample> {
        let n = self.samples;
        // Latin hypercube strata: a seeded permutation of 0..n per parameter.
        let strata: Vec<Vec<usize>> = match self.sampling {
            Sampling::Random => Vec::new(),
            Sampling::Lhs => (0..self.ranges.len())
                .map(|p| {
                    let mut rng = ChaCha8Rng::seed_from_u64(mix(self.seed ^ 0x4C48_5300));
                    rng.set_stream(p as u64);
                    let mut perm: Vec<usize> = (0..n).collect();
                    for i in (1..n).rev() {
                        let j = rng.gen_range(0..=i);
                        perm.swap(i, j);
                    }
                    perm
                })
                .collect(),
        };
        (0..n)
            .map(|i| {
                let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
                rng.set_stream(i as u64);
                let values = self
                    .ranges
                    .iter()
                    .enumerate()
                    .map(|(p, r)| {
                        let u: f64 = rng.gen();
                        let unit = match self.sampling {
                            Sampling::Random => u,
                            Sampling::Lhs => (strata[p][i] as f64 + u) / n as f64,
                        };
                        r.low + unit * (r.high - r.low)
                    })
                    .collect();
                Sample {
                    index: i,
                    case: (!self.cases.is_empty())
                        .then(|| self.cases[i % self.cases.len()].clone()),
                    values,
                    noise_seed: mix(self.seed ^ mix(i as u64)),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(sampling: Sampling) -> Plan {
        Plan {
            samples: 50,
            ranges: vec![
                parse_range("crack=0:0.5").unwrap(),
                parse_range("clearance=0mm:0.08mm").unwrap(),
            ],
            cases: vec!["1".into(), "3".into()],
            sampling,
            seed: 7,
        }
    }

    #[test]
    fn ranges_take_units_and_refuse_nonsense() {
        let r = parse_range("clearance=0mm:0.08mm").unwrap();
        assert_eq!((r.low, r.high), (0.0, 0.08e-3));
        assert!(parse_range("crack").is_err());
        assert!(parse_range("crack=1:0").is_err());
        assert!(parse_range("crack=0:x").is_err());
        assert_eq!(parse_shard("2/3").unwrap(), (2, 3));
        assert!(parse_shard("4/3").is_err());
    }

    #[test]
    fn a_seed_gives_the_same_samples_in_range() {
        for s in [Sampling::Random, Sampling::Lhs] {
            let a = plan(s).all();
            assert_eq!(a, plan(s).all());
            let other = Plan { seed: 8, ..plan(s) }.all();
            assert_ne!(a, other);
            for x in &a {
                assert!((0.0..=0.5).contains(&x.values[0]));
                assert!((0.0..=0.08e-3).contains(&x.values[1]));
            }
            assert_eq!(a[3].case.as_deref(), Some("3"));
        }
    }

    #[test]
    fn latin_hypercube_uses_every_stratum_once() {
        let a = plan(Sampling::Lhs).all();
        for (p, hi) in [0.5, 0.08e-3].into_iter().enumerate() {
            let mut used = vec![0; 50];
            for x in &a {
                let k = ((x.values[p] / hi) * 50.0).floor() as usize;
                used[k.min(49)] += 1;
            }
            assert!(used.iter().all(|&c| c == 1), "{used:?}");
        }
    }
}
