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

use clap::Parser as _;
use met::bundle::Bundle;

#[path = "common/append.rs"]
mod append;

fn main() -> anyhow::Result<()> {
    let a = append::Args::parse();
    let refuse =
        |s: &met::prep::PrepSettings| (s.sdf > 0).then_some("has a shape diameter already");
    let counted = (1, append::CountedAs::Diameter);
    append::append_columns(&a.data, &a.out, refuse, counted, diameter_column)
}

/// diameter: [N]  each real face's shape diameter, 0 for padding rows.
fn diameter_column(b: &Bundle) -> Vec<f32> {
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
    (0..b.n)
        .map(|i| sdf.get(i).map_or(0.0, |&s| s as f32))
        .collect()
}
