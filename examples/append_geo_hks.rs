//! Append a geometric heat kernel signature (16 columns) to every bundle of a prepared data set,
//! counted as signature columns (bundle and manifest `hks` + 16), for trying it before `met prep`
//! computes it (results/human_seg/geo_hks_validation.txt, rule G1).
//!
//! ```text
//! cargo run --release --example append_geo_hks -- --data prep/human --out prep/human_geo
//! ```
//!
//! `met prep --hks` sums over the eigenpairs of the dual graph's normalised Laplacian, which
//! sees the connectivity alone: two tessellations of one body (denser where the simplifier kept
//! detail) give it different signatures. This one sums over the eigenpairs of the cotangent
//! Laplacian with lumped vertex areas (L phi = lambda M phi), a discretisation of the surface's
//! Laplace-Beltrami operator: it follows the geometry, so it changes little with the
//! tessellation and not at all when the surface bends without stretching (Sun, Ovsjanikov and
//! Guibas 2009; DiffusionNet's input features). Per vertex
//! HKS_t(v) = sum_k exp(-lambda_k t) phi_k(v)^2 over the 128 smallest non-zero eigenpairs, at the
//! 16 times of `met::features::hks::times`; a face takes the mean of its corners, and each
//! column is divided by its area-weighted mean over the faces (scale-free). Written by hand:
//! no crate builds a cotangent Laplacian; the dense eigensolver is the library's (faer's) (a simplified mesh
//! has at most ~1,300 vertices).

use clap::Parser as _;
use faer::Mat;
use met::bundle::Bundle;

#[path = "common/append.rs"]
mod append;

/// Columns appended to each row.
const COLUMNS: usize = 16;
/// Eigenpairs summed over (the human set's `--hks-basis`).
const BASIS: usize = 128;

fn main() -> anyhow::Result<()> {
    let a = append::Args::parse();
    let refuse = append::refuse_diameter;
    let counted = (COLUMNS, append::CountedAs::Signature);
    append::append_columns(&a.data, &a.out, refuse, counted, |b| {
        signature_table(b).unwrap_or_else(|| ones_table(b))
    })
}

/// [N, 16]: 1 for each real face, 0 for padding rows.
fn ones_table(b: &Bundle) -> Vec<f32> {
    let mut table = vec![0.0f32; b.n * COLUMNS];
    table[..b.num_faces() * COLUMNS].fill(1.0);
    table
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross_norm(a: [f64; 3], b: [f64; 3]) -> f64 {
    let c = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    dot(c, c).sqrt()
}

/// The stiffness matrix (dense cotangent Laplacian, [V, V]), the lumped vertex areas [V] and
/// each face's area [F]. A face of (near) zero area adds nothing: its cotangents are undefined,
/// and leaving out a whole face keeps the matrix positive semi-definite.
fn cotangent_laplacian(corners: &[[usize; 3]], pos: &[[f64; 3]]) -> (Mat<f64>, Vec<f64>, Vec<f64>) {
    let v = pos.len();
    let mut stiffness = Mat::<f64>::zeros(v, v);
    let mut mass = vec![0.0; v];
    let twice_area: Vec<f64> = corners
        .iter()
        .map(|&[a, b, c]| cross_norm(sub(pos[b], pos[a]), sub(pos[c], pos[a])))
        .collect();
    let mean = twice_area.iter().sum::<f64>() / twice_area.len().max(1) as f64;
    for (f, &tri) in corners.iter().enumerate() {
        if twice_area[f] <= 1e-12 * mean {
            continue;
        }
        for k in 0..3 {
            // The corner k, opposite the edge (i, j).
            let (o, i, j) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            let (e1, e2) = (sub(pos[i], pos[o]), sub(pos[j], pos[o]));
            let w = 0.5 * dot(e1, e2) / twice_area[f];
            stiffness[(i, j)] -= w;
            stiffness[(j, i)] -= w;
            stiffness[(i, i)] += w;
            stiffness[(j, j)] += w;
            mass[o] += twice_area[f] / 6.0;
        }
    }
    (
        stiffness,
        mass,
        twice_area.iter().map(|a| a / 2.0).collect(),
    )
}

/// signature: [N, 16] each real face's geometric signature, 0 for padding rows; None when the
/// mesh has no usable eigenpair (then a real face's entries are 1, as `met prep --hks` gives).
fn signature_table(b: &Bundle) -> Option<Vec<f32>> {
    let nv = b.meta.num_vertices;
    let pos: Vec<[f64; 3]> = (0..nv)
        .map(|i| std::array::from_fn(|k| b.vertices[3 * i + k] as f64))
        .collect();
    let corners: Vec<[usize; 3]> = b
        .faces
        .chunks_exact(3)
        .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
        .collect();
    let (stiffness, mass, face_area) = cotangent_laplacian(&corners, &pos);
    let floor = 1e-12 * mass.iter().sum::<f64>() / nv.max(1) as f64;
    let inv_sqrt_mass: Vec<f64> = mass.iter().map(|&m| 1.0 / m.max(floor).sqrt()).collect();
    // M^-1/2 L M^-1/2: symmetric, with the eigenvalues of L phi = lambda M phi.
    let a = Mat::<f64>::from_fn(nv, nv, |i, j| {
        stiffness[(i, j)] * inv_sqrt_mass[i] * inv_sqrt_mass[j]
    });
    let (values, vectors) = met::features::eigen::symmetric_eigen(&a).ok()?;
    let top = values.iter().copied().fold(0.0f64, f64::max);
    // The null space (one constant per component) is left out, as the dual-graph signature's.
    let kept: Vec<usize> = (0..nv)
        .filter(|&k| values[k] > 1e-8 * top)
        .take(BASIS)
        .collect();
    let lambdas: Vec<f64> = kept.iter().map(|&k| values[k]).collect();
    let times = met::features::hks::times(&lambdas, COLUMNS);
    if times.len() != COLUMNS {
        return None;
    }
    // per_vertex: [V, 16]; phi_k(v) = M^-1/2 psi_k(v).
    let mut per_vertex = vec![0.0f64; nv * COLUMNS];
    for (&k, &lambda) in kept.iter().zip(&lambdas) {
        for (c, &t) in times.iter().enumerate() {
            let decay = (-lambda * t).exp();
            for v in 0..nv {
                let phi = vectors[(v, k)] * inv_sqrt_mass[v];
                per_vertex[v * COLUMNS + c] += decay * phi * phi;
            }
        }
    }
    let f = corners.len();
    let mut per_face = vec![0.0f64; f * COLUMNS];
    for (i, tri) in corners.iter().enumerate() {
        for c in 0..COLUMNS {
            per_face[i * COLUMNS + c] = tri
                .iter()
                .map(|&v| per_vertex[v * COLUMNS + c])
                .sum::<f64>()
                / 3.0;
        }
    }
    let total_area: f64 = face_area.iter().sum();
    let mut table = ones_table(b);
    for c in 0..COLUMNS {
        let mean = (0..f)
            .map(|i| per_face[i * COLUMNS + c] * face_area[i])
            .sum::<f64>()
            / total_area;
        if !(mean > 0.0 && mean.is_finite()) {
            continue;
        }
        for i in 0..f {
            table[i * COLUMNS + c] = (per_face[i * COLUMNS + c] / mean) as f32;
        }
    }
    table.iter().all(|x| x.is_finite()).then_some(table)
}
