//! Timing summaries: medians and best of repeated measurements, and quantiles
//! of a run of any length in fixed memory.

/// Median of `v` (mean of the middle two for even counts); NaN when empty.
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Smallest element of `v`; NaN when empty.
pub fn best(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NAN, f64::min)
}

/// Quantiles of a stream of positive figures (frame times in ms) in fixed
/// memory, for summaries of runs of any length (a viewer left open for a day
/// must not keep every frame's time): counts in bins 0.1 % wide on a log scale
/// from 10⁻³ to 10⁶, a figure outside counting at that end. A quantile is the
/// geometric centre of its bin, within 0.05 % of the exact nearest-rank one
/// (and never above the maximum); the count, the maximum and the 1.0 quantile
/// are exact.
#[derive(Clone, Debug)]
pub struct Histogram {
    counts: Box<[u32]>,
    n: u64,
    max: f64,
}

impl Histogram {
    const LO: f64 = 1e-3;
    const HI: f64 = 1e6;
    const STEP: f64 = 1.001;

    pub fn new() -> Histogram {
        let bins = ((Self::HI / Self::LO).ln() / Self::STEP.ln()).ceil() as usize;
        Histogram { counts: vec![0; bins].into_boxed_slice(), n: 0, max: f64::NAN }
    }

    fn bin(&self, v: f64) -> usize {
        // NaN and figures at or below LO land in bin 0 (`as` saturates).
        (((v / Self::LO).ln() / Self::STEP.ln()) as usize).min(self.counts.len() - 1)
    }

    pub fn add(&mut self, v: f64) {
        let i = self.bin(v);
        self.counts[i] = self.counts[i].saturating_add(1);
        self.n += 1;
        self.max = self.max.max(v);
    }

    pub fn count(&self) -> u64 {
        self.n
    }

    /// The largest figure added; NaN when empty.
    pub fn max(&self) -> f64 {
        self.max
    }

    /// The nearest-rank `q` quantile (0.5 the median), to the bin; NaN when empty.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        let rank = ((q * self.n as f64).ceil() as u64).clamp(1, self.n);
        if rank == self.n {
            return self.max;
        }
        let mut seen = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c as u64;
            if seen >= rank {
                return (Self::LO * Self::STEP.powf(i as f64 + 0.5)).min(self.max);
            }
        }
        self.max
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram::new()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn median_and_best() {
        assert_eq!(super::median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(super::median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(super::best(&[4.0, 1.0, 2.0]), 1.0);
        assert!(super::median(&[]).is_nan());
    }

    #[test]
    fn histogram_quantiles_are_within_a_bin_of_the_exact_ones_in_fixed_memory() {
        let mut h = super::Histogram::new();
        assert!(h.quantile(0.5).is_nan() && h.max().is_nan());
        let bins = h.counts.len();
        assert!(bins * 4 < 100_000, "{bins} bins");
        let mut v: Vec<f64> = Vec::new();
        let mut x = 0x9e3779b97f4a7c15u64;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            // 0.1 ms to 1 s, log-uniform.
            let f = 0.1 * 10f64.powf(4.0 * (x >> 11) as f64 / (1u64 << 53) as f64);
            h.add(f);
            v.push(f);
        }
        assert_eq!(h.counts.len(), bins, "no growth with the count");
        assert_eq!(h.count(), 200_000);
        v.sort_by(|a, b| a.total_cmp(b));
        assert_eq!(h.max(), v[v.len() - 1]);
        for q in [0.0, 0.1, 0.5, 0.9, 0.99, 1.0] {
            let exact = v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
            let got = h.quantile(q);
            assert!((got / exact - 1.0).abs() < 5.1e-4, "q {q}: {got} vs {exact}");
        }
        // Nearest rank, as the viewer's summary always took it.
        let mut t = super::Histogram::new();
        (1..=10).for_each(|i| t.add(f64::from(i)));
        assert!((t.quantile(0.9) / 9.0 - 1.0).abs() < 5.1e-4);
        assert_eq!(t.quantile(1.0), 10.0);
        // Out of range and NaN count at the ends.
        t.add(0.0);
        t.add(f64::NAN);
        t.add(1e9);
        assert_eq!((t.count(), t.max()), (13, 1e9));
    }
}
