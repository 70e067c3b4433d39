//! The in-game overlay for any egui host: per-pass bars against their budgets (over budget
//! in red), a per-queue timeline of the last frame, a history graph of the frame total, and
//! the frame plan with why the rest was left out. Draws nothing when the profiler is off.
use crate::{DeviceBudget, LiveStats};
use egui::{pos2, vec2, Align2, Color32, CornerRadius, FontId, Rect, Sense, Stroke, Ui};

/// Over budget.
pub const OVER: Color32 = Color32::from_rgb(220, 48, 48);
/// Within budget.
pub const WITHIN: Color32 = Color32::from_rgb(64, 170, 90);
/// No budget (host passes).
pub const UNBUDGETED: Color32 = Color32::from_rgb(120, 120, 130);

/// The frame plan as the overlay shows it (brume-fog's `FramePlan`, in plain strings).
#[derive(Clone, Debug, Default)]
pub struct PlanView {
    /// Passes recorded.
    pub passes: Vec<String>,
    /// (what, why) left out.
    pub omitted: Vec<(String, String)>,
}

/// What one overlay draws.
pub struct ProfilerOverlay<'a> {
    /// The statistics (moving averages are what the bars show).
    pub stats: &'a LiveStats,
    /// The device's budget table and its scale (from `DeviceBudget::scale`).
    pub budget: Option<(&'a DeviceBudget, f64)>,
    /// The last frame's plan.
    pub plan: Option<&'a PlanView>,
    /// Pipelines built inside frames (brume-fog's `FogPlugin::hitches`): (what, ms).
    pub hitches: &'a [(String, f64)],
    /// The profiler is on; off: nothing is drawn.
    pub enabled: bool,
}

const BAR_HEIGHT: f32 = 14.0;
const WIDTH: f32 = 360.0;

impl ProfilerOverlay<'_> {
    /// Draws into `ui`.
    pub fn show(&self, ui: &mut Ui) {
        if !self.enabled {
            return;
        }
        ui.label(egui::RichText::new("GPU passes (moving average)").strong());
        self.bars(ui);
        ui.separator();
        ui.label(egui::RichText::new("Last frame").strong());
        self.timeline(ui);
        ui.separator();
        ui.label(egui::RichText::new("Frame total history").strong());
        self.history(ui);
        if let Some(plan) = self.plan {
            ui.separator();
            ui.label(egui::RichText::new("Frame plan").strong());
            ui.label(plan.passes.join(" > "));
            for (what, why) in &plan.omitted {
                ui.label(format!("left out {what}: {why}"));
            }
        }
        if !self.hitches.is_empty() {
            ui.separator();
            let total: f64 = self.hitches.iter().map(|(_, ms)| ms).sum();
            let title =
                format!("Hitches: {} pipelines built inside frames, {total:.0} ms", self.hitches.len());
            ui.colored_label(OVER, egui::RichText::new(title).strong());
            for (what, ms) in self.hitches.iter().rev().take(4) {
                ui.colored_label(OVER, format!("{what}: {ms:.0} ms"));
            }
        }
    }

    /// One bar per budget row (its scopes summed) and the total, then the unbudgeted
    /// leaf scopes; the bar's length is ms / budget, with the budget marked.
    fn bars(&self, ui: &mut Ui) {
        let leaves: Vec<(String, f64)> = self
            .stats
            .last_frame()
            .iter()
            .filter(|s| s.leaf)
            .filter_map(|s| self.stats.scope(&s.name, &s.queue).map(|st| (s.name.clone(), st.ema)))
            .collect();
        let mut budgeted: Vec<&str> = Vec::new();
        if let Some((table, scale)) = self.budget {
            let report = table.check(scale, &leaves);
            for row in report.rows.iter().chain(std::iter::once(&report.total)) {
                bar(ui, &row.name, row.measured_ms, Some(row.budget_ms), 0.0);
            }
            budgeted.extend(table.passes.iter().flat_map(|p| p.scopes.iter().map(|s| s.as_str())));
        }
        let rest: Vec<&(String, f64)> =
            leaves.iter().filter(|(n, _)| !budgeted.contains(&n.as_str())).collect();
        let longest = rest.iter().map(|(_, ms)| *ms).fold(1e-9, f64::max);
        for (name, ms) in rest {
            bar(ui, name, *ms, None, longest);
        }
    }

    /// Per queue, a band with the last frame's leaf scopes at their start and length.
    fn timeline(&self, ui: &mut Ui) {
        let frame = self.stats.last_frame();
        let end = frame.iter().map(|s| s.start_ms + s.gpu_ms).fold(1e-9, f64::max);
        let mut queues: Vec<&str> = Vec::new();
        for s in frame {
            if !queues.contains(&s.queue.as_str()) {
                queues.push(&s.queue);
            }
        }
        for q in queues {
            let (rect, _) = ui.allocate_exact_size(vec2(WIDTH, BAR_HEIGHT + 4.0), Sense::hover());
            let p = ui.painter_at(rect);
            p.rect_filled(rect, CornerRadius::ZERO, Color32::from_gray(30));
            for (k, s) in frame.iter().filter(|s| s.leaf && s.queue == q).enumerate() {
                let x0 = rect.left() + 80.0 + (WIDTH - 80.0) * (s.start_ms / end) as f32;
                let x1 = rect.left() + 80.0 + (WIDTH - 80.0) * ((s.start_ms + s.gpu_ms) / end) as f32;
                let shade = if k % 2 == 0 {
                    Color32::from_rgb(70, 120, 200)
                } else {
                    Color32::from_rgb(110, 160, 230)
                };
                p.rect_filled(
                    Rect::from_min_max(
                        pos2(x0, rect.top() + 2.0),
                        pos2(x1.max(x0 + 1.0), rect.bottom() - 2.0),
                    ),
                    CornerRadius::ZERO,
                    shade,
                );
            }
            p.text(
                rect.left_center() + vec2(4.0, 0.0),
                Align2::LEFT_CENTER,
                q,
                FontId::monospace(11.0),
                Color32::WHITE,
            );
        }
        ui.label(format!("{end:.2} ms"));
    }

    /// The per-frame total over the window, as a line, with the total budget dashed.
    fn history(&self, ui: &mut Ui) {
        let totals: Vec<f64> = self.stats.totals().collect();
        let budget = self.budget.map(|(t, s)| t.total_ms * s);
        let top = totals.iter().copied().chain(budget).fold(1e-9, f64::max) * 1.1;
        let (rect, _) = ui.allocate_exact_size(vec2(WIDTH, 60.0), Sense::hover());
        let p = ui.painter_at(rect);
        p.rect_filled(rect, CornerRadius::ZERO, Color32::from_gray(25));
        let y = |ms: f64| rect.bottom() - rect.height() * (ms / top) as f32;
        if let Some(b) = budget {
            p.line_segment([pos2(rect.left(), y(b)), pos2(rect.right(), y(b))], Stroke::new(1.0, OVER));
        }
        let n = totals.len().max(2) - 1;
        let points: Vec<_> = totals
            .iter()
            .enumerate()
            .map(|(i, &ms)| pos2(rect.left() + rect.width() * i as f32 / n as f32, y(ms)))
            .collect();
        for w in points.windows(2) {
            p.line_segment([w[0], w[1]], Stroke::new(1.5, Color32::from_rgb(230, 200, 80)));
        }
    }
}

