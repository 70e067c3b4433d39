//! `cargo run -p brume-foreign-host [-- --records-per-frame N]`: runs the foreign-host
//! example under validation and synchronization validation (N `record` calls a frame,
//! default 1) and exits non-zero on any validation error, blocking submit or wrong pixel.
fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut opts = brume_foreign_host::Options::default();
    match args.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        [] => {}
        ["--records-per-frame", n] => match n.parse::<u32>() {
            Ok(n) if (1..=8).contains(&n) => opts.records_per_frame = n,
            _ => {
                eprintln!("error: --records-per-frame takes 1 to 8, not {n:?}");
                return std::process::ExitCode::FAILURE;
            }
        },
        _ => {
            eprintln!("usage: brume-foreign-host [--records-per-frame N]");
            return std::process::ExitCode::FAILURE;
        }
    }
    match brume_foreign_host::run(&opts) {
        Ok(report) => {
            println!("{report:#?}");
            if report.ok() && report.fog_errors.is_empty() {
                std::process::ExitCode::SUCCESS
            } else {
                eprintln!("error: the foreign host's checks failed");
                std::process::ExitCode::FAILURE
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
