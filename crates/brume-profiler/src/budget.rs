//! Per-pass budgets: tables per device in TOML, carried to the running device by a
//! calibration dispatch timed in the same run, and checked against measured medians.
use serde::Deserialize;
use std::fmt;
use std::path::Path;

/// The default table: AC4's per-pass budget on an Xbox One class GPU.
pub const AC4_BUDGETS: &str = include_str!("../budgets/ac4.toml");

/// A budget file that cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("budget file {origin}: {message}")]
pub struct BudgetError {
    /// The file (or `built-in ac4.toml`).
    pub origin: String,
    /// What is wrong, with the line where TOML says.
    pub message: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    device: Vec<DeviceBudget>,
}

/// One device's table.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DeviceBudget {
    /// What the table is for.
    pub name: String,
    /// Used for devices whose name contains this (`*`: any).
    #[serde(rename = "match")]
    pub matches: String,
    /// The calibration dispatch's time on the device the table was written for, ms; none:
    /// the budgets are absolute for the matched device.
    pub calibration_ms: Option<f64>,
    /// The whole fog (every listed scope, summed per frame), ms.
    pub total_ms: f64,
    /// Per-pass budgets.
    #[serde(rename = "pass")]
    pub passes: Vec<PassBudget>,
}

/// One budget row: a group of scopes and its time.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PassBudget {
    /// Row name.
    pub name: String,
    /// Budget, ms, on the table's device.
    pub ms: f64,
    /// The scopes (pass names) it covers, summed per frame.
    pub scopes: Vec<String>,
}

/// Budget tables, one per device.
#[derive(Clone, Debug, PartialEq)]
pub struct Budgets {
    /// The tables, matched in order.
    pub devices: Vec<DeviceBudget>,
}

impl Default for Budgets {
    fn default() -> Self {
        // The built-in file is checked by a unit test.
        Budgets::parse(AC4_BUDGETS, "built-in ac4.toml").unwrap_or(Budgets { devices: Vec::new() })
    }
}

impl Budgets {
    /// Parses a budget file; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Budgets, BudgetError> {
        let err = |message: String| BudgetError { origin: origin.to_string(), message };
        let file: File = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        for (i, d) in file.device.iter().enumerate() {
            let bad = |v: f64| !(v.is_finite() && v > 0.0);
            if bad(d.total_ms) {
                return Err(err(format!("device[{i}] ({}): total_ms {} must be > 0", d.name, d.total_ms)));
            }
            if let Some(c) = d.calibration_ms {
                if bad(c) {
                    return Err(err(format!("device[{i}] ({}): calibration_ms {c} must be > 0", d.name)));
                }
            }
            for (j, p) in d.passes.iter().enumerate() {
                if bad(p.ms) || p.scopes.is_empty() {
                    return Err(err(format!(
                        "device[{i}].pass[{j}] ({}): needs ms > 0 and at least one scope",
                        p.name
                    )));
                }
            }
        }
        if file.device.is_empty() {
            return Err(err("no [[device]] table".into()));
        }
        Ok(Budgets { devices: file.device })
    }

    /// Reads and parses `path`.
    pub fn load(path: &Path) -> Result<Budgets, BudgetError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| BudgetError { origin: path.display().to_string(), message: e.to_string() })?;
        Budgets::parse(&text, &path.display().to_string())
    }

    /// The table for `device_name`: the first whose `match` it contains, or `*`.
    pub fn for_device(&self, device_name: &str) -> Option<&DeviceBudget> {
        self.devices.iter().find(|d| d.matches == "*" || device_name.contains(&d.matches))
    }
}

impl DeviceBudget {
    /// The factor this table's budgets are multiplied by on a device whose calibration
    /// dispatch took `measured_calibration_ms`: measured / `calibration_ms`, or 1 for an
    /// absolute table. `None` when the table needs a calibration that was not measured.
    pub fn scale(&self, measured_calibration_ms: Option<f64>) -> Option<f64> {
        match (self.calibration_ms, measured_calibration_ms) {
            (None, _) => Some(1.0),
            (Some(reference), Some(measured)) if measured > 0.0 => Some(measured / reference),
            _ => None,
        }
    }

