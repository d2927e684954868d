//! The per-point statistics of a robust sweep over its ok samples: mean,
//! sample standard deviation, quantiles by linear interpolation between order
//! statistics (numpy's default, Hyndman and Fan's type 7), the maximum, and
//! the Monte Carlo standard error of the mean.

/// One statistic of `[robust] statistics`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Statistic {
    Mean,
    Sd,
    /// The quantile at p ∈ [0, 1] (`p05` is 0.05).
    Quantile(f64),
    Max,
    Min,
    /// s/√n, the Monte Carlo standard error of the mean: always written
    /// beside the listed statistics, never listed.
    MeanSe,
}

/// The statistics written when the file names none.
pub const DEFAULT: [&str; 6] = ["mean", "sd", "p05", "p50", "p95", "max"];

impl Statistic {
    /// The name [`Statistic::parse`] reads (`mean_se` included).
    pub fn name(self) -> String {
        match self {
            Statistic::Mean => "mean".into(),
            Statistic::Sd => "sd".into(),
            Statistic::Min => "min".into(),
            Statistic::Max => "max".into(),
            Statistic::MeanSe => "mean_se".into(),
            Statistic::Quantile(p) => format!("p{:02}", (p * 100.0).round() as usize),
        }
    }

    /// `mean`, `sd`, `max`, `min`, `mean_se` or `pNN` (NN = 00…100, a
    /// percentage).
    pub fn parse(name: &str) -> Option<Statistic> {
        match name {
            "mean" => Some(Statistic::Mean),
            "sd" => Some(Statistic::Sd),
            "max" => Some(Statistic::Max),
            "min" => Some(Statistic::Min),
            "mean_se" => Some(Statistic::MeanSe),
            _ => {
                let digits = name.strip_prefix('p')?;
                let pct: u32 = (digits.len() == 2 || digits == "100")
                    .then(|| digits.parse().ok())
                    .flatten()?;
                (pct <= 100).then_some(Statistic::Quantile(f64::from(pct) / 100.0))
            }
        }
    }

    /// The statistic of `x` (sorted ascending, not empty; `Sd` needs two).
    pub fn of(self, x: &[f64]) -> Option<f64> {
        match self {
            Statistic::Mean => Some(mean(x)),
            Statistic::Sd => sd(x),
            Statistic::Quantile(p) => Some(quantile(x, p)),
            Statistic::Max => x.last().copied(),
            Statistic::Min => x.first().copied(),
            Statistic::MeanSe => mean_se(x),
        }
    }
}

/// (1/n) Σ x_i.
pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// √(Σ (x_i − x̄)² / (n − 1)); None below two samples.
pub fn sd(x: &[f64]) -> Option<f64> {
    if x.len() < 2 {
        return None;
    }
    let m = mean(x);
    let ss: f64 = x.iter().map(|v| (v - m) * (v - m)).sum();
    Some((ss / (x.len() - 1) as f64).sqrt())
}

/// s/√n: the Monte Carlo standard error of the mean.
pub fn mean_se(x: &[f64]) -> Option<f64> {
    sd(x).map(|s| s / (x.len() as f64).sqrt())
}

/// Type 7: h = (n − 1)·p, Q = x_⌊h⌋ + (h − ⌊h⌋)(x_⌊h⌋+1 − x_⌊h⌋), x sorted.
pub fn quantile(x: &[f64], p: f64) -> f64 {
    let h = (x.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(x.len() - 1);
    x[lo] + (h - lo as f64) * (x[hi] - x[lo])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse() {
        assert_eq!(Statistic::parse("p05"), Some(Statistic::Quantile(0.05)));
        assert_eq!(Statistic::parse("p100"), Some(Statistic::Quantile(1.0)));
        assert_eq!(Statistic::parse("p5"), None);
        assert_eq!(Statistic::parse("p101"), None);
        assert_eq!(Statistic::parse("median"), None);
        assert!(DEFAULT.iter().all(|n| Statistic::parse(n).is_some()));
        let every = [
            Statistic::Mean,
            Statistic::Sd,
            Statistic::Min,
            Statistic::Max,
            Statistic::MeanSe,
        ]
        .into_iter()
        .chain((0..=100).map(|p| Statistic::Quantile(p as f64 / 100.0)));
        for s in every {
            assert_eq!(Statistic::parse(&s.name()), Some(s), "{}", s.name());
        }
    }

    /// numpy: np.quantile([1, 2, 4, 8, 16], [0.05, 0.5, 0.95, 0.3]) =
    /// [1.2, 4.0, 14.4, 2.4]; np.std(x, ddof=1) = 6.0992; mean 6.2.
    #[test]
    fn statistics_against_closed_forms() {
        let x = [1.0, 2.0, 4.0, 8.0, 16.0];
        for (p, want) in [(0.05, 1.2), (0.5, 4.0), (0.95, 14.4), (0.3, 2.4)] {
            assert!((quantile(&x, p) - want).abs() < 1e-12, "p = {p}");
        }
        assert_eq!(quantile(&x, 0.0), 1.0);
        assert_eq!(quantile(&x, 1.0), 16.0);
        assert!((mean(&x) - 6.2).abs() < 1e-15);
        // Σ(x − 6.2)² = 148.8, / 4 = 37.2.
        assert!((sd(&x).unwrap() - 37.2f64.sqrt()).abs() < 1e-12);
        assert!((mean_se(&x).unwrap() - (37.2f64 / 5.0).sqrt()).abs() < 1e-12);
        assert_eq!(sd(&[3.0]), None);
        assert_eq!(quantile(&[3.0], 0.95), 3.0);
    }
}
