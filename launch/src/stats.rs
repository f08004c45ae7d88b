//! The statistics of the study's results section: summaries, quantiles, rank correlations and
//! a least-squares line.
//!
//! Written here rather than taken from a crate because statrs has the distributions but not
//! the correlation tests, and because the exact conventions matter for comparing with the
//! study and with SciPy: sample standard deviation (n - 1), linear-interpolation quantiles
//! (NumPy's default, R's type 7), average ranks for ties, Kendall's tau-b. Every function is
//! checked against SciPy outputs in the tests below.

use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

/// Summary of the observed values of one metric.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (divisor n - 1); 0 for a single value.
    pub sd: f64,
    pub median: f64,
    pub q1: f64,
    pub q3: f64,
    pub min: f64,
    pub max: f64,
    /// sd / mean; NaN when the mean is 0.
    pub cv: f64,
}

/// `None` for an empty sample, since every figure of an empty sample would be made up.
pub fn summary(values: &[f64]) -> Option<Summary> {
    if values.is_empty() {
        return None;
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    Some(Summary {
        n,
        mean,
        sd,
        median: quantile_sorted(&sorted, 0.5),
        q1: quantile_sorted(&sorted, 0.25),
        q3: quantile_sorted(&sorted, 0.75),
        min: sorted[0],
        max: sorted[n - 1],
        cv: if mean != 0.0 { sd / mean } else { f64::NAN },
    })
}

/// Quantile `p` in [0, 1] of sorted, non-empty data by linear interpolation between order
/// statistics (NumPy's default, R's type 7).
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Quantile `p` of a sample in which `censored` further values are only known to exceed every
/// observed one (runs that never reached the event before the tick limit). `None` when the
/// quantile falls among the censored values, which is then all one can say ("more than the
/// limit"). Observed values must all lie below the censoring point, which holds for type I
/// censoring at the tick limit.
pub fn censored_quantile(observed: &[f64], censored: usize, p: f64) -> Option<f64> {
    let n = observed.len() + censored;
    if n == 0 {
        return None;
    }
    let h = (n - 1) as f64 * p.clamp(0.0, 1.0);
    // Interpolation needs both neighbours observed.
    if h.ceil() as usize >= observed.len() {
        return None;
    }
    let mut sorted = observed.to_vec();
    sorted.sort_by(f64::total_cmp);
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// A correlation coefficient with its two-sided p-value.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Correlation {
    pub n: usize,
    pub coefficient: f64,
    /// The test statistic: t with n - 2 df (Pearson, Spearman) or z (Kendall).
    pub statistic: f64,
    pub p_value: f64,
}

/// Pearson's r with the t test (t = r sqrt(n-2) / sqrt(1-r^2), n - 2 df), as
/// `scipy.stats.pearsonr`. `None` below 3 pairs or when a variable is constant.
pub fn pearson(x: &[f64], y: &[f64]) -> Option<Correlation> {
    let r = pearson_r(x, y)?;
    t_test(r, x.len())
}

/// Means and centred sums of squares and products of paired samples (non-empty), which both
/// Pearson's r and the least-squares fit are made of.
struct Moments {
    mx: f64,
    my: f64,
    sxy: f64,
    sxx: f64,
    syy: f64,
}

fn moments(x: &[f64], y: &[f64]) -> Moments {
    let n = x.len();
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx).powi(2);
        syy += (b - my).powi(2);
    }
    Moments {
        mx,
        my,
        sxy,
        sxx,
        syy,
    }
}

