//! Latency series for benchmarks and the real-time runner: samples in nanoseconds, exact
//! quantiles, and a histogram with log-spaced bins. Storage is reserved up front, so recording
//! a sample in a real-time loop does not allocate (until the reserved length is exceeded).

use std::string::String;
use std::vec::Vec;

/// Bin edges of [`LatencySeries::histogram`], ns: `100 * 2^(k/2)`, k = 0..=30 (100 ns to
/// 3.3 ms), then one overflow bin.
pub fn bin_edges_ns() -> [f64; 31] {
    core::array::from_fn(|k| 100.0 * libm::pow(2.0, k as f64 / 2.0))
}

/// One named series of latencies.
#[derive(Debug, Clone, PartialEq)]
pub struct LatencySeries {
    /// What was timed.
    pub name: String,
    /// The samples, ns (saturated at `u32::MAX`, 4.3 s).
    pub ns: Vec<u32>,
}

/// Median, p99, p99.9 and max of a series, microseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatencySummary {
    /// Samples.
    pub count: usize,
    /// Median, us.
    pub median_us: f64,
    /// 99th percentile, us.
    pub p99_us: f64,
    /// 99.9th percentile, us.
    pub p999_us: f64,
    /// Largest, us.
    pub max_us: f64,
}

impl LatencySeries {
    /// An empty series with room for `capacity` samples.
    pub fn with_capacity(name: &str, capacity: usize) -> Self {
        Self {
            name: name.into(),
            ns: Vec::with_capacity(capacity),
        }
    }

    /// Records one sample, ns.
    pub fn record(&mut self, ns: u128) {
        self.ns.push(u32::try_from(ns).unwrap_or(u32::MAX));
    }

    /// Exact quantiles (nearest rank); NaN for an empty series.
    pub fn summary(&self) -> LatencySummary {
        let mut s = self.ns.clone();
        s.sort_unstable();
        let q = |p: f64| {
            if s.is_empty() {
                f64::NAN
            } else {
                let k = libm::round((s.len() - 1) as f64 * p) as usize;
                f64::from(s[k]) / 1e3
            }
        };
        LatencySummary {
            count: s.len(),
            median_us: q(0.5),
            p99_us: q(0.99),
            p999_us: q(0.999),
            max_us: q(1.0),
        }
    }

    /// Counts per bin of [`bin_edges_ns`]: bin k holds samples below edge k (and at or above
    /// edge k - 1); the last bin holds those at or above the last edge.
    pub fn histogram(&self) -> [usize; 32] {
        let edges = bin_edges_ns();
        let mut counts = [0usize; 32];
        for &v in &self.ns {
            let v = f64::from(v);
            let bin = edges.iter().position(|&e| v < e).unwrap_or(edges.len());
            counts[bin] += 1;
        }
        counts
    }

    /// The summary and histogram as one JSON object (no trailing newline).
    pub fn to_json(&self) -> String {
        let s = self.summary();
        let num = |v: f64| {
            if v.is_finite() {
                std::format!("{v}")
            } else {
                "null".into()
            }
        };
        std::format!(
            "{{\"name\": \"{}\", \"count\": {}, \"median_us\": {}, \"p99_us\": {}, \"p999_us\": {}, \"max_us\": {}, \"bin_edges_ns\": {:?}, \"counts\": {:?}}}",
            self.name.replace('"', "'"),
            s.count,
            num(s.median_us),
            num(s.p99_us),
            num(s.p999_us),
            num(s.max_us),
            bin_edges_ns(),
            self.histogram()
        )
    }
}

/// A markdown table of the series' summaries, times in microseconds.
pub fn markdown_table(series: &[LatencySeries]) -> String {
    let mut out = String::from(
        "| part | samples | median | p99 | p99.9 | max |\n|---|---|---|---|---|---|\n",
    );
    for s in series {
        let m = s.summary();
        out.push_str(&std::format!(
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.1} |\n",
            s.name,
            m.count,
            m.median_us,
            m.p99_us,
            m.p999_us,
            m.max_us
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_bins_of_a_known_series() {
        let mut s = LatencySeries::with_capacity("t", 1000);
        for k in 1..=1000u128 {
            s.record(k * 1000); // 1 us .. 1 ms
        }
        let m = s.summary();
        assert_eq!(m.count, 1000);
        assert!((m.median_us - 500.0).abs() <= 1.0);
        assert!((m.p99_us - 990.0).abs() <= 1.0);
        assert_eq!(m.max_us, 1000.0);
        let h = s.histogram();
        assert_eq!(h.iter().sum::<usize>(), 1000);
        // Below 100 ns: none; from 1 ms on (edge 28 = 1.64 ms): none.
        assert_eq!(h[0], 0);
        assert_eq!(h[29..].iter().sum::<usize>(), 0);
        assert!(s.to_json().contains("\"count\": 1000"));
        s.record(u128::MAX);
        assert_eq!(s.summary().max_us, f64::from(u32::MAX) / 1e3);
    }
}
