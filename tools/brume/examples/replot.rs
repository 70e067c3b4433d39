//! Redraws error_vs_time.{svg,png} from a report.csv `brume report` wrote, without
//! re-running the report (hours on lavapipe): for a change to the plot alone.
//!
//! `cargo run --release -p brume-cli --example replot -- docs/error-vs-time`
use brume_cli::plot::{error_vs_time, Point};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir =
        std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs/error-vs-time".into()));
    let csv = std::fs::read_to_string(dir.join("report.csv"))?;
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().ok_or("report.csv is empty")?.split(',').collect();
    let col =
        |name: &str| header.iter().position(|h| *h == name).ok_or(format!("report.csv has no {name} column"));
    let (scene, method, ms, err, pareto) =
        (col("scene")?, col("method")?, col("gpu_ms")?, col("s_rrmse")?, col("pareto")?);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let mut points = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let field = |c: usize| r.get(c).copied().ok_or(format!("report.csv line {}: too few fields", i + 2));
        points.push(Point {
            scene: field(scene)?,
            method: field(method)?,
            gpu_ms: field(ms)?.parse()?,
            error: field(err)?.parse()?,
            pareto: field(pareto)? == "true",
        });
    }
    error_vs_time(&dir, &points)?;
    println!("wrote {}/error_vs_time.{{svg,png}} from {} rows", dir.display(), points.len());
    Ok(())
}
