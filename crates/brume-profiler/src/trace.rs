//! Export: Chrome trace event JSON (one track per queue; opens in Perfetto and
//! chrome://tracing) and CSV, from resolved frames.
use crate::ScopeTiming;
use std::fmt::Write;

/// Resolved frames kept for export.
#[derive(Clone, Debug, Default)]
pub struct TraceRecorder {
    frames: Vec<(u64, Vec<ScopeTiming>)>,
}

impl TraceRecorder {
    /// Keeps frame `frame`'s scopes.
    pub fn add_frame(&mut self, frame: u64, scopes: &[ScopeTiming]) {
        self.frames.push((frame, scopes.to_vec()));
    }

    /// Frames kept.
    pub fn frames(&self) -> usize {
        self.frames.len()
    }

    /// The queues seen, in first-seen order: track 1, 2, ….
    fn queues(&self) -> Vec<&str> {
        let mut q: Vec<&str> = Vec::new();
        for s in self.frames.iter().flat_map(|(_, f)| f) {
            if !q.contains(&s.queue.as_str()) {
                q.push(&s.queue);
            }
        }
        q
    }

    /// Chrome trace event format: a complete event (`"ph": "X"`) per scope, timestamps in
    /// µs on the GPU's own time axis, one thread track per queue (named by metadata events).
    pub fn chrome_trace_json(&self, device: &str) -> String {
        let queues = self.queues();
        let mut events = vec![serde_json::json!({
            "name": "process_name", "ph": "M", "pid": 1, "tid": 0,
            "args": { "name": format!("GPU: {device}") }
        })];
        for (i, q) in queues.iter().enumerate() {
            events.push(serde_json::json!({
                "name": "thread_name", "ph": "M", "pid": 1, "tid": i + 1,
                "args": { "name": format!("{q} queue") }
            }));
        }
        for (frame, scopes) in &self.frames {
            for s in scopes {
                let tid = queues.iter().position(|q| *q == s.queue).unwrap_or(0) + 1;
                events.push(serde_json::json!({
                    "name": s.name, "cat": if s.leaf { "pass" } else { "scope" }, "ph": "X",
                    "ts": s.abs_start_ms * 1e3, "dur": s.gpu_ms * 1e3, "pid": 1, "tid": tid,
                    "args": { "frame": frame, "depth": s.depth, "cpu_monotonic_ns": s.cpu_start_ns }
                }));
            }
        }
        serde_json::json!({ "traceEvents": events, "displayTimeUnit": "ms" }).to_string()
    }

    /// CSV: `frame,queue,name,depth,leaf,start_ms,gpu_ms` (start relative to the frame).
    pub fn csv(&self) -> String {
        let mut out = String::from("frame,queue,name,depth,leaf,start_ms,gpu_ms\n");
        for (frame, scopes) in &self.frames {
            for s in scopes {
                let _ = writeln!(
                    out,
                    "{frame},{},{},{},{},{:.6},{:.6}",
                    s.queue, s.name, s.depth, s.leaf, s.start_ms, s.gpu_ms
                );
            }
        }
        out
    }
}