fn pearson_r(x: &[f64], y: &[f64]) -> Option<f64> {
    assert_eq!(x.len(), y.len(), "paired samples");
    let n = x.len();
    if n < 3 {
        return None;
    }
    let Moments { sxy, sxx, syy, .. } = moments(x, y);
    if sxx == 0.0 || syy == 0.0 {
        return None;
    }
    Some((sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

fn t_test(r: f64, n: usize) -> Option<Correlation> {
    let df = (n - 2) as f64;
    let (t, p) = if r.abs() >= 1.0 {
        (f64::INFINITY.copysign(r), 0.0)
    } else {
        let t = r * (df / (1.0 - r * r)).sqrt();
        let dist = StudentsT::new(0.0, 1.0, df).ok()?;
        (t, (2.0 * dist.sf(t.abs())).min(1.0))
    };
    Some(Correlation {
        n,
        coefficient: r,
        statistic: t,
        p_value: p,
    })
}

/// Ranks from 1, ties given the average of the ranks they span (`scipy.stats.rankdata`).
pub fn average_ranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && values[order[j + 1]] == values[order[i]] {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            ranks[k] = rank;
        }
        i = j + 1;
    }
    ranks
}

/// Spearman's rho (Pearson's r of the average ranks) with the same t approximation, as
/// `scipy.stats.spearmanr`.
pub fn spearman(x: &[f64], y: &[f64]) -> Option<Correlation> {
    pearson(&average_ranks(x), &average_ranks(y))
}

/// Kendall's tau-b with the normal approximation of S = concordant - discordant, its variance
/// corrected for ties in both variables (Kendall 1970; the formula of
/// `scipy.stats.kendalltau(method="asymptotic")`):
///
/// var(S) = (n(n-1)(2n+5) - sum_x t(t-1)(2t+5) - sum_y u(u-1)(2u+5)) / 18
///        + sum_x t(t-1) * sum_y u(u-1) / (2 n(n-1))
///        + sum_x t(t-1)(t-2) * sum_y u(u-1)(u-2) / (9 n(n-1)(n-2))
///
/// with t, u the sizes of the tie groups; z = S / sqrt(var(S)), p two-sided. O(n^2), which is
/// nothing for a few hundred runs. `None` below 3 pairs or when a variable is constant.
pub fn kendall_tau_b(x: &[f64], y: &[f64]) -> Option<Correlation> {
    assert_eq!(x.len(), y.len(), "paired samples");
    let n = x.len();
    if n < 3 {
        return None;
    }
    let mut s: i64 = 0;
    for i in 0..n {
        for j in i + 1..n {
            let dx = (x[i] - x[j]).signum_or_zero();
            let dy = (y[i] - y[j]).signum_or_zero();
            s += (dx * dy) as i64;
        }
    }
    let (xt, x0, x1) = tie_sums(x);
    let (yt, y0, y1) = tie_sums(y);
    let nf = n as f64;
    let pairs = nf * (nf - 1.0) / 2.0;
    if xt >= pairs || yt >= pairs {
        return None;
    }
    let tau = s as f64 / ((pairs - xt).sqrt() * (pairs - yt).sqrt());
    let m = nf * (nf - 1.0);
    let var = (m * (2.0 * nf + 5.0) - x1 - y1) / 18.0
        + (2.0 * xt) * (2.0 * yt) / (2.0 * m)
        + x0 * y0 / (9.0 * m * (nf - 2.0));
    let z = s as f64 / var.sqrt();
    let normal = Normal::new(0.0, 1.0).ok()?;
    Some(Correlation {
        n,
        coefficient: tau.clamp(-1.0, 1.0),
        statistic: z,
        p_value: (2.0 * normal.sf(z.abs())).min(1.0),
    })
}

trait SignumOrZero {
    fn signum_or_zero(self) -> i32;
}

impl SignumOrZero for f64 {
    fn signum_or_zero(self) -> i32 {
        if self > 0.0 {
            1
        } else if self < 0.0 {
            -1
        } else {
            0
        }
    }
}

/// Over the tie groups of size t: sum t(t-1)/2, sum t(t-1)(t-2), sum t(t-1)(2t+5).
fn tie_sums(values: &[f64]) -> (f64, f64, f64) {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let (mut pairs, mut v0, mut v1) = (0.0, 0.0, 0.0);
    let mut i = 0;
    while i < sorted.len() {
        let mut j = i + 1;
        while j < sorted.len() && sorted[j] == sorted[i] {
            j += 1;
        }
        let t = (j - i) as f64;
        pairs += t * (t - 1.0) / 2.0;
        v0 += t * (t - 1.0) * (t - 2.0);
        v1 += t * (t - 1.0) * (2.0 * t + 5.0);
        i = j;
    }
    (pairs, v0, v1)
}

/// The ordinary least-squares line y = intercept + slope x.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LinearFit {
    pub n: usize,
    pub slope: f64,
    pub intercept: f64,
    pub r_squared: f64,
    /// Standard error of the slope (n - 2 df); NaN below 3 points.
    pub slope_stderr: f64,
}

/// `None` below 2 points or when x is constant.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<LinearFit> {
    assert_eq!(x.len(), y.len(), "paired samples");
    let n = x.len();
    if n < 2 {
        return None;
    }
    let Moments {
        mx,
        my,
        sxy,
        sxx,
        syy,
    } = moments(x, y);
    if sxx == 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let r_squared = if syy == 0.0 {
        1.0
    } else {
        sxy * sxy / (sxx * syy)
    };
    let slope_stderr = if n > 2 {
        let residual = (syy - slope * sxy).max(0.0);
        (residual / (n - 2) as f64 / sxx).sqrt()
    } else {
        f64::NAN
    };
    Some(LinearFit {
        n,
        slope,
        intercept: my - slope * mx,
        r_squared,
        slope_stderr,
    })
}

