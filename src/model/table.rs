//! Periodic piecewise-linear tables with jumps: mesh stiffness against mesh position.

use serde::Serialize;

/// A periodic table y(x) over one period [0, period): linear between knots, with jumps
/// where two consecutive knots share an x (the left value, then the right value).
/// Mesh stiffness tables use x in tooth cycles; the jumps are the changes between one
/// and two tooth pairs in contact.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Table {
    /// Length of one period of x.
    pub period: f64,
    /// Knot positions, non-decreasing, within [0, period].
    pub x: Vec<f64>,
    /// Values at the knots.
    pub y: Vec<f64>,
}

/// Why a table cannot be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TableError {
    /// Fewer than two knots.
    #[error("a table needs at least two points, found {0}")]
    TooShort(usize),
    /// x and y differ in length.
    #[error("{x} positions but {y} values")]
    LengthMismatch {
        /// Number of positions.
        x: usize,
        /// Number of values.
        y: usize,
    },
    /// A position or value is NaN or infinite.
    #[error("point {0} is not a finite number")]
    NotFinite(usize),
    /// Positions decrease, or leave [0, period].
    #[error("positions must be non-decreasing within [0, period]; point {0} is not")]
    NotSorted(usize),
    /// The period is not positive.
    #[error("the period must be positive, found {0}")]
    BadPeriod(f64),
}

impl Table {
    /// Builds a table, checking that knots are finite, sorted and within one period.
    pub fn new(period: f64, x: Vec<f64>, y: Vec<f64>) -> Result<Self, TableError> {
        if !(period.is_finite() && period > 0.0) {
            return Err(TableError::BadPeriod(period));
        }
        if x.len() != y.len() {
            return Err(TableError::LengthMismatch {
                x: x.len(),
                y: y.len(),
            });
        }
        if x.len() < 2 {
            return Err(TableError::TooShort(x.len()));
        }
        for i in 0..x.len() {
            if !x[i].is_finite() || !y[i].is_finite() {
                return Err(TableError::NotFinite(i));
            }
            let prev = if i == 0 { 0.0 } else { x[i - 1] };
            if x[i] < prev || x[i] > period {
                return Err(TableError::NotSorted(i));
            }
        }
        Ok(Self { period, x, y })
    }

    /// Position reduced into [0, period): bit for bit the reduction by `rem_euclid`
    /// (see [`wrap`]), without its libm `fmod` call for the positions a run meets.
    fn wrap(&self, pos: f64) -> f64 {
        wrap(pos, self.period)
    }

    /// Index i of the segment [x[i], x[i+1]] holding the wrapped position; at a jump the
    /// segment to the right is taken. Returns None in the wrap-around gap (after the last
    /// knot or before the first).
    fn segment(&self, p: f64) -> Option<usize> {
        let n = self.x.len();
        if p < self.x[0] || p >= self.x[n - 1] {
            return None;
        }
        // First knot strictly greater than p, minus one.
        let i = self.x.partition_point(|&xi| xi <= p);
        Some(i - 1)
    }

    /// The value at `pos` (any real; the table repeats with its period).
    pub fn eval(&self, pos: f64) -> f64 {
        self.eval_with_slope(pos).0
    }

    /// The value and the slope dy/dx at `pos`.
    pub fn eval_with_slope(&self, pos: f64) -> (f64, f64) {
        self.eval_hinted(pos, &mut 0)
    }

