//! Streaming statistics with memory independent of the number of samples.

use serde::Serialize;

/// Count, mean, standard deviation, minimum and maximum (Welford).
#[derive(Debug, Clone, Copy, Default)]
pub struct Running {
    n: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
}

impl Running {
    pub fn push(&mut self, x: f64) {
        if !x.is_finite() {
            return;
        }
        self.n += 1;
        if self.n == 1 {
            self.min = x;
            self.max = x;
        } else {
            self.min = self.min.min(x);
            self.max = self.max.max(x);
        }
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    pub fn count(&self) -> u64 {
        self.n
    }

    pub fn mean(&self) -> Option<f64> {
        (self.n > 0).then_some(self.mean)
    }

    /// Sample standard deviation (n − 1).
    pub fn sd(&self) -> Option<f64> {
        (self.n > 1).then(|| (self.m2 / (self.n - 1) as f64).sqrt())
    }

    pub fn min(&self) -> Option<f64> {
        (self.n > 0).then_some(self.min)
    }

    pub fn max(&self) -> Option<f64> {
        (self.n > 0).then_some(self.max)
    }

    /// Root mean square of the samples.
    pub fn rms(&self) -> Option<f64> {
        (self.n > 0).then(|| {
            let var = self.m2 / self.n as f64;
            (var + self.mean * self.mean).sqrt()
        })
    }

    pub fn summary(&self) -> Summary {
        Summary {
            count: self.n,
            mean: self.mean(),
            sd: self.sd(),
            min: self.min(),
            max: self.max(),
        }
    }
}

/// The JSON form of [`Running`].
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Summary {
    pub count: u64,
    pub mean: Option<f64>,
    pub sd: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// Fixed-width histogram on [lo, lo + width·bins) with under- and overflow counts.
#[derive(Debug, Clone)]
pub struct Histogram {
    pub lo: f64,
    pub width: f64,
    pub counts: Vec<u64>,
    pub under: u64,
    pub over: u64,
    pub total: u64,
}

impl Histogram {
    pub fn new(lo: f64, width: f64, bins: usize) -> Self {
        Histogram {
            lo,
            width,
            counts: vec![0; bins],
            under: 0,
            over: 0,
            total: 0,
        }
    }

    pub fn push(&mut self, x: f64) {
        if !x.is_finite() {
            return;
        }
        self.total += 1;
        let k = ((x - self.lo) / self.width).floor();
        if k < 0.0 {
            self.under += 1;
        } else if k >= self.counts.len() as f64 {
            self.over += 1;
        } else {
            self.counts[k as usize] += 1;
        }
    }

    /// The q-quantile (0..=1), to one bin width (bin centres); `None` when empty or when
    /// it falls in the under/overflow.
    pub fn quantile(&self, q: f64) -> Option<f64> {
        if self.total == 0 {
            return None;
        }
        let target = (q.clamp(0.0, 1.0) * self.total as f64).ceil().max(1.0) as u64;
        let mut seen = self.under;
        if seen >= target {
            return None;
        }
        for (i, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= target {
                return Some(self.lo + (i as f64 + 0.5) * self.width);
            }
        }
        None
    }
}

/// Counts in logarithmic bins: `per_decade` bins per factor of 10 from `lo` to `hi`
/// (values ≤ 0 or below `lo` in `under`, at or above `hi` in `over`). For a latency whose
/// tail spans decades, which a linear axis hides.
#[derive(Debug, Clone, PartialEq)]
pub struct LogHistogram {
    pub lo: f64,
    pub per_decade: usize,
    pub counts: Vec<u64>,
    pub under: u64,
    pub over: u64,
}

impl LogHistogram {
    pub fn new(lo: f64, hi: f64, per_decade: usize) -> Self {
        let bins = ((hi / lo).log10() * per_decade as f64).ceil().max(1.0) as usize;
        LogHistogram {
            lo,
            per_decade: per_decade.max(1),
            counts: vec![0; bins],
            under: 0,
            over: 0,
        }
    }

    /// Lower and upper edge of bin `i`: lo·10^(i/per_decade) … lo·10^((i+1)/per_decade).
    pub fn edges(&self, i: usize) -> (f64, f64) {
        let e = |k: usize| self.lo * 10f64.powf(k as f64 / self.per_decade as f64);
        (e(i), e(i + 1))
    }

    pub fn push(&mut self, x: f64) {
        if x.is_nan() {
            return;
        }
        if x < self.lo {
            self.under += 1;
            return;
        }
        let k = ((x / self.lo).log10() * self.per_decade as f64).floor();
        if k >= self.counts.len() as f64 {
            self.over += 1;
        } else {
            self.counts[k as usize] += 1;
        }
    }

    pub fn total(&self) -> u64 {
        self.counts.iter().sum::<u64>() + self.under + self.over
    }
}

/// Min/max envelope of `N` channels over time in at most `cap` bins: when time runs past
/// the last bin, neighbouring bins merge and the width doubles. Memory is O(cap).
#[derive(Debug, Clone)]
pub struct Envelope<const N: usize> {
    t0: Option<f64>,
    width: f64,
    cap: usize,
    bins: Vec<Option<[(f64, f64); N]>>,
}

impl<const N: usize> Envelope<N> {
    pub fn new(initial_width: f64, cap: usize) -> Self {
        Envelope {
            t0: None,
            width: initial_width,
            cap: cap.max(2) & !1,
            bins: Vec::new(),
        }
    }

    pub fn push(&mut self, t: f64, values: [f64; N]) {
        if !t.is_finite() {
            return;
        }
        let t0 = *self.t0.get_or_insert(t);
        if t < t0 {
            return;
        }
        let mut k = ((t - t0) / self.width) as usize;
        while k >= self.cap {
            self.merge();
            k = ((t - t0) / self.width) as usize;
        }
        if self.bins.len() <= k {
            self.bins.resize(k + 1, None);
        }
        let bin = self.bins[k].get_or_insert([(f64::INFINITY, f64::NEG_INFINITY); N]);
        for (slot, v) in bin.iter_mut().zip(values) {
            if v.is_finite() {
                slot.0 = slot.0.min(v);
                slot.1 = slot.1.max(v);
            }
        }
    }

    fn merge(&mut self) {
        let merged: Vec<_> = self
            .bins
            .chunks(2)
            .map(|pair| {
                let mut out: Option<[(f64, f64); N]> = None;
                for b in pair.iter().flatten() {
                    let o = out.get_or_insert([(f64::INFINITY, f64::NEG_INFINITY); N]);
                    for (slot, v) in o.iter_mut().zip(b) {
                        slot.0 = slot.0.min(v.0);
                        slot.1 = slot.1.max(v.1);
                    }
                }
                out
            })
            .collect();
        self.bins = merged;
        self.width *= 2.0;
    }

    /// (bin start time, per channel (min, max)) of the filled bins.
    pub fn points(&self) -> Vec<(f64, [(f64, f64); N])> {
        let t0 = self.t0.unwrap_or(0.0);
        self.bins
            .iter()
            .enumerate()
            .filter_map(|(i, b)| b.map(|b| (t0 + i as f64 * self.width, b)))
            .collect()
    }

    pub fn width(&self) -> f64 {
        self.width
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_bins_hold_each_value_between_their_edges() {
        let mut h = LogHistogram::new(1e-6, 1.0, 20);
        assert_eq!(h.counts.len(), 120);
        let values = [2.31e-4, 4.12e-4, 1.873e-3, 0.5, 1e-6];
        for v in values {
            h.push(v);
            let i = h.counts.iter().position(|&c| c > 0).unwrap();
            let (a, b) = h.edges(i);
            assert!(a <= v * (1.0 + 1e-12) && v < b, "{v} in [{a}, {b})");
            h.counts.iter_mut().for_each(|c| *c = 0);
        }
        h.push(0.0);
        h.push(2.0);
        assert_eq!((h.under, h.over, h.total()), (1, 1, 2));
        // 20 bins per decade: each edge is 10^(1/20) times the previous one.
        let (a, b) = h.edges(7);
        assert!((b / a - 10f64.powf(0.05)).abs() < 1e-12);
    }

    #[test]
    fn running_matches_closed_form() {
        let mut r = Running::default();
        for x in [1.0, 2.0, 3.0, 4.0] {
            r.push(x);
        }
        r.push(f64::NAN);
        assert_eq!(r.count(), 4);
        assert!((r.mean().unwrap() - 2.5).abs() < 1e-12);
        assert!((r.sd().unwrap() - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((r.rms().unwrap() - 7.5f64.sqrt()).abs() < 1e-12);
        assert_eq!((r.min(), r.max()), (Some(1.0), Some(4.0)));
    }

    #[test]
    fn histogram_quantiles() {
        let mut h = Histogram::new(0.0, 0.1, 100);
        for i in 0..1000 {
            h.push(i as f64 / 100.0); // 0 .. 9.99 uniformly
        }
        let p50 = h.quantile(0.5).unwrap();
        assert!((p50 - 5.0).abs() <= 0.1, "{p50}");
        h.push(100.0);
        assert_eq!(h.over, 1);
    }

    #[test]
    fn envelope_keeps_extremes_and_bounded_size() {
        let mut e = Envelope::<1>::new(0.01, 64);
        for i in 0..100_000 {
            let t = i as f64 * 0.001;
            e.push(t, [(t * 7.0).sin()]);
        }
        let pts = e.points();
        assert!(pts.len() <= 64);
        let max = pts.iter().map(|p| p.1[0].1).fold(f64::MIN, f64::max);
        let min = pts.iter().map(|p| p.1[0].0).fold(f64::MAX, f64::min);
        assert!(max > 0.999 && min < -0.999);
        assert!(pts.last().unwrap().0 <= 100.0);
    }
}