/// Wilson score interval for a proportion k / n at 95 % (z = 1.959964): says whether the
/// study's "about 75 %" is compatible with what we measured, without pretending 50 runs pin
/// the fraction down to a percent.
pub fn wilson_interval(k: usize, n: usize) -> Option<(f64, f64)> {
    if n == 0 {
        return None;
    }
    let z = 1.959_963_984_540_054_f64;
    let nf = n as f64;
    let p = k as f64 / nf;
    let denom = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / denom;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
    // At k = 0 or k = n the bound is exactly 0 or 1; rounding would leave it a hair off.
    let lo = if k == 0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let hi = if k == n {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    Some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-300)
    }

    macro_rules! assert_close {
        ($a:expr, $b:expr) => {
            assert_close!($a, $b, 1e-9)
        };
        ($a:expr, $b:expr, $rel:expr) => {{
            let (a, b) = ($a, $b);
            assert!(close(a, b, $rel), "{} = {a}, expected {b}", stringify!($a));
        }};
    }

    // A made-up study: robots in chain (one tie at 35) and completion ticks.
    const X: [f64; 10] = [31., 35., 38., 33., 41., 36., 30., 39., 35., 37.];
    const Y: [f64; 10] = [
        12000., 18500., 26000., 15000., 41000., 17000., 11000., 29000., 22000., 19500.,
    ];
    // Ties in both variables.
    const X2: [f64; 8] = [1., 2., 2., 3., 3., 3., 4., 5.];
    const Y2: [f64; 8] = [2., 1., 3., 3., 4., 4., 6., 5.];

    /// NumPy 2.4.6: a.mean(), a.std(ddof=1), np.median(a), np.percentile(a, [25, 75]),
    /// a.std(ddof=1) / a.mean().
    #[test]
    fn summary_matches_numpy() {
        let s = summary(&X).unwrap();
        assert_eq!(s.n, 10);
        assert_close!(s.mean, 35.5);
        assert_close!(s.sd, 3.4721111093332766);
        assert_close!(s.median, 35.5);
        assert_close!(s.q1, 33.5);
        assert_close!(s.q3, 37.75);
        assert_close!(s.cv, 0.09780594674178245);
        assert_eq!((s.min, s.max), (30.0, 41.0));
        let s = summary(&Y).unwrap();
        assert_close!(s.mean, 21100.0);
        assert_close!(s.sd, 9014.802641581604);
        assert_close!(s.median, 19000.0);
        assert_close!(s.q1, 15500.0);
        assert_close!(s.q3, 25000.0);
        assert_close!(s.cv, 0.4272418313545784);
        assert!(summary(&[]).is_none());
        let one = summary(&[7.0]).unwrap();
        assert_eq!((one.sd, one.median, one.cv), (0.0, 7.0, 0.0));
    }

    /// np.percentile([3, 1, 2, 10], [0, 10, 25, 50, 75, 90, 100]) =
    /// [1.0, 1.3, 1.75, 2.5, 4.75, 7.9, 10.0] (NumPy 2.4.6).
    #[test]
    fn quantiles_match_numpy() {
        let sorted = [1.0, 2.0, 3.0, 10.0];
        let expected = [1.0, 1.3, 1.75, 2.5, 4.75, 7.9, 10.0];
        for (p, e) in [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0].iter().zip(expected) {
            assert_close!(quantile_sorted(&sorted, *p), e, 1e-12);
        }
    }

    #[test]
    fn censored_quantiles_are_known_only_below_the_censored_tail() {
        // 6 observed, 4 censored: n = 10, the median sits at h = 4.5, between the 5th and
        // the 6th observed value; the 75th percentile (h = 6.75) needs censored ones.
        let obs = [6.0, 1.0, 5.0, 2.0, 4.0, 3.0];
        assert_eq!(censored_quantile(&obs, 4, 0.5), Some(5.5));
        assert_eq!(censored_quantile(&obs, 4, 0.25), Some(3.25));
        assert_eq!(censored_quantile(&obs, 4, 0.75), None);
        assert_eq!(censored_quantile(&obs, 0, 0.5), Some(3.5));
        assert_eq!(censored_quantile(&[], 3, 0.5), None);
    }

    /// scipy.stats.pearsonr(X, Y) = (0.9140814303186564, p = 0.0002146994171911902);
    /// pearsonr(X2, Y2) = (0.8219529433756428, p = 0.01229340392829534) (SciPy 1.17.1).
    #[test]
    fn pearson_matches_scipy() {
        let c = pearson(&X, &Y).unwrap();
        assert_close!(c.coefficient, 0.9140814303186564);
        assert_close!(c.p_value, 0.0002146994171911902, 1e-6);
        let c = pearson(&X2, &Y2).unwrap();
        assert_close!(c.coefficient, 0.8219529433756428);
        assert_close!(c.p_value, 0.01229340392829534, 1e-6);
        assert!(pearson(&[1.0, 2.0], &[3.0, 4.0]).is_none());
        assert!(pearson(&[1.0, 1.0, 1.0], &[3.0, 4.0, 5.0]).is_none());
    }

    /// scipy.stats.rankdata([1, 2, 2, 3, 3, 3, 4, 5]) = [1, 2.5, 2.5, 5, 5, 5, 7, 8].
    #[test]
    fn ranks_average_ties() {
        assert_eq!(
            average_ranks(&X2),
            vec![1.0, 2.5, 2.5, 5.0, 5.0, 5.0, 7.0, 8.0]
        );
    }

    /// scipy.stats.spearmanr(X, Y) = (0.9300954818304988, p = 9.596084056886826e-05);
    /// spearmanr(X2, Y2) = (0.8883529931533871, p = 0.0031943872996115182) (SciPy 1.17.1).
    #[test]
    fn spearman_matches_scipy() {
        let c = spearman(&X, &Y).unwrap();
        assert_close!(c.coefficient, 0.9300954818304988);
        assert_close!(c.p_value, 9.596084056886826e-05, 1e-6);
        let c = spearman(&X2, &Y2).unwrap();
        assert_close!(c.coefficient, 0.8883529931533871);
        assert_close!(c.p_value, 0.0031943872996115182, 1e-6);
    }

    /// scipy.stats.kendalltau(X, Y, method="asymptotic") = (0.8539864924534399,
    /// p = 0.0006436975254696864); on (X2, Y2) = (0.760608730574164, p = 0.013338990472527654);
    /// on ([5, 1, 4, 2, 3], [1, 5, 2, 4, 3.5]) = (-1.0, p = 0.014305878435429648)
    /// (SciPy 1.17.1; its default method="auto" would use the exact distribution for small
    /// samples without ties, which we do not).
    #[test]
    fn kendall_matches_scipy() {
        let c = kendall_tau_b(&X, &Y).unwrap();
        assert_close!(c.coefficient, 0.8539864924534399);
        assert_close!(c.p_value, 0.0006436975254696864, 1e-6);
        let c = kendall_tau_b(&X2, &Y2).unwrap();
        assert_close!(c.coefficient, 0.760608730574164);
        assert_close!(c.p_value, 0.013338990472527654, 1e-6);
        let c = kendall_tau_b(&[5., 1., 4., 2., 3.], &[1., 5., 2., 4., 3.5]).unwrap();
        assert_close!(c.coefficient, -1.0);
        assert_close!(c.p_value, 0.014305878435429648, 1e-6);
        assert!(kendall_tau_b(&[2.0, 2.0, 2.0], &[1.0, 2.0, 3.0]).is_none());
    }

    /// scipy.stats.linregress(X, Y): slope = 2373.2718894009213,
    /// intercept = -63151.15207373271, rvalue = 0.9140814303186564, stderr = 372.255685628872
    /// (SciPy 1.17.1).
    #[test]
    fn linear_fit_matches_scipy() {
        let f = linear_fit(&X, &Y).unwrap();
        assert_close!(f.slope, 2373.2718894009213);
        assert_close!(f.intercept, -63151.15207373271);
        assert_close!(f.r_squared, 0.9140814303186564_f64.powi(2));
        assert_close!(f.slope_stderr, 372.255685628872, 1e-8);
        assert!(linear_fit(&[1.0, 1.0], &[1.0, 2.0]).is_none());
    }

    /// scipy.stats.binomtest(38, 50).proportion_ci(method="wilson") =
    /// (0.6258731624205707, 0.8570260860300827); for k = 0: (0.0, 0.07134759913335872)
    /// (SciPy 1.17.1).
    #[test]
    fn wilson_interval_is_the_score_interval() {
        let (lo, hi) = wilson_interval(38, 50).unwrap();
        assert_close!(lo, 0.6258731624205707, 1e-6);
        assert_close!(hi, 0.8570260860300827, 1e-6);
        let (lo, hi) = wilson_interval(0, 50).unwrap();
        assert_eq!(lo, 0.0);
        assert_close!(hi, 0.07134759913335872, 1e-6);
        assert!(wilson_interval(0, 0).is_none());
    }
}
