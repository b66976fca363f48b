//! Data preparation for plots: finite runs, ranges, decimation and tick labels.

/// The smallest and largest of `values` that are finite; `None` if there are none.
pub(super) fn span(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// `(lo, hi)` widened by `frac` of its width on each side; a zero-width range is widened to
/// a visible one (by 10 % of its value, or by 1 around zero).
pub(super) fn padded((lo, hi): (f64, f64), frac: f64) -> (f64, f64) {
    if hi > lo {
        let d = frac * (hi - lo);
        (lo - d, hi + d)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    }
}

/// The maximal runs of consecutive points with both coordinates finite.
pub(super) fn finite_runs(points: &[(f64, f64)]) -> impl Iterator<Item = &[(f64, f64)]> {
    points
        .split(|(x, y)| !(x.is_finite() && y.is_finite()))
        .filter(|run| !run.is_empty())
}

/// Thins a run of points ordered in x to at most about `2 * buckets + 2` points, keeping the
/// first and last points and the minimum and maximum of each of `buckets` equal chunks, so
/// peaks survive and the drawn envelope looks the same (SVGs stay small for long records).
pub(super) fn decimate(points: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    if buckets == 0 || points.len() <= 4 * buckets {
        return points.to_vec();
    }
    let chunk = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    out.push(points[0]);
    for part in points.chunks(chunk) {
        let by_y = |a: &(usize, &(f64, f64)), b: &(usize, &(f64, f64))| a.1 .1.total_cmp(&b.1 .1);
        let lo = part.iter().enumerate().min_by(by_y);
        let hi = part.iter().enumerate().max_by(by_y);
        if let (Some((i_lo, p_lo)), Some((i_hi, p_hi))) = (lo, hi) {
            let (first, second) = if i_lo <= i_hi {
                (p_lo, p_hi)
            } else {
                (p_hi, p_lo)
            };
            out.push(*first);
            if i_lo != i_hi {
                out.push(*second);
            }
        }
    }
    out.push(points[points.len() - 1]);
    out
}

/// A compact tick label: five significant digits at most, scientific notation outside
/// `[1e-3, 1e5)` (displacements in metres are around 1e-6). `axis_width` is the span of
/// the axis: a tick within 1e-9 of it from zero is zero up to the rounding of the tick
/// positions, and is labelled `0` (not `4.2e-22`).
pub(super) fn tick_label(v: f64, axis_width: f64) -> String {
    if v == 0.0 || !v.is_finite() || v.abs() <= 1e-9 * axis_width.abs() {
        return if v.is_finite() {
            "0".into()
        } else {
            format!("{v}")
        };
    }
    let rounded: f64 = format!("{v:.4e}").parse().unwrap_or(v);
    if (1e-3..1e5).contains(&rounded.abs()) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

/// Units whose leading symbol takes an SI prefix on a plot axis: the symbol (up to the
/// first `/`, `*`, `^` or space) must be one of these, with no exponent of its own.
const PREFIXABLE: [&str; 10] = ["m", "N", "Pa", "Hz", "rad", "s", "J", "W", "V", "A"];

/// The SI prefixes an axis may use, with their powers of ten.
const PREFIXES: [(i32, &str); 8] = [
    (-12, "p"),
    (-9, "n"),
    (-6, "\u{b5}"),
    (-3, "m"),
    (0, ""),
    (3, "k"),
    (6, "M"),
    (9, "G"),
];

/// The factor to multiply values by and the prefixed unit that make an axis whose largest
/// magnitude is `max_abs` read between 1 and 1000 (`2.3e-6 m` -> `2.3 µm`, `4e8
/// N/m` -> `400 MN/m`); `(1, unit)` for a unit that takes no prefix (`1`, `deg`, `kg`,
/// `m^2`) or a magnitude that is zero or not finite.
pub(super) fn si_prefix(unit: &str, max_abs: f64) -> (f64, String) {
    let symbol_end = unit.find(['/', '*', '^', ' ']).unwrap_or(unit.len());
    let (symbol, rest) = unit.split_at(symbol_end);
    let takes = PREFIXABLE.contains(&symbol) && !rest.starts_with('^');
    if !takes || !max_abs.is_finite() || max_abs <= 0.0 {
        return (1.0, unit.to_string());
    }
    let power = (3.0 * (max_abs.log10() / 3.0).floor()) as i32;
    let (p, prefix) = PREFIXES
        .iter()
        .copied()
        .min_by_key(|(p, _)| (p - power).abs())
        .unwrap_or((0, ""));
    (10f64.powi(-p), format!("{prefix}{unit}"))
}

/// Splits an axis label `quantity [unit]` into the quantity and the unit.
pub(super) fn split_unit(label: &str) -> Option<(&str, &str)> {
    let inner = label.strip_suffix(']')?;
    let open = inner.rfind('[')?;
    Some((inner[..open].trim_end(), &inner[open + 1..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_take_the_prefix_that_reads_between_one_and_a_thousand() {
        let (f, u) = si_prefix("m", 2.3e-6);
        assert_eq!(u, "\u{b5}m");
        assert!((2.3e-6 * f - 2.3).abs() < 1e-12);
        assert_eq!(si_prefix("N/m", 4e8).1, "MN/m");
        assert_eq!(si_prefix("N/m", 1.2e9).1, "GN/m");
        assert_eq!(si_prefix("m/s^2", 0.02).1, "mm/s^2");
        assert_eq!(si_prefix("m", 5.0), (1.0, "m".to_string()));
        assert_eq!(si_prefix("m^2", 1e-6), (1.0, "m^2".to_string()));
        assert_eq!(si_prefix("1", 1e-6), (1.0, "1".to_string()));
        assert_eq!(si_prefix("deg", 1e-6), (1.0, "deg".to_string()));
        assert_eq!(si_prefix("m", 0.0), (1.0, "m".to_string()));
        assert_eq!(si_prefix("m", 1e-20).1, "pm");
        assert_eq!(split_unit("k_sp [N/m]"), Some(("k_sp", "N/m")));
        assert_eq!(split_unit("RMS"), None);
    }

    #[test]
    fn span_ignores_non_finite_values() {
        let v = [f64::NAN, 2.0, f64::INFINITY, -1.0];
        assert_eq!(span(v.into_iter()), Some((-1.0, 2.0)));
        assert_eq!(span([f64::NAN].into_iter()), None);
    }

    #[test]
    fn padded_widens_degenerate_ranges() {
        assert_eq!(padded((0.0, 10.0), 0.1), (-1.0, 11.0));
        assert_eq!(padded((0.0, 0.0), 0.1), (-1.0, 1.0));
        assert_eq!(padded((2.0, 2.0), 0.0), (1.8, 2.2));
    }

    #[test]
    fn runs_split_at_non_finite_points() {
        let p = [
            (0.0, 1.0),
            (1.0, f64::NAN),
            (2.0, 3.0),
            (3.0, 4.0),
            (f64::NAN, 0.0),
        ];
        let runs: Vec<_> = finite_runs(&p).collect();
        assert_eq!(runs, vec![&p[0..1], &p[2..4]]);
    }

    #[test]
    fn decimation_keeps_ends_and_extremes() {
        let mut p: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, (i as f64 * 0.01).sin()))
            .collect();
        p[4321].1 = 7.0;
        p[8765].1 = -9.0;
        let d = decimate(&p, 100);
        assert!(d.len() <= 202);
        assert_eq!(d[0], p[0]);
        assert_eq!(*d.last().unwrap(), p[9999]);
        assert!(d.contains(&p[4321]) && d.contains(&p[8765]));
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
        assert_eq!(decimate(&p[..50], 100), p[..50].to_vec());
    }

    #[test]
    fn tick_labels_are_compact() {
        assert_eq!(tick_label(0.30000000000000004, 1.0), "0.3");
        assert_eq!(tick_label(2.0000000000000003e-7, 1e-6), "2e-7");
        assert_eq!(tick_label(12.5, 100.0), "12.5");
        assert_eq!(tick_label(0.0, 1.0), "0");
        assert_eq!(tick_label(250000.0, 1e6), "2.5e5");
        // A tick that should be zero, off by the rounding of the tick positions.
        assert_eq!(tick_label(4.2e-22, 2e-5), "0");
        assert_eq!(tick_label(-4.2e-22, 2e-5), "0");
        // A small value on a small axis is not zero.
        assert_eq!(tick_label(4.2e-22, 1e-20), "4.2e-22");
    }
}