/// One labelled bar: `ms` against `budget` (red when over), or without one a grey bar
/// relative to `longest`.
fn bar(ui: &mut Ui, name: &str, ms: f64, budget: Option<f64>, longest: f64) {
    let (rect, _) = ui.allocate_exact_size(vec2(WIDTH, BAR_HEIGHT + 4.0), Sense::hover());
    let p = ui.painter_at(rect);
    let track = Rect::from_min_max(
        pos2(rect.left() + 130.0, rect.top() + 2.0),
        pos2(rect.right() - 70.0, rect.bottom() - 2.0),
    );
    p.rect_filled(track, CornerRadius::ZERO, Color32::from_gray(35));
    let (fraction, colour) = match budget {
        // The budget sits at two thirds of the track; an overrun fills it.
        Some(b) if b > 0.0 => ((ms / b / 1.5).min(1.0) as f32, if ms > b { OVER } else { WITHIN }),
        _ => ((ms / longest.max(1e-9)).min(1.0) as f32, UNBUDGETED),
    };
    let fill = Rect::from_min_max(
        track.min,
        pos2(track.left() + track.width() * fraction.max(0.01), track.bottom()),
    );
    p.rect_filled(fill, CornerRadius::ZERO, colour);
    if budget.is_some() {
        let x = track.left() + track.width() / 1.5;
        p.line_segment(
            [pos2(x, track.top() - 1.0), pos2(x, track.bottom() + 1.0)],
            Stroke::new(1.0, Color32::WHITE),
        );
    }
    let font = FontId::monospace(11.0);
    p.text(rect.left_center(), Align2::LEFT_CENTER, name, font.clone(), Color32::WHITE);
    let value = match budget {
        Some(b) => format!("{ms:.2}/{b:.2}"),
        None => format!("{ms:.2} ms"),
    };
    p.text(rect.right_center(), Align2::RIGHT_CENTER, value, font, Color32::WHITE);
}
