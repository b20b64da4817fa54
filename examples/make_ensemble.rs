//! Make an ensemble directory (src/ensemble.rs) of several trained models, whose class
//! probabilities `met eval` and `met predict --model DIR` then average:
//!
//! ```text
//! cargo run --release --example make_ensemble -- --out runs/human/ensemble \
//!     runs/human_a/epochs/045 runs/human_b/epochs/037
//! ```

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    /// Ensemble directory to write (ensemble.json and a copy of each model in 0/, 1/, ...).
    #[arg(long)]
    out: PathBuf,
    /// Model directories or run folders (their best/ model), of the same classes and prep.
    #[arg(required = true)]
    models: Vec<PathBuf>,
}

fn main() -> std::process::ExitCode {
    let a = Args::parse();
    match met::ensemble::write(&a.models, &a.out) {
        Ok(()) => {
            eprintln!("{}: ensemble of {} models", a.out.display(), a.models.len());
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("make_ensemble: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
