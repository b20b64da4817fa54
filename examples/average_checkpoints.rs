//! Average the weights of several checkpoints of one run (stochastic weight averaging) into a
//! new model directory, e.g. the epochs `met train --keep-epochs` kept:
//!
//! ```text
//! cargo run --release --example average_checkpoints -- --out runs/human/swa \
//!     runs/human/epochs/0{30..45}
//! ```

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    /// Model directory to write (config.json + model.safetensors).
    #[arg(long)]
    out: PathBuf,
    /// Model directories of one run (config.json + model.safetensors).
    #[arg(required = true)]
    models: Vec<PathBuf>,
}

fn main() -> std::process::ExitCode {
    let a = Args::parse();
    match met::average::write_average(&a.models, &a.out) {
        Ok(()) => {
            eprintln!("{}: mean of {} models", a.out.display(), a.models.len());
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("average_checkpoints: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
