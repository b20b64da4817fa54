//! Append the shape diameter function (features::sdf) to every bundle of a prepared data set
//! as the column `met prep --sdf` writes after the signature's (bundle and manifest `sdf` 1),
//! without preparing the meshes again (results/run.sh, human_seg: rule S1).
//!
//! ```text
//! cargo run --release --example append_sdf -- --data prep/human_seg --out prep/human_sdf
//! ```
//!
//! The diameter is computed on the bundle's vertices (the standardised ones, rounded to f32),
//! so a face's value can differ from `met prep --sdf`'s where a ray grazes an edge. (Session 32
//! trained S1 on the same columns counted as one more signature column, `hks` 17; the models
//! read the same numbers either way.)

use clap::Parser;
use met::bundle::Bundle;
use met::prep::manifest::{Manifest, MANIFEST_FILE};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

#[derive(Parser)]
struct Args {
    /// Prepared data set (`met prep` output).
    #[arg(long)]
    data: PathBuf,
    /// Folder of the new data set (created; must not hold a manifest).
    #[arg(long)]
    out: PathBuf,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let mut manifest = Manifest::load(&a.data.join(MANIFEST_FILE))?;
    anyhow::ensure!(
        !a.out.join(MANIFEST_FILE).exists(),
        "{}: holds a manifest already",
        a.out.display()
    );
    anyhow::ensure!(
        manifest.settings.sdf == 0,
        "{}: has a shape diameter already",
        a.data.display()
    );
    let start = std::time::Instant::now();
    for list in manifest.splits.values_mut() {
        let written: Vec<String> = list
            .par_iter()
            .map(|rel| append(&a.data, &a.out, rel))
            .collect::<anyhow::Result<_>>()?;
        *list = written;
    }
    manifest.settings.sdf = 1;
    let text = serde_json::to_string_pretty(&manifest)?;
    std::fs::write(a.out.join(MANIFEST_FILE), text)?;
    eprintln!(
        "wrote {} in {:.1} s",
        a.out.join(MANIFEST_FILE).display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Write bundle `rel` of `data` with the column appended to the same place under `out`;
/// returns its path relative to `out`.
fn append(data: &Path, out: &Path, rel: &str) -> anyhow::Result<String> {
    // An absolute path (a split_family manifest) would be written over its input.
    anyhow::ensure!(
        Path::new(rel).is_relative(),
        "{rel}: an absolute bundle path; append to the data set met prep wrote"
    );
    let mut b = Bundle::load(&data.join(rel))?;
    let vertices: Vec<[f64; 3]> = b
        .vertices
        .chunks_exact(3)
        .map(|v| [v[0] as f64, v[1] as f64, v[2] as f64])
        .collect();
    let faces: Vec<[u32; 3]> = b
        .faces
        .chunks_exact(3)
        .map(|f| [f[0] as u32, f[1] as u32, f[2] as u32])
        .collect();
    let (area, normal) = met::features::dual_graph::face_geometry(&vertices, &faces);
    let sdf = met::features::sdf::shape_diameter(&vertices, &faces, &normal, &area);
    let d = b.feature_dim();
    b.features = b
        .features
        .chunks_exact(d)
        .enumerate()
        .flat_map(|(i, row)| {
            let s = sdf.get(i).map_or(0.0, |&s| s as f32);
            row.iter().copied().chain([s])
        })
        .collect();
    b.meta.sdf = 1;
    let path = out.join(rel);
    std::fs::create_dir_all(path.parent().unwrap_or(out))?;
    b.save(&path)?;
    Ok(rel.to_string())
}
