//! Append three fold columns to every bundle of a prepared data set, counted as signature
//! columns (bundle and manifest `hks` + 3), for trying them before `met prep` computes them
//! (results/coseg_crease_validation.txt, rule D1).
//!
//! ```text
//! cargo run --release --example append_crease -- --data prep/coseg_vases --out prep/vases_crease
//! ```
//!
//! A face's folds with its dual-graph neighbours: the angle between their normals over pi,
//! positive where the fold is concave (a valley, where parts tend to meet), negative where it
//! is convex, by the graph cut's test ((c_i - c_j) . (n_i - n_j) > 0: convex). The columns are
//! the most concave fold, the mean fold and the most convex fold (0 for a face with no
//! neighbour). Rotations and scaling leave them unchanged; `--stretch` does not recompute them.

use clap::Parser;
use met::bundle::Bundle;
use met::prep::manifest::{Manifest, MANIFEST_FILE};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Columns appended to each row.
const FOLD_COLUMNS: usize = 3;

#[derive(Parser)]
struct Args {
    /// Prepared data set (`met prep` output, without `--sdf`).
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
    // The signature's columns come before the diameter's: appending after it would misname them.
    anyhow::ensure!(
        manifest.settings.sdf == 0,
        "{}: has a shape diameter column",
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
    manifest.settings.hks += FOLD_COLUMNS;
    let text = serde_json::to_string_pretty(&manifest)?;
    std::fs::write(a.out.join(MANIFEST_FILE), text)?;
    eprintln!(
        "wrote {} in {:.1} s",
        a.out.join(MANIFEST_FILE).display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Signed fold of faces `i` and `j` over pi: positive concave, negative convex.
fn fold(b: &Bundle, i: usize, j: usize) -> f32 {
    let (ni, nj) = (b.normal(i), b.normal(j));
    let (ci, cj) = (b.centroid(i), b.centroid(j));
    let parting: f64 = (0..3)
        .map(|a| (ci[a] - cj[a]) * (ni[a] - nj[a]) as f64)
        .sum();
    let angle = (b.normal_cos(i, j) as f64).clamp(-1.0, 1.0).acos() / std::f64::consts::PI;
    (if parting > 0.0 { -angle } else { angle }) as f32
}

/// The fold columns of face `i`: most concave, mean, most convex.
fn fold_columns(b: &Bundle, i: usize) -> [f32; FOLD_COLUMNS] {
    let folds: Vec<f32> = b.neighbors[i * b.k..(i + 1) * b.k]
        .iter()
        .filter(|&&j| j >= 0)
        .map(|&j| fold(b, i, j as usize))
        .collect();
    if folds.is_empty() {
        return [0.0; FOLD_COLUMNS];
    }
    let max = folds.iter().copied().fold(f32::MIN, f32::max);
    let min = folds.iter().copied().fold(f32::MAX, f32::min);
    let mean = folds.iter().sum::<f32>() / folds.len() as f32;
    [max, mean, min]
}

/// Write bundle `rel` of `data` with the columns appended to the same place under `out`;
/// returns its path relative to `out`.
fn append(data: &Path, out: &Path, rel: &str) -> anyhow::Result<String> {
    // An absolute path (a split_family manifest) would be written over its input.
    anyhow::ensure!(
        Path::new(rel).is_relative(),
        "{rel}: an absolute bundle path; append to the data set met prep wrote"
    );
    let mut b = Bundle::load(&data.join(rel))?;
    let d = b.feature_dim();
    let f = b.num_faces();
    let columns: Vec<[f32; FOLD_COLUMNS]> = (0..b.n)
        .map(|i| {
            if i < f {
                fold_columns(&b, i)
            } else {
                [0.0; FOLD_COLUMNS]
            }
        })
        .collect();
    b.features = b
        .features
        .chunks_exact(d)
        .zip(&columns)
        .flat_map(|(row, extra)| row.iter().copied().chain(extra.iter().copied()))
        .collect();
    b.meta.hks += FOLD_COLUMNS;
    let path = out.join(rel);
    std::fs::create_dir_all(path.parent().unwrap_or(out))?;
    b.save(&path)?;
    Ok(rel.to_string())
}
