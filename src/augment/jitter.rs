//! `met train --jitter J`: random noise on the vertex positions, for meshes tessellated or
//! scanned otherwise than the training set's (other triangle shapes, small bumps).
//!
//! Every vertex of the mesh moves by its own Gaussian offset, each coordinate with standard
//! deviation J x the mesh's mean edge length (as it stands when the jitter is drawn), so the
//! noise is the same share of a triangle on coarse and fine meshes. The offsets are drawn per
//! vertex of the bundle's `faces`, not per feature row: a vertex shared by several faces
//! moves the same in each, and the mesh stays closed. Each face's normal becomes its moved
//! triangle's ([`super::warp::move_corners`]); the Laplacian eigenvectors (of the mesh's
//! connectivity and shape) are left as they are.

use super::warp::move_corners;
use crate::bundle::Bundle;
use rand::Rng;
use rand_distr::StandardNormal;

/// Mean length of the real faces' edges in the feature rows (each interior edge counted once
/// per face it bounds); 0 for a bundle without faces.
pub fn mean_edge_length(bundle: &Bundle) -> f32 {
    let d = bundle.feature_dim();
    let f = bundle.meta.num_faces.min(bundle.n);
    let mut sum = 0.0f64;
    for row in bundle.features.chunks_exact(d).take(f) {
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            let len2: f32 = (0..3)
                .map(|k| (row[3 * a + k] - row[3 * b + k]).powi(2))
                .sum();
            sum += len2.sqrt() as f64;
        }
    }
    if f == 0 {
        0.0
    } else {
        (sum / (3 * f) as f64) as f32
    }
}

/// Move every vertex of `bundle` by a Gaussian offset of standard deviation `share` x the
/// mean edge length per coordinate, drawn from `rng` (3 numbers per vertex, in vertex order).
pub fn random_jitter(bundle: &mut Bundle, share: f32, rng: &mut impl Rng) {
    let sigma = share * mean_edge_length(bundle);
    let offsets: Vec<[f32; 3]> = (0..bundle.meta.num_vertices)
        .map(|_| [0; 3].map(|_| sigma * rng.sample::<f32, _>(StandardNormal)))
        .collect();
    jitter(bundle, &offsets);
}

/// Add `offsets[v]` (one per vertex of `bundle.faces`) to each real row's copy of vertex v;
/// each face's normal becomes its moved triangle's.
pub fn jitter(bundle: &mut Bundle, offsets: &[[f32; 3]]) {
    let (d, f) = (bundle.feature_dim(), bundle.meta.num_faces.min(bundle.n));
    let faces = &bundle.faces;
    move_corners(&mut bundle.features, d, f, |i, c, p| {
        let o = offsets[faces[3 * i + c] as usize];
        [p[0] + o[0], p[1] + o[1], p[2] + o[2]]
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The strip's two triangles, with their rows holding its vertices and normals.
    fn strip() -> Bundle {
        let mut b = crate::bundle::tests::strip_bundle();
        let d = b.feature_dim();
        for (i, row) in b.features.chunks_exact_mut(d).take(2).enumerate() {
            for c in 0..3 {
                let v = b.faces[3 * i + c] as usize;
                row[3 * c..3 * c + 3].copy_from_slice(&b.vertices[3 * v..3 * v + 3]);
            }
            row[9..12].copy_from_slice(&[0.0, 0.0, 1.0]);
        }
        b
    }

    #[test]
    fn edges_of_the_unit_strip() {
        // Each triangle: two unit legs and a diagonal of sqrt 2.
        let want = (2.0 + 2f32.sqrt()) / 3.0;
        assert!((mean_edge_length(&strip()) - want).abs() < 1e-6);
    }

    #[test]
    fn a_shared_vertex_moves_the_same_in_every_face() {
        let mut b = strip();
        let orig = b.clone();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        random_jitter(&mut b, 0.1, &mut rng);
        let d = b.feature_dim();
        // Vertices 1 and 2 are in both faces: slots (0,1)/(1,1) and (0,2)/(1,0).
        let pos = |row: usize, slot: usize| &b.features[row * d + 3 * slot..row * d + 3 * slot + 3];
        assert_eq!(pos(0, 1), pos(1, 1));
        assert_eq!(pos(0, 2), pos(1, 0));
        assert_ne!(pos(0, 0), &orig.features[0..3]);
        // Each offset is within 5 standard deviations, and the normals stay unit.
        let sigma = 0.1 * mean_edge_length(&orig);
        for k in 0..9 {
            assert!((b.features[k] - orig.features[k]).abs() < 5.0 * sigma);
        }
        for row in b.features.chunks_exact(d).take(2) {
            let len: f32 = row[9..12].iter().map(|x| x * x).sum();
            assert!((len - 1.0).abs() < 1e-5);
        }
        // Padding rows stay zero.
        assert!(b.features[2 * d..].iter().all(|&x| x == 0.0));
    }

    #[test]
    fn a_uniform_offset_keeps_the_normals_and_a_lifted_corner_turns_them() {
        let mut b = strip();
        let orig = b.clone();
        jitter(&mut b, &[[0.1, -0.2, 0.3]; 4]);
        let d = b.feature_dim();
        for (r, o) in b.features.chunks(d).zip(orig.features.chunks(d)).take(2) {
            for k in 0..9 {
                assert!((r[k] - o[k] - [0.1, -0.2, 0.3][k % 3]).abs() < 1e-6);
            }
            for k in 9..12 {
                assert!((r[k] - o[k]).abs() < 1e-6);
            }
        }
        // Vertex 0 (only in face 0) lifted along +z: face 0 tilts, face 1 does not.
        let mut b = strip();
        jitter(&mut b, &[[0.0, 0.0, 1.0], [0.0; 3], [0.0; 3], [0.0; 3]]);
        let n0 = &b.features[9..12];
        let want = [1.0, 1.0, 1.0].map(|x: f32| x / 3f32.sqrt());
        for k in 0..3 {
            assert!((n0[k] - want[k]).abs() < 1e-6, "{n0:?}");
        }
        assert_eq!(&b.features[d + 9..d + 12], &[0.0, 0.0, 1.0]);
    }
}
