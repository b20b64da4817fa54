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

use clap::Parser as _;
use met::bundle::Bundle;

#[path = "common/append.rs"]
mod append;

/// Columns appended to each row.
const FOLD_COLUMNS: usize = 3;

fn main() -> anyhow::Result<()> {
    let a = append::Args::parse();
    let refuse = append::refuse_diameter;
    let counted = (FOLD_COLUMNS, append::CountedAs::Signature);
    append::append_columns(&a.data, &a.out, refuse, counted, fold_table)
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

/// folds: [N, 3]  each real face's fold columns, 0 for padding rows.
fn fold_table(b: &Bundle) -> Vec<f32> {
    let f = b.num_faces();
    (0..b.n)
        .flat_map(|i| {
            if i < f {
                fold_columns(b, i)
            } else {
                [0.0; FOLD_COLUMNS]
            }
        })
        .collect()
}