    /// As [`Table::eval_with_slope`], starting the segment search at `*hint` (the
    /// segment of the previous call) and updating it: consecutive evaluations at nearby
    /// positions then cost O(1) instead of a binary search. Same result for any hint.
    pub fn eval_hinted(&self, pos: f64, hint: &mut usize) -> (f64, f64) {
        let p = self.wrap(pos);
        let n = self.x.len();
        let i = *hint;
        let seg = if i + 1 < n && self.x[i] <= p && p < self.x[i + 1] {
            Some(i)
        } else if i + 2 < n && self.x[i + 1] <= p && p < self.x[i + 2] {
            Some(i + 1)
        } else {
            self.segment(p)
        };
        if let Some(i) = seg {
            *hint = i;
        }
        let (x0, y0, x1, y1) = match seg {
            Some(i) => (self.x[i], self.y[i], self.x[i + 1], self.y[i + 1]),
            None => {
                // Between the last knot and the first knot of the next period.
                let (xl, yl) = (self.x[n - 1], self.y[n - 1]);
                let (xf, yf) = (self.x[0] + self.period, self.y[0]);
                let q = if p < self.x[0] { p + self.period } else { p };
                return lerp(xl, yl, xf, yf, q);
            }
        };
        lerp(x0, y0, x1, y1, p)
    }

    /// As [`Table::eval_hinted`] with the hint kept in an `f64` slot (as the compiled
    /// evaluators keep it, next to their registers).
    pub fn eval_in_slot(&self, pos: f64, slot: &mut f64) -> (f64, f64) {
        let mut h = *slot as usize;
        let v = self.eval_hinted(pos, &mut h);
        *slot = h as f64;
        v
    }

    /// Positions within one period where the table jumps (consecutive knots at the same
    /// x with different values, or a jump across the period boundary).
    pub fn jumps(&self) -> Vec<f64> {
        let n = self.x.len();
        let mut out: Vec<f64> = (1..n)
            .filter(|&i| self.x[i] == self.x[i - 1] && self.y[i] != self.y[i - 1])
            .map(|i| self.x[i])
            .collect();
        let wraps = self.x[0] == 0.0 && self.x[n - 1] == self.period;
        if wraps && self.y[0] != self.y[n - 1] {
            out.insert(0, 0.0);
        }
        out
    }

    /// Mean value over one period (exact for the piecewise-linear shape).
    pub fn mean(&self) -> f64 {
        let n = self.x.len();
        let mut area = 0.0;
        for i in 0..n - 1 {
            area += 0.5 * (self.y[i] + self.y[i + 1]) * (self.x[i + 1] - self.x[i]);
        }
        let gap = self.x[0] + self.period - self.x[n - 1];
        area += 0.5 * (self.y[n - 1] + self.y[0]) * gap;
        area / self.period
    }

