//! Aggregation of per-frame scope timings: whole series ([`PassStats`], for reports) and
//! a sliding window with an exponential moving average ([`LiveStats`], for the overlay).
use crate::ScopeTiming;
use std::collections::VecDeque;

/// Median, minimum, 95th percentile and maximum of a series, in milliseconds.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Median.
    pub median: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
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
        let p95 = v[((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1];
        Some(Summary { median, min: v[0], max: v[n - 1], p95 })
    }
}

/// Per-pass series collected over frames, in the order passes first appeared.
#[derive(Clone, Debug, Default)]
pub struct PassStats {
    passes: Vec<(String, String, Vec<f64>)>,
    totals: Vec<f64>,
}

impl PassStats {
    /// Adds one frame's timings (leaf scopes only: a scope with scopes inside it would
    /// count them twice).
    pub fn add_frame(&mut self, frame: &[ScopeTiming]) {
        for t in frame.iter().filter(|t| t.leaf) {
            match self.passes.iter_mut().find(|(n, q, _)| *n == t.name && *q == t.queue) {
                Some((_, _, v)) => v.push(t.gpu_ms),
                None => self.passes.push((t.name.clone(), t.queue.clone(), vec![t.gpu_ms])),
            }
        }
        self.totals.push(frame.iter().filter(|t| t.leaf).map(|t| t.gpu_ms).sum());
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

/// One scope's statistics over the live window, in milliseconds.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ScopeStats {
    /// The last frame's time.
    pub last: f64,
    /// Exponential moving average (weight [`LiveStats::EMA_WEIGHT`] on the newest frame).
    pub ema: f64,
    /// Minimum, median, 95th percentile and maximum over the window.
    pub window: Summary,
}

/// Per-scope statistics over the last `window` frames, the last frame's scopes (for the
/// timeline) and the history of per-frame totals (for the graph).
#[derive(Clone, Debug)]
pub struct LiveStats {
    window: usize,
    scopes: Vec<(String, String, VecDeque<f64>, f64)>,
    totals: VecDeque<f64>,
    last_frame: Vec<ScopeTiming>,
}

impl LiveStats {
    /// Weight of the newest frame in the moving average.
    pub const EMA_WEIGHT: f64 = 0.1;

    /// Statistics over the last `window` frames (at least 1).
    pub fn new(window: usize) -> LiveStats {
        LiveStats {
            window: window.max(1),
            scopes: Vec::new(),
            totals: VecDeque::new(),
            last_frame: Vec::new(),
        }
    }

    /// Adds a resolved frame.
    pub fn add_frame(&mut self, frame: &[ScopeTiming]) {
        for t in frame {
            let i = match self.scopes.iter().position(|(n, q, _, _)| *n == t.name && *q == t.queue) {
                Some(i) => i,
                None => {
                    self.scopes.push((t.name.clone(), t.queue.clone(), VecDeque::new(), t.gpu_ms));
                    self.scopes.len() - 1
                }
            };
            let (_, _, series, ema) = &mut self.scopes[i];
            if series.len() == self.window {
                series.pop_front();
            }
            series.push_back(t.gpu_ms);
            *ema += Self::EMA_WEIGHT * (t.gpu_ms - *ema);
        }
        if self.totals.len() == self.window {
            self.totals.pop_front();
        }
        self.totals.push_back(frame.iter().filter(|t| t.leaf).map(|t| t.gpu_ms).sum());
        self.last_frame.clear();
        self.last_frame.extend_from_slice(frame);
    }

    /// The statistics of scope `name` on `queue`.
    pub fn scope(&self, name: &str, queue: &str) -> Option<ScopeStats> {
        let (_, _, series, ema) = self.scopes.iter().find(|(n, q, _, _)| n == name && q == queue)?;
        let v: Vec<f64> = series.iter().copied().collect();
        Some(ScopeStats { last: *series.back()?, ema: *ema, window: Summary::of(&v)? })
    }

    /// (name, queue) of every scope seen, in first-seen order.
    pub fn names(&self) -> impl Iterator<Item = (&str, &str)> {
        self.scopes.iter().map(|(n, q, _, _)| (n.as_str(), q.as_str()))
    }

    /// The last frame's scopes.
    pub fn last_frame(&self) -> &[ScopeTiming] {
        &self.last_frame
    }

    /// Per-frame totals (leaf scopes summed) over the window, oldest first.
    pub fn totals(&self) -> impl Iterator<Item = f64> + '_ {
        self.totals.iter().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    fn t(name: &str, ms: f64) -> ScopeTiming {
        ScopeTiming {
            name: name.into(),
            queue: "graphics".into(),
            gpu_ms: ms,
            start_ms: 0.0,
            abs_start_ms: 0.0,
            depth: 0,
            parent: None,
            leaf: true,
            cpu_start_ns: None,
        }
    }

    #[test]
    fn live_window_ema_and_percentiles() {
        let mut l = LiveStats::new(20);
        for k in 1..=40 {
            l.add_frame(&[t("a", k as f64)]);
        }
        let s = l.scope("a", "graphics").unwrap();
        assert_eq!(s.last, 40.0);
        assert_eq!(s.window.min, 21.0, "only the last 20 frames");
        assert_eq!(s.window.p95, 39.0);
        assert_eq!(s.window.median, 30.5);
        assert!(s.ema > 30.0 && s.ema < 40.0, "{}", s.ema);
        assert_eq!(l.totals().count(), 20);
    }

    #[test]
    fn median_min_max() {
        assert_eq!(
            Summary::of(&[3.0, 1.0, 2.0]),
            Some(Summary { median: 2.0, min: 1.0, max: 3.0, p95: 3.0 })
        );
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
