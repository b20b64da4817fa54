//! Move the meshes of one family (file names starting with a prefix) out of a split of a
//! prepared data set into a split of their own, for `met train --val-split`: validation on
//! shapes unlike the training set's (results/run.sh holds the human_seg Adobe characters out).
//!
//! ```text
//! cargo run --release --example split_family -- --data prep/human_seg --out prep/human_fd \
//!   --split train --prefix adobe__ --name val_adobe
//! ```
//!
//! `--out` gets a manifest.json whose paths point at the bundles of `--data` (absolute), so
//! nothing is copied.

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    /// Prepared data set (`met prep` output).
    #[arg(long)]
    data: PathBuf,
    /// Folder of the new manifest (created; must not hold one).
    #[arg(long)]
    out: PathBuf,
    /// Split whose meshes are divided.
    #[arg(long, default_value = "train")]
    split: String,
    /// Start of the file names of the family.
    #[arg(long)]
    prefix: String,
    /// Name of the family's split.
    #[arg(long)]
    name: String,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let path = a.data.join("manifest.json");
    let mut manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path)?)?;
    let data = std::fs::canonicalize(&a.data)?;
    let splits = manifest["splits"]
        .as_object_mut()
        .ok_or_else(|| anyhow::anyhow!("{}: no splits", path.display()))?;
    anyhow::ensure!(
        !splits.contains_key(&a.name),
        "{}: already has a split `{}`",
        path.display(),
        a.name
    );
    // Every path absolute, so the new manifest reads the bundles where they are.
    for list in splits.values_mut() {
        for p in list.as_array_mut().into_iter().flatten() {
            let rel = p.as_str().unwrap_or_default().to_string();
            *p = serde_json::Value::from(data.join(rel).display().to_string());
        }
    }
    let paths: Vec<serde_json::Value> = splits
        .get(&a.split)
        .and_then(|s| s.as_array())
        .cloned()
        .ok_or_else(|| anyhow::anyhow!("{}: no split `{}`", path.display(), a.split))?;
    let in_family = |p: &serde_json::Value| {
        let name = p.as_str().and_then(|s| s.rsplit('/').next()).unwrap_or("");
        name.starts_with(&a.prefix)
    };
    let (family, rest): (Vec<_>, Vec<_>) = paths.into_iter().partition(in_family);
    anyhow::ensure!(
        !family.is_empty(),
        "no `{}` file names start with `{}`",
        a.split,
        a.prefix
    );
    eprintln!(
        "{}: {} meshes, {}: {} meshes",
        a.split,
        rest.len(),
        a.name,
        family.len()
    );
    splits.insert(a.split.clone(), rest.into());
    splits.insert(a.name.clone(), family.into());
    let out = a.out.join("manifest.json");
    anyhow::ensure!(!out.exists(), "{} exists", out.display());
    std::fs::create_dir_all(&a.out)?;
    std::fs::write(&out, serde_json::to_string_pretty(&manifest)?)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