    /// Smallest knot value.
    pub fn min(&self) -> f64 {
        self.y.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Largest knot value.
    pub fn max(&self) -> f64 {
        self.y.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// The whole cycles `c` (in `[0, period)`, `period` a whole number of at least 2)
    /// whose shape over `[c, c + 1)` differs from the cycle-by-cycle median by more than
    /// 1e-6 of the table's largest magnitude: in a mesh table over a gear's turn, the
    /// tooth cycles of a damaged tooth. Empty for a one-cycle table or identical cycles.
    pub fn odd_cycles(&self) -> Vec<usize> {
        const POINTS: usize = 32;
        let cycles = self.period.round();
        if cycles < 2.0 || (self.period - cycles).abs() > 1e-9 * cycles {
            return Vec::new();
        }
        let n = cycles as usize;
        let shape = |c: usize| -> Vec<f64> {
            (0..POINTS)
                .map(|j| self.eval(c as f64 + (j as f64 + 0.5) / POINTS as f64))
                .collect()
        };
        let shapes: Vec<Vec<f64>> = (0..n).map(shape).collect();
        let median: Vec<f64> = (0..POINTS)
            .map(|j| {
                let mut v: Vec<f64> = shapes.iter().map(|s| s[j]).collect();
                v.sort_by(f64::total_cmp);
                v[n / 2]
            })
            .collect();
        let scale = self.y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        (0..n)
            .filter(|&c| {
                shapes[c]
                    .iter()
                    .zip(&median)
                    .any(|(a, m)| (a - m).abs() > 1e-6 * scale)
            })
            .collect()
    }
}

/// Largest quotient `pos / period` reduced without `fmod`: the period count k then has at
/// most 26 bits, so its products with the 26- and 27-bit halves of the period are exact.
const SPLIT_QUOTIENT_LIMIT: f64 = 33_554_432.0; // 2^25

/// `pos` reduced into [0, period) (`period` positive and finite): `pos.rem_euclid(period)`,
/// or 0 where that rounds up to `period`, computed without `fmod` where possible and with
/// exactly the same result (`fmod` is exact, and so is every path here).
///
/// For 0 <= pos < period the remainder is pos itself; for period <= pos < 2 period it is
/// pos - period, exact by Sterbenz's lemma. Above, with k = floor(pos / period) (off by at
/// most one from the true quotient when pos / period < 2^25, and corrected below), the
/// period is split into y_hi (its top 26 significant bits) and y_lo = period - y_hi
/// (exact, at most 27 bits, y_lo < 2^-25 y_hi); k y_hi and k y_lo are then exact, pos -
/// k y_hi is exact by Sterbenz's lemma (k y_hi <= pos <= 2 k y_hi for the true k >= 2),
/// and (pos - k y_hi) - k y_lo rounds once to the true remainder, which is representable
/// (the remainder fmod returns exactly), so it is that remainder. A k one too large or too
/// small gives a result below 0 or at least `period` and is corrected once. Negative
/// positions, quotients from 2^25 and subnormal periods take `rem_euclid` itself.
fn wrap(pos: f64, period: f64) -> f64 {
    if (0.0..period).contains(&pos) {
        return pos;
    }
    if pos >= period && pos < 2.0 * period {
        return pos - period;
    }
    let quotient = pos / period;
    if pos > 0.0 && quotient < SPLIT_QUOTIENT_LIMIT && period.is_normal() {
        let hi = f64::from_bits(period.to_bits() & !((1u64 << 27) - 1));
        let lo = period - hi;
        let remainder = |k: f64| (pos - k * hi) - k * lo;
        // pos >= 2 period here, so the true quotient is at least 2.
        let k = ((quotient as u32).max(2)) as f64;
        let r = remainder(k);
        return if r < 0.0 {
            remainder(k - 1.0)
        } else if r >= period {
            remainder(k + 1.0)
        } else {
            r
        };
    }
    let p = pos.rem_euclid(period);
    if p >= period {
        0.0
    } else {
        p
    }
}

fn lerp(x0: f64, y0: f64, x1: f64, y1: f64, p: f64) -> (f64, f64) {
    if x1 <= x0 {
        return (y1, 0.0);
    }
    let s = (y1 - y0) / (x1 - x0);
    (y0 + s * (p - x0), s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The reduction `wrap` must reproduce bit for bit.
    fn wrap_by_fmod(pos: f64, period: f64) -> f64 {
        let p = pos.rem_euclid(period);
        if p >= period {
            0.0
        } else {
            p
        }
    }

    fn assert_wraps_like_fmod(pos: f64, period: f64) {
        let (fast, reference) = (wrap(pos, period), wrap_by_fmod(pos, period));
        assert!(
            fast.to_bits() == reference.to_bits() || (fast.is_nan() && reference.is_nan()),
            "wrap({pos:e}, {period:e}) = {fast:e}, rem_euclid gives {reference:e}"
        );
    }

    /// Periods of every kind: tooth cycles (1), turns of a gear (whole numbers), decimals
    /// without an exact binary form, and arbitrary positive normal numbers.
    fn periods() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(1.0),
            (1u32..200).prop_map(f64::from),
            prop::sample::select(vec![0.1, 0.3, 1.0 / 3.0, 2.0 * std::f64::consts::PI, 28.7]),
            1e-6f64..1e6,
            (f64::MIN_POSITIVE..f64::MAX),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        #[test]
        fn wrap_equals_rem_euclid_anywhere(period in periods(), q in -1e3f64..1e9, frac in 0.0f64..1.0) {
            assert_wraps_like_fmod(q * period, period);
            assert_wraps_like_fmod((q.floor() + frac) * period, period);
        }

        /// Positions within a few ulps of a multiple of the period, where the quotient's
        /// rounding puts k off by one.
        #[test]
        fn wrap_equals_rem_euclid_next_to_multiples(period in periods(), k in 0u64..(1 << 26), ulps in -6i32..=6) {
            let mut pos = k as f64 * period;
            for _ in 0..ulps.unsigned_abs() {
                pos = if ulps > 0 { pos.next_up() } else { pos.next_down() };
            }
            assert_wraps_like_fmod(pos, period);
        }

        #[test]
        fn wrap_equals_rem_euclid_for_any_bits(pos_bits in any::<u64>(), period in periods()) {
            assert_wraps_like_fmod(f64::from_bits(pos_bits), period);
        }
    }

    #[test]
    fn wrap_equals_rem_euclid_at_the_edges() {
        let specials = [
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -1e-300,
        ];
        for period in [1.0, 3.0, 0.1, 1e-300, 5e-324, 1e300, f64::MAX] {
            for &pos in &specials {
                assert_wraps_like_fmod(pos, period);
            }
            for k in [1.0, 2.0, 3.0, 4.0, 33_554_431.0, 33_554_432.0, 33_554_433.0] {
                let mut pos = k * period;
                for _ in 0..4 {
                    assert_wraps_like_fmod(pos, period);
                    assert_wraps_like_fmod(-pos, period);
                    pos = pos.next_down();
                }
                let mut pos = k * period;
                for _ in 0..4 {
                    pos = pos.next_up();
                    assert_wraps_like_fmod(pos, period);
                }
            }
        }
    }

    fn square() -> Table {
        // 2 on [0, 0.6), 1 on [0.6, 1): a one/two tooth-pair shape.
        Table::new(1.0, vec![0.0, 0.6, 0.6, 1.0], vec![2.0, 2.0, 1.0, 1.0]).unwrap()
    }

    #[test]
    fn odd_cycles_are_the_ones_unlike_the_rest() {
        // Four tooth cycles of the square shape; cycle 2 lowered in its first half.
        let mut x = Vec::new();
        let mut y = Vec::new();
        for c in 0..4 {
            let c0 = c as f64;
            let low = if c == 2 { 0.5 } else { 0.0 };
            x.extend([c0, c0 + 0.6, c0 + 0.6, c0 + 1.0]);
            y.extend([2.0 - low, 2.0 - low, 1.0, 1.0]);
        }
        let t = Table::new(4.0, x, y).unwrap();
        assert_eq!(t.odd_cycles(), vec![2]);
        assert!(square().odd_cycles().is_empty());
    }

    #[test]
    fn evaluates_with_jumps_and_periodicity() {
        let t = square();
        assert_eq!(t.eval(0.3), 2.0);
        assert_eq!(t.eval(0.6), 1.0);
        assert_eq!(t.eval(0.59), 2.0);
        assert_eq!(t.eval(1.3), 2.0);
        assert_eq!(t.eval(-0.2), 1.0);
        assert_eq!(t.jumps(), vec![0.0, 0.6]);
        assert!((t.mean() - 1.6).abs() < 1e-12);
    }

    #[test]
    fn interpolates_linearly_and_across_the_wrap() {
        let t = Table::new(2.0, vec![0.5, 1.5], vec![1.0, 3.0]).unwrap();
        let (v, s) = t.eval_with_slope(1.0);
        assert!((v - 2.0).abs() < 1e-12 && (s - 2.0).abs() < 1e-12);
        // wrap from x=1.5 (3.0) to x=2.5 (1.0): at 2.0, halfway = 2.0, slope -2
        let (v, s) = t.eval_with_slope(0.0);
        assert!((v - 2.0).abs() < 1e-12 && (s + 2.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_tables() {
        assert_eq!(
            Table::new(1.0, vec![0.0], vec![1.0]),
            Err(TableError::TooShort(1))
        );
        assert_eq!(
            Table::new(1.0, vec![0.5, 0.2], vec![1.0, 1.0]),
            Err(TableError::NotSorted(1))
        );
        assert!(Table::new(1.0, vec![0.0, f64::NAN], vec![1.0, 1.0]).is_err());
        assert!(Table::new(0.0, vec![0.0, 1.0], vec![1.0, 1.0]).is_err());
    }
}
