//! Paired statistics, for arms that ran the same seeds and so met the same worlds: McNemar's
//! exact test and Newcombe's paired score interval (his method 10) for a difference of rates,
//! and the paired t test and interval for a difference of means.
//!
//! Pairing removes the between-episode variance the arms share (the same start, the same
//! people), so a paired test finds a real difference with far fewer episodes than the unpaired
//! intervals of [`crate::stats`].

use serde::{Deserialize, Serialize};

use crate::stats::{Interval, mean_var, t95, wilson};

/// A paired comparison of a yes/no outcome (success, a collision) between arms `a` and `b`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairedRate {
    /// Pairs.
    pub pairs: u64,
    /// Pairs where both arms had the outcome.
    pub both: u64,
    /// Pairs where only `a` had it.
    pub a_only: u64,
    /// Pairs where only `b` had it.
    pub b_only: u64,
    /// The rate difference `a - b` with Newcombe's paired 95% interval.
    pub difference: Interval,
    /// Two-sided p-value of McNemar's exact test (1 when no pair is discordant).
    pub p_value: f64,
}

/// A paired comparison of a per-episode number between arms `a` and `b`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairedMean {
    /// Pairs.
    pub pairs: u64,
    /// The mean of the differences `a - b` with its Student-t 95% interval.
    pub difference: Interval,
    /// Two-sided p-value of the paired t test (1 when every difference is zero, 0 when they
    /// are all equal and nonzero).
    pub p_value: f64,
}

/// A p-value as people read it: `p = ` and three significant digits, `p < 0.0001` below that.
pub fn p_value(p: f64) -> String {
    if p < 1e-4 {
        "p < 0.0001".into()
    } else if p < 0.01 {
        format!("p = {p:.4}")
    } else {
        format!("p = {p:.3}")
    }
}

/// McNemar's exact two-sided test: `a_only` and `b_only` are the discordant pair counts. The
/// p-value is twice the smaller binomial tail of `Binomial(a_only + b_only, 1/2)`, at most 1
/// (what `scipy.stats.binomtest(a_only, a_only + b_only).pvalue` gives).
pub fn mcnemar_exact(a_only: u64, b_only: u64) -> f64 {
    let n = a_only + b_only;
    if n == 0 {
        return 1.0;
    }
    let k = a_only.min(b_only);
    // log C(n, i) / 2^n, summed in log space so thousands of pairs do not underflow.
    let mut log_term = -(n as f64) * std::f64::consts::LN_2;
    let mut logs = Vec::with_capacity(k as usize + 1);
    for i in 0..=k {
        logs.push(log_term);
        log_term += ((n - i) as f64).ln() - ((i + 1) as f64).ln();
    }
    let max = logs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let tail = max.exp() * logs.iter().map(|l| (l - max).exp()).sum::<f64>();
    (2.0 * tail).min(1.0)
}

/// The paired comparison of outcome pairs `(a, b)`, one pair per shared episode.
pub fn paired_rate(pairs: &[(bool, bool)]) -> PairedRate {
    let count = |f: fn(&(bool, bool)) -> bool| pairs.iter().filter(|p| f(p)).count() as u64;
    let both = count(|p| p.0 && p.1);
    let a_only = count(|p| p.0 && !p.1);
    let b_only = count(|p| !p.0 && p.1);
    let neither = pairs.len() as u64 - both - a_only - b_only;
    PairedRate {
        pairs: pairs.len() as u64,
        both,
        a_only,
        b_only,
        difference: newcombe_paired(both, a_only, b_only, neither),
        p_value: mcnemar_exact(a_only, b_only),
    }
}

