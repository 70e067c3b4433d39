//! Aggregation of per-frame scope timings into median / min / max per pass.
use crate::ScopeTiming;

/// Median, minimum and maximum of a series, in milliseconds.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Median.
    pub median: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

impl Summary {
    /// The summary of `values` (`None` when empty).
    pub fn of(values: &[f64]) -> Option<Summary> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(|a, b| a.total_cmp(b));
        let n = v.len();
        let median = if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) };
        Some(Summary { median, min: v[0], max: v[n - 1] })
    }
}

/// Per-pass series collected over frames, in the order passes first appeared.
#[derive(Clone, Debug, Default)]
pub struct PassStats {
    passes: Vec<(String, String, Vec<f64>)>,
    totals: Vec<f64>,
}

impl PassStats {
    /// Adds one frame's timings.
    pub fn add_frame(&mut self, frame: &[ScopeTiming]) {
        for t in frame {
            match self.passes.iter_mut().find(|(n, q, _)| *n == t.name && *q == t.queue) {
                Some((_, _, v)) => v.push(t.gpu_ms),
                None => self.passes.push((t.name.clone(), t.queue.clone(), vec![t.gpu_ms])),
            }
        }
        self.totals.push(frame.iter().map(|t| t.gpu_ms).sum());
    }

    /// (name, queue, summary) per pass.
    pub fn passes(&self) -> Vec<(String, String, Summary)> {
        self.passes.iter().filter_map(|(n, q, v)| Summary::of(v).map(|s| (n.clone(), q.clone(), s))).collect()
    }

    /// Summary of the per-frame sum of all scopes.
    pub fn total(&self) -> Option<Summary> {
        Summary::of(&self.totals)
    }

    /// The raw per-frame series of one pass (empty when unknown).
    pub fn series(&self, name: &str, queue: &str) -> &[f64] {
        self.passes
            .iter()
            .find(|(n, q, _)| n == name && q == queue)
            .map(|(_, _, v)| v.as_slice())
            .unwrap_or(&[])
    }

    /// Frames added.
    pub fn frames(&self) -> usize {
        self.totals.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    fn t(name: &str, ms: f64) -> ScopeTiming {
        ScopeTiming { name: name.into(), queue: "graphics".into(), gpu_ms: ms, start_ms: 0.0 }
    }

    #[test]
    fn median_min_max() {
        assert_eq!(Summary::of(&[3.0, 1.0, 2.0]), Some(Summary { median: 2.0, min: 1.0, max: 3.0 }));
        assert_eq!(Summary::of(&[4.0, 1.0, 2.0, 3.0]).map(|s| s.median), Some(2.5));
        assert_eq!(Summary::of(&[]), None);
    }

    #[test]
    fn passes_keep_first_seen_order_and_total_sums() {
        let mut s = PassStats::default();
        s.add_frame(&[t("a", 1.0), t("b", 2.0)]);
        s.add_frame(&[t("a", 3.0), t("b", 4.0)]);
        let p = s.passes();
        assert_eq!(p[0].0, "a");
        assert_eq!(p[1].2.max, 4.0);
        assert_eq!(s.total().map(|x| x.median), Some(5.0));
    }
}
