//! `cargo run -p brume-foreign-host`: runs the foreign-host example under validation and
//! synchronization validation and exits non-zero on any validation error, blocking
//! submit or wrong pixel.
fn main() -> std::process::ExitCode {
    match brume_foreign_host::run(&brume_foreign_host::Options::default()) {
        Ok(report) => {
            println!("{report:#?}");
            if report.ok() {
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