/// Newcombe's (1998) method 10: the hybrid score interval for a difference of paired rates,
/// from the Wilson intervals of both margins and the phi correlation of the 2x2 table.
fn newcombe_paired(both: u64, a_only: u64, b_only: u64, neither: u64) -> Interval {
    let n = both + a_only + b_only + neither;
    if n == 0 {
        return Interval {
            value: 0.0,
            lo: -1.0,
            hi: 1.0,
        };
    }
    let wa = wilson(both + a_only, n);
    let wb = wilson(both + b_only, n);
    let d = wa.value - wb.value;
    let (a, b, c, dd) = (both as f64, a_only as f64, b_only as f64, neither as f64);
    let denom = ((a + b) * (c + dd) * (a + c) * (b + dd)).sqrt();
    let phi = if denom > 0.0 {
        (a * dd - b * c) / denom
    } else {
        0.0
    };
    let (da_lo, da_hi) = (wa.value - wa.lo, wa.hi - wa.value);
    let (db_lo, db_hi) = (wb.value - wb.lo, wb.hi - wb.value);
    let lo = d
        - (da_lo * da_lo - 2.0 * phi * da_lo * db_hi + db_hi * db_hi)
            .max(0.0)
            .sqrt();
    let hi = d
        + (da_hi * da_hi - 2.0 * phi * da_hi * db_lo + db_lo * db_lo)
            .max(0.0)
            .sqrt();
    Interval {
        value: d,
        lo: lo.max(-1.0),
        hi: hi.min(1.0),
    }
}

/// The paired t comparison of `a[i] - b[i]` (the slices must have the same length; extra
/// values of the longer one are ignored).
pub fn paired_mean(a: &[f64], b: &[f64]) -> PairedMean {
    let diffs: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let n = diffs.len();
    let (mean, var) = mean_var(&diffs);
    let point = |p_value| PairedMean {
        pairs: n as u64,
        difference: Interval {
            value: mean,
            lo: mean,
            hi: mean,
        },
        p_value,
    };
    if n < 2 {
        return point(1.0);
    }
    if var == 0.0 {
        return point(if mean == 0.0 { 1.0 } else { 0.0 });
    }
    let se = (var / n as f64).sqrt();
    let df = n as f64 - 1.0;
    let half = t95(df) * se;
    PairedMean {
        pairs: n as u64,
        difference: Interval {
            value: mean,
            lo: mean - half,
            hi: mean + half,
        },
        p_value: student_t_two_sided(mean / se, df),
    }
}

/// Two-sided p-value `P(|T| >= |t|)` of Student's t with `df` degrees of freedom.
pub fn student_t_two_sided(t: f64, df: f64) -> f64 {
    if !t.is_finite() {
        return 0.0;
    }
    incomplete_beta(df / (df + t * t), df / 2.0, 0.5).clamp(0.0, 1.0)
}

/// The regularised incomplete beta function `I_x(a, b)` (continued fraction, Lentz's method).
fn incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    // The fraction converges fast for x below the mean; use the symmetry otherwise.
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * beta_fraction(x, a, b) / a
    } else {
        1.0 - ln_front.exp() * beta_fraction(1.0 - x, b, a) / b
    }
}

