//! Summary statistics with 95% confidence intervals: Wilson score intervals for rates,
//! Student-t intervals for means, Newcombe's hybrid score interval for a difference of rates,
//! and Welch's interval for a difference of means.

use serde::{Deserialize, Serialize};

/// The normal quantile for a two-sided 95% interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// An estimate with its 95% interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Point estimate.
    pub value: f64,
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// `value [lo, hi]` with `digits` decimals.
    pub fn fmt(&self, digits: usize) -> String {
        format!(
            "{:.d$} [{:.d$}, {:.d$}]",
            self.value,
            self.lo,
            self.hi,
            d = digits
        )
    }

    /// As percentages: `95.0% [90.1, 97.8]`.
    pub fn fmt_percent(&self) -> String {
        format!(
            "{:.1}% [{:.1}, {:.1}]",
            self.value * 100.0,
            self.lo * 100.0,
            self.hi * 100.0
        )
    }
}

/// Wilson score interval for `successes` out of `n` (n = 0 gives [0, 1]).
pub fn wilson(successes: u64, n: u64) -> Interval {
    if n == 0 {
        return Interval {
            value: 0.0,
            lo: 0.0,
            hi: 1.0,
        };
    }
    let n_f = n as f64;
    let p = successes as f64 / n_f;
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = Z95 * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denom;
    Interval {
        value: p,
        lo: if successes == 0 {
            0.0
        } else {
            (centre - half).max(0.0)
        },
        hi: if successes >= n {
            1.0
        } else {
            (centre + half).min(1.0)
        },
    }
}

/// Newcombe's hybrid score interval for the difference of two rates `a - b`.
pub fn rate_difference(a: (u64, u64), b: (u64, u64)) -> Interval {
    let wa = wilson(a.0, a.1);
    let wb = wilson(b.0, b.1);
    let d = wa.value - wb.value;
    Interval {
        value: d,
        lo: d - ((wa.value - wa.lo).powi(2) + (wb.hi - wb.value).powi(2)).sqrt(),
        hi: d + ((wa.hi - wa.value).powi(2) + (wb.value - wb.lo).powi(2)).sqrt(),
    }
}

/// Two-sided 95% Student-t quantile for `df` degrees of freedom.
pub fn t95(df: f64) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    if df < 1.0 {
        return f64::INFINITY;
    }
    if df <= 30.0 && (df - df.round()).abs() < 1e-9 {
        return TABLE[df.round() as usize - 1];
    }
    // Cornish-Fisher expansion around the normal quantile; accurate to ~1e-3 for df > 30.
    let z = Z95;
    let g1 = (z.powi(3) + z) / 4.0;
    let g2 = (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / 96.0;
    let g3 = (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z) / 384.0;
    z + g1 / df + g2 / df.powi(2) + g3 / df.powi(3)
}

/// Mean and sample variance.
pub fn mean_var(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return (0.0, 0.0);
    }
    let mean = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 {
        xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var)
}

/// Student-t 95% interval of the mean (a single value gives a zero-width interval).
pub fn mean_interval(xs: &[f64]) -> Interval {
    let (mean, var) = mean_var(xs);
    if xs.len() < 2 {
        return Interval {
            value: mean,
            lo: mean,
            hi: mean,
        };
    }
    let half = t95(xs.len() as f64 - 1.0) * (var / xs.len() as f64).sqrt();
    Interval {
        value: mean,
        lo: mean - half,
        hi: mean + half,
    }
}

/// Welch's 95% interval for the difference of means `a - b`.
pub fn mean_difference(a: &[f64], b: &[f64]) -> Interval {
    let (ma, va) = mean_var(a);
    let (mb, vb) = mean_var(b);
    let d = ma - mb;
    if a.len() < 2 || b.len() < 2 {
        return Interval {
            value: d,
            lo: d,
            hi: d,
        };
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let se2 = va / na + vb / nb;
    if se2 == 0.0 {
        return Interval {
            value: d,
            lo: d,
            hi: d,
        };
    }
    let df = se2 * se2 / ((va / na).powi(2) / (na - 1.0) + (vb / nb).powi(2) / (nb - 1.0));
    let half = t95(df) * se2.sqrt();
    Interval {
        value: d,
        lo: d - half,
        hi: d + half,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_reference() {
        // Reference: statsmodels proportion_confint(8, 10, method="wilson") = (0.4902, 0.9433).
        let w = wilson(8, 10);
        assert!(
            (w.lo - 0.4902).abs() < 1e-3 && (w.hi - 0.9433).abs() < 1e-3,
            "{w:?}"
        );
        let all = wilson(10, 10);
        assert_eq!(all.hi, 1.0);
        assert!(all.lo > 0.69 && all.lo < 0.73);
    }

    #[test]
    fn t_quantiles() {
        assert!((t95(10.0) - 2.228).abs() < 1e-9);
        assert!((t95(40.0) - 2.021).abs() < 2e-3);
        assert!((t95(1000.0) - 1.962).abs() < 2e-3);
    }

    #[test]
    fn mean_interval_reference() {
        // scipy.stats.t.interval(0.95, 4, loc=3, scale=sem([1,2,3,4,5])) = (1.0368, 4.9632)
        let i = mean_interval(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!((i.lo - 1.0368).abs() < 1e-3 && (i.hi - 4.9632).abs() < 1e-3);
    }

    #[test]
    fn differences_contain_truth_sign() {
        let d = rate_difference((90, 100), (50, 100));
        assert!(d.lo > 0.2 && d.hi < 0.55 && (d.value - 0.4).abs() < 1e-12);
        let m = mean_difference(&[5.0, 6.0, 7.0], &[1.0, 2.0, 3.0]);
        assert!(m.lo > 0.0 && (m.value - 4.0).abs() < 1e-12);
    }
}
