//! Statistics over raw 16-bit counts shared by [`ThermalFrame`](crate::frame::ThermalFrame)
//! and the preprocessors: extrema, the full 16-bit histogram, nearest-rank percentiles, mean
//! and standard deviation. Depends on nothing else in the crate.

/// The smallest and largest value; `(0, 0)` for an empty slice.
pub(crate) fn min_max(data: &[u16]) -> (u16, u16) {
    if data.is_empty() {
        return (0, 0);
    }
    // Sixteen independent lanes so the compiler vectorises the loop.
    let mut lo = [u16::MAX; 16];
    let mut hi = [0u16; 16];
    let chunks = data.chunks_exact(16);
    let rest = chunks.remainder();
    for c in chunks {
        for i in 0..16 {
            lo[i] = lo[i].min(c[i]);
            hi[i] = hi[i].max(c[i]);
        }
    }
    let mut min = lo.into_iter().min().unwrap_or(u16::MAX);
    let mut max = hi.into_iter().max().unwrap_or(0);
    for &v in rest {
        min = min.min(v);
        max = max.max(v);
    }
    (min, max)
}

/// A histogram of 16-bit counts over the value range `[offset, offset + bins.len())`.
#[derive(Clone, Debug)]
pub(crate) struct Histogram {
    /// The smallest value present (the value of bin 0).
    pub(crate) offset: u16,
    /// `bins[i]` = number of samples equal to `offset + i`.
    pub(crate) bins: Vec<u32>,
    /// Number of samples.
    pub(crate) total: u64,
}

impl Histogram {
    /// The histogram of `data`, spanning exactly its min..=max (one bin for a flat input,
    /// none for an empty one).
    pub(crate) fn of(data: &[u16]) -> Self {
        if data.is_empty() {
            return Self {
                offset: 0,
                bins: Vec::new(),
                total: 0,
            };
        }
        let (lo, hi) = min_max(data);
        let mut bins = vec![0u32; (hi - lo) as usize + 1];
        for &v in data {
            bins[(v - lo) as usize] += 1;
        }
        Self {
            offset: lo,
            bins,
            total: data.len() as u64,
        }
    }

    /// The nearest-rank percentile: the smallest value `v` such that at least `p` % of the
    /// samples are ≤ `v` (`p` is clamped to [0, 100]; p = 0 gives the minimum). `None` for
    /// an empty histogram.
    pub(crate) fn percentile(&self, p: f64) -> Option<u16> {
        if self.total == 0 {
            return None;
        }
        let p = if p.is_nan() { 0.0 } else { p.clamp(0.0, 100.0) };
        let rank = ((p / 100.0) * self.total as f64).ceil().max(1.0) as u64;
        let mut acc = 0u64;
        for (i, &c) in self.bins.iter().enumerate() {
            acc += u64::from(c);
            if acc >= rank {
                return Some(self.offset + i as u16);
            }
        }
        Some(self.offset + (self.bins.len() - 1) as u16)
    }
}

/// Mean and population standard deviation (σ with divisor n) of the counts; `(0, 0)` when
/// empty. Accumulated in f64, exact for any 16-bit frame size that fits in memory.
pub(crate) fn mean_std(data: &[u16]) -> (f64, f64) {
    if data.is_empty() {
        return (0.0, 0.0);
    }
    let (mut s, mut s2) = (0u64, 0u128);
    for &v in data {
        s += u64::from(v);
        s2 += u128::from(v) * u128::from(v);
    }
    let n = data.len() as f64;
    let mean = s as f64 / n;
    let var = (s2 as f64 / n - mean * mean).max(0.0);
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extrema_and_percentiles() {
        let data: Vec<u16> = (1..=100).collect();
        assert_eq!(min_max(&data), (1, 100));
        let h = Histogram::of(&data);
        assert_eq!(h.percentile(0.0), Some(1));
        assert_eq!(h.percentile(1.0), Some(1));
        assert_eq!(h.percentile(50.0), Some(50));
        assert_eq!(h.percentile(99.0), Some(99));
        assert_eq!(h.percentile(100.0), Some(100));
        assert_eq!(Histogram::of(&[]).percentile(50.0), None);
        let (m, s) = mean_std(&[2, 4, 4, 4, 5, 5, 7, 9]);
        assert_eq!((m, s), (5.0, 2.0));
    }
}