fn beta_fraction(x: f64, a: f64, b: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut c = 1.0;
    let mut d = 1.0 - (a + b) * x / (a + 1.0);
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..500 {
        let m = m as f64;
        let even = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
        for coef in [
            even,
            -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0)),
        ] {
            d = 1.0 + coef * d;
            if d.abs() < TINY {
                d = TINY;
            }
            c = 1.0 + coef / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            h *= d * c;
        }
        if (d * c - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// `ln Γ(x)` for `x > 0` (Lanczos, g = 7, 9 terms; relative error below 1e-13).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const COEF: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 - x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = COEF[0];
    for (i, c) in COEF.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1e-300)
    }

    #[test]
    fn ln_gamma_matches_factorials() {
        let mut fact = 1.0f64;
        for n in 1..20u32 {
            // Γ(n + 1) = n!
            fact *= n as f64;
            assert!(close(ln_gamma(n as f64 + 1.0), fact.ln(), 1e-12), "n = {n}");
        }
        assert!(close(
            ln_gamma(0.5),
            std::f64::consts::PI.sqrt().ln(),
            1e-12
        ));
    }

    #[test]
    fn mcnemar_small_cases_by_hand() {
        // n = 5, k = 0: 2 * (1/32).
        assert!(close(mcnemar_exact(0, 5), 2.0 / 32.0, 1e-12));
        // n = 4, k = 1: 2 * (1 + 4) / 16 = 0.625.
        assert!(close(mcnemar_exact(3, 1), 0.625, 1e-12));
        // Balanced: 1.
        assert_eq!(mcnemar_exact(7, 7), 1.0);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
    }

    #[test]
    fn paired_counts_and_a_symmetric_interval() {
        let pairs = [(true, true), (true, false), (false, true), (false, false)];
        let r = paired_rate(&pairs);
        assert_eq!((r.both, r.a_only, r.b_only, r.pairs), (1, 1, 1, 4));
        assert_eq!(r.difference.value, 0.0);
        assert!(close(-r.difference.lo, r.difference.hi, 1e-12));
        assert_eq!(r.p_value, 1.0);
    }

    #[test]
    fn paired_t_degenerate_cases() {
        assert_eq!(paired_mean(&[1.0, 2.0], &[1.0, 2.0]).p_value, 1.0);
        assert_eq!(paired_mean(&[2.0, 3.0], &[1.0, 2.0]).p_value, 0.0);
        assert_eq!(paired_mean(&[2.0], &[1.0]).pairs, 1);
    }

    #[test]
    fn t_tail_with_one_degree_of_freedom_is_cauchy() {
        // P(|T| >= t) for df = 1 is 1 - 2 atan(t) / π.
        for t in [0.1, 1.0, 3.0, 12.7] {
            let want = 1.0 - 2.0 * f64::atan(t) / std::f64::consts::PI;
            assert!(close(student_t_two_sided(t, 1.0), want, 1e-10), "t = {t}");
        }
    }

    /// Reference values from SciPy 1.x: `binomtest(k, n).pvalue`, `2 * t.sf(|t|, df)` and
    /// `ttest_rel(a, b)` with its `confidence_interval(0.95)`.
    #[test]
    fn matches_scipy() {
        for (k, n, want) in [
            (3, 20, 0.0025768280029296875),
            (40, 100, 0.05688793364098089),
            (127, 300, 0.009261206676410587),
            (12, 13, 0.00341796875),
            (500, 1100, 0.0028195449914364284),
            (2, 2, 0.5),
        ] {
            assert!(close(mcnemar_exact(k, n - k), want, 1e-9), "{k} of {n}");
        }
        for (t, df, want) in [
            (2.0, 10.0, 0.07338803477074037),
            (0.5, 299.0, 0.6174428478195647),
            (3.3, 299.0, 0.0010838473401874875),
            (-1.7, 4.0, 0.16435494127005),
        ] {
            assert!(
                close(student_t_two_sided(t, df), want, 1e-9),
                "t {t} df {df}"
            );
        }
        let a = [
            10.377, 9.604, 11.921, 10.315, 8.393, 11.085, 13.912, 12.841, 7.889, 6.204, 8.13,
            10.124, 3.025, 9.344, 6.262, 7.803, 8.367, 9.051, 11.235, 13.128, 9.614, 14.099, 8.004,
            11.055, 12.71,
        ];
        let b = [
            10.971, 9.361, 11.499, 10.357, 9.113, 10.575, 14.203, 13.182, 8.93, 6.919, 8.985, 9.97,
            3.395, 10.628, 8.255, 7.044, 10.381, 10.897, 12.516, 13.892, 9.8, 16.057, 10.464,
            13.357, 14.525,
        ];
        let r = paired_mean(&a, &b);
        assert!(close(r.p_value, 0.00017917785851135186, 1e-8));
        // The interval uses the tabled t quantile (2.064 for 24 df), SciPy the exact one.
        assert!(close(r.difference.lo, -1.2191084459888795, 1e-3));
        assert!(close(r.difference.hi, -0.4436115540111198, 1e-3));
    }

    #[test]
    fn positive_correlation_narrows_the_interval() {
        // 300 pairs, 120 successes in both, 30 only in a, 10 only in b.
        let mut pairs = vec![(true, true); 120];
        pairs.extend(vec![(true, false); 30]);
        pairs.extend(vec![(false, true); 10]);
        pairs.extend(vec![(false, false); 140]);
        let r = paired_rate(&pairs);
        let unpaired = crate::stats::rate_difference((150, 300), (130, 300));
        assert!(close(r.difference.value, unpaired.value, 1e-12));
        assert!(r.difference.lo > unpaired.lo && r.difference.hi < unpaired.hi);
        assert!(r.difference.lo > 0.0, "{:?}", r.difference);
        assert!(r.p_value < 0.01);
    }
}
