//! Share of the faces of a prepared split to which two models give the same label: the
//! check of a built-in whose members are stored differently (a new 8-bit member beside f16
//! and f32 ones, put together by hand) against the same models in f32.
//!
//! ```text
//! cargo run --release --example label_agreement -- --a runs/pair_f32 --b models/vases \
//!   --data prep/coseg_vases_l4
//! ```

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    /// Model directory, run folder or ensemble directory.
    #[arg(long)]
    a: PathBuf,
    /// The other one.
    #[arg(long)]
    b: PathBuf,
    /// Prepared data set.
    #[arg(long)]
    data: PathBuf,
    #[arg(long, default_value = "test")]
    split: String,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let device = candle_core::Device::Cpu;
    let a = met::ensemble::load(&args.a, &device)?;
    let b = met::ensemble::load(&args.b, &device)?;
    let data = met::data::PreparedData::open(&args.data)?;
    let samples = data.load_split(&args.split)?;
    let bundles: Vec<&met::bundle::Bundle> = samples.iter().map(|s| &s.bundle).collect();
    let agreement = met::builtin::label_agreement(&a, &b, &bundles, &device)?;
    println!("{agreement}");
    Ok(())
}