    /// Checks medians per scope (`(name, ms)`) against the table scaled by `scale`.
    pub fn check(&self, scale: f64, scopes: &[(String, f64)]) -> BudgetReport {
        let sum = |names: &[String]| -> f64 {
            scopes.iter().filter(|(n, _)| names.iter().any(|m| m == n)).map(|(_, ms)| ms).sum::<f64>() + 0.0
        };
        let rows: Vec<BudgetRow> = self
            .passes
            .iter()
            .map(|p| BudgetRow { name: p.name.clone(), measured_ms: sum(&p.scopes), budget_ms: p.ms * scale })
            .collect();
        let all: Vec<String> = self.passes.iter().flat_map(|p| p.scopes.iter().cloned()).collect();
        BudgetReport {
            table: self.name.clone(),
            scale,
            rows,
            total: BudgetRow {
                name: "total".into(),
                measured_ms: sum(&all),
                budget_ms: self.total_ms * scale,
            },
        }
    }
}

/// One row of a budget check.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BudgetRow {
    /// Row name.
    pub name: String,
    /// Measured (median, summed over the row's scopes), ms.
    pub measured_ms: f64,
    /// Budget on this device, ms.
    pub budget_ms: f64,
}

impl BudgetRow {
    /// Over its budget.
    pub fn over(&self) -> bool {
        self.measured_ms > self.budget_ms
    }
}

/// The result of a budget check.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BudgetReport {
    /// The table used.
    pub table: String,
    /// The factor its budgets were scaled by.
    pub scale: f64,
    /// Per pass.
    pub rows: Vec<BudgetRow>,
    /// The whole fog.
    pub total: BudgetRow,
}

impl BudgetReport {
    /// Every row and the total within budget.
    pub fn within(&self) -> bool {
        !self.total.over() && self.rows.iter().all(|r| !r.over())
    }

    /// The budget of the row that covers scope `scope` in `budgets`' table, on this device.
    pub fn budget_of(&self, table: &DeviceBudget, scope: &str) -> Option<f64> {
        table.passes.iter().find(|p| p.scopes.iter().any(|s| s == scope)).map(|p| p.ms * self.scale)
    }
}

impl fmt::Display for BudgetReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "budget: {} (scaled by {:.3})", self.table, self.scale)?;
        writeln!(f, "{:<20} {:>12} {:>12} {:>8}", "pass", "measured ms", "budget ms", "")?;
        for r in self.rows.iter().chain(std::iter::once(&self.total)) {
            let verdict = if r.over() { "OVER" } else { "ok" };
            writeln!(f, "{:<20} {:>12.3} {:>12.3} {:>8}", r.name, r.measured_ms, r.budget_ms, verdict)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_table_is_ac4s() {
        let b = Budgets::parse(AC4_BUDGETS, "built-in").expect("parses");
        let t = b.for_device("llvmpipe (LLVM 15.0.6, 256 bits)").expect("matches any");
        assert_eq!(t.total_ms, 1.1);
        let ms: Vec<f64> = t.passes.iter().map(|p| p.ms).collect();
        assert_eq!(ms, [0.2, 0.43, 0.2, 0.2, 0.07, 1.1]);
        assert_eq!(t.scale(Some(0.86)), Some(2.0));
        assert_eq!(t.scale(None), None);
    }

    #[test]
    fn check_sums_scopes_and_flags_overruns() {
        let t = &Budgets::default().devices[0];
        let scopes = vec![
            ("shadow_blur_x".to_string(), 0.1),
            ("shadow_blur_y".to_string(), 0.15),
            ("scatter".to_string(), 0.1),
            ("sun_cascades".to_string(), 5.0), // a host pass: not the fog's
        ];
        let r = t.check(1.0, &scopes);
        assert!(r.rows[0].over(), "0.25 ms of shadow work over 0.2");
        assert!(!r.rows[2].over());
        assert!((r.total.measured_ms - 0.35).abs() < 1e-12);
        assert!(!r.within());
        assert!(t.check(2.0, &scopes).within());
        assert!(r.to_string().contains("OVER"));
    }

    #[test]
    fn bad_files_name_the_file_and_the_place() {
        let e = Budgets::parse("[[device]]\nname = 1\n", "b.toml").unwrap_err().to_string();
        assert!(e.contains("b.toml") && e.contains("line 2"), "{e}");
        let e = Budgets::parse(
            "[[device]]\nname='x'\nmatch='*'\ntotal_ms=1.0\n[[device.pass]]\nname='a'\nms=-1.0\nscopes=['a']\n",
            "c.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("c.toml") && e.contains("pass[0]"), "{e}");
    }
}
