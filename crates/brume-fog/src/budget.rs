//! Budget tables against the fog's passes: every scope a table counts is one a fog pass
//! records ([`Pass::scopes`]), and every scope a fog pass records is counted by a row, so
//! a table's total is the whole fog's and a misspelt scope is an error, not a pass left out.
use crate::{FogError, Pass, Result};
use brume_profiler::Budgets;

/// Checks every table of `budgets` (read from `origin`) against the fog's passes.
///
/// ```
/// let built_in = brume_profiler::Budgets::default();
/// brume_fog::check_budgets(&built_in, "built-in ac4.toml").expect("AC4's table counts every pass");
/// ```
pub fn check_budgets(budgets: &Budgets, origin: &str) -> Result<()> {
    for (i, d) in budgets.devices.iter().enumerate() {
        for (j, row) in d.passes.iter().enumerate() {
            if let Some(s) = row.scopes.iter().find(|s| Pass::of_scope(s).is_none()) {
                return Err(FogError::invalid(
                    format!("budget file {origin}: device[{i}] ({}) pass[{j}] ({})", d.name, row.name),
                    format!(
                        "{s:?} is no fog pass's scope (they are {})",
                        Pass::all_scopes().collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
        }
        let counted = |s: &str| d.passes.iter().any(|row| row.scopes.iter().any(|c| c == s));
        if let Some(s) = Pass::all_scopes().find(|s| !counted(s)) {
            return Err(FogError::invalid(
                format!("budget file {origin}: device[{i}] ({})", d.name),
                format!("no row counts the fog's {s:?} scope, so its total would leave it out"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_typo_or_a_missing_pass_is_an_error_naming_the_row() {
        let table = |scopes: &str| {
            format!(
                "[[device]]\nname='t'\nmatch='*'\ntotal_ms=1.0\n[[device.pass]]\nname='all'\nms=1.0\nscopes=[{scopes}]\n"
            )
        };
        let every: Vec<String> = Pass::all_scopes().map(|s| format!("'{s}'")).collect();
        let ok = Budgets::parse(&table(&every.join(",")), "t.toml").expect("parses");
        assert!(check_budgets(&ok, "t.toml").is_ok());
        let typo = every.join(",").replace("'light_bins'", "'light_bin'");
        let e =
            check_budgets(&Budgets::parse(&table(&typo), "t.toml").expect("parses"), "t.toml").unwrap_err();
        assert!(e.to_string().contains("light_bin") && e.to_string().contains("pass[0]"), "{e}");
        let missing: Vec<String> = every.iter().filter(|s| !s.contains("temporal")).cloned().collect();
        let e =
            check_budgets(&Budgets::parse(&table(&missing.join(",")), "t.toml").expect("parses"), "t.toml")
                .unwrap_err();
        assert!(e.to_string().contains("temporal"), "{e}");
    }
}
