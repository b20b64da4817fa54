//! Write a model directory's `class_area` (its classes' mean shares of the training meshes'
//! area, which `--up auto` weighs) into its `config.json`, for models trained before
//! `met train` wrote it:
//!
//! ```text
//! cargo run --release --example class_area -- --data prep/human_seg --model runs/human_seg/best
//! ```
//!
//! The shares are those `met train` computes: every mesh of the training split.

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    /// The prepared data set the model was trained on.
    #[arg(long)]
    data: PathBuf,
    /// Its training split.
    #[arg(long, default_value = "train")]
    split: String,
    /// Model directory (config.json + model.safetensors).
    #[arg(long)]
    model: PathBuf,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let mut info = met::checkpoint::read_info(&a.model)?;
    let data = met::data::PreparedData::open(&a.data)?;
    let samples = data.load_split(&a.split)?;
    let bundles: Vec<&met::bundle::Bundle> = samples.iter().map(|s| &s.bundle).collect();
    info.class_area = met::checkpoint::class_area(&bundles, info.classes.len());
    anyhow::ensure!(
        info.class_area.is_some(),
        "no labelled faces in `{}`",
        a.split
    );
    let path = a.model.join(met::checkpoint::CONFIG_FILE);
    met::atomic::write_json(&path, &info)?;
    eprintln!(
        "{}: class_area {:?}",
        path.display(),
        info.class_area.unwrap_or_default()
    );
    Ok(())
}
