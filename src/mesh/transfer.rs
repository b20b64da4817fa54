//! Carrying faces and labels between a mesh and its simplified version.
//!
//! Label transfer rule (input -> simplified), also in the README:
//! 1. every input face is assigned to the simplified face nearest to its centroid
//!    ([`FaceLocator::nearest`]: true point-to-triangle distance among the simplified faces whose
//!    centroids are the 8 nearest, found with a k-d tree);
//! 2. each simplified face takes the label with the largest total area among the input faces
//!    assigned to it (unlabelled input faces do not vote; ties go to the smaller label);
//! 3. a simplified face no input face was assigned to takes the label of the input face nearest
//!    to its own centroid (same search, the other way round).
//!
//! The map of step 1 is also what `met predict` uses to give every input face a label.

use super::{centroid, cross, dot, sub, Mesh};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::collections::HashMap;
use std::num::NonZero;

/// Candidates (nearest centroids) whose triangles are measured exactly.
const CANDIDATES: usize = 8;

/// Nearest-face queries on one mesh.
pub struct FaceLocator<'a> {
    mesh: &'a Mesh,
    tree: ImmutableKdTree<f64, 3>,
}

impl<'a> FaceLocator<'a> {
    /// `None` for a mesh without faces.
    pub fn new(mesh: &'a Mesh) -> Option<Self> {
        if mesh.faces.is_empty() {
            return None;
        }
        let centroids = mesh.face_centroids();
        let tree = ImmutableKdTree::new_from_slice(&centroids).ok()?;
        Some(Self { mesh, tree })
    }

    /// The face nearest to `p` (smallest point-to-triangle distance among the faces with the
    /// nearest centroids; ties to the smaller face id).
    pub fn nearest(&self, p: &[f64; 3]) -> u32 {
        let k =
            NonZero::new(CANDIDATES.min(self.mesh.faces.len())).unwrap_or(NonZero::<usize>::MIN);
        let hits = self
            .tree
            .query(p)
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .execute();
        let mut best = (f64::INFINITY, u32::MAX);
        for h in hits {
            let [a, b, c] = self.mesh.corners(h.item as usize);
            let d = point_triangle_distance_sq(p, a, b, c);
            if d < best.0 || (d == best.0 && h.item < best.1) {
                best = (d, h.item);
            }
        }
        best.1
    }

    /// The nearest face of this mesh to each face centroid of `other`.
    /// map: [other faces]
    pub fn nearest_to_faces(&self, other: &Mesh) -> Vec<u32> {
        use rayon::prelude::*;
        other
            .face_centroids()
            .par_iter()
            .map(|c| self.nearest(c))
            .collect()
    }
}

/// Labels of the simplified mesh from labels of the input mesh, by the rule in the module docs.
/// `input_to_simplified`: [input faces], from [`FaceLocator::nearest_to_faces`].
/// labels: [simplified faces], -1 only when no input face carries a label.
pub fn transfer_labels(
    input: &Mesh,
    input_labels: &[i64],
    simplified: &Mesh,
    input_to_simplified: &[u32],
) -> Vec<i64> {
    let areas = input.face_areas();
    let mut votes: Vec<HashMap<i64, f64>> = vec![HashMap::new(); simplified.faces.len()];
    for (f, (&s, &l)) in input_to_simplified.iter().zip(input_labels).enumerate() {
        if l >= 0 {
            *votes[s as usize].entry(l).or_default() += areas[f];
        }
    }
    // Only faces nobody voted for need the reverse search; most meshes have none.
    let input_locator = if votes.iter().any(HashMap::is_empty) {
        FaceLocator::new(input)
    } else {
        None
    };
    let centroids = simplified.face_centroids();
    votes
        .iter()
        .enumerate()
        .map(|(s, v)| {
            let winner = v
                .iter()
                .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(a.0)))
                .map(|(&l, _)| l);
            winner.unwrap_or_else(|| match &input_locator {
                Some(loc) => input_labels[loc.nearest(&centroids[s]) as usize],
                None => -1,
            })
        })
        .collect()
}

/// Squared distance from `p` to triangle (a, b, c): the closest-point case analysis of
/// Ericson, "Real-Time Collision Detection", 5.1.5 (small enough to write here).
pub fn point_triangle_distance_sq(p: &[f64; 3], a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> f64 {
    let d2 = |q: [f64; 3]| {
        let d = sub(p, &q);
        dot(&d, &d)
    };
    let lerp = |u: &[f64; 3], w: &[f64; 3], t: f64| {
        [
            u[0] + t * (w[0] - u[0]),
            u[1] + t * (w[1] - u[1]),
            u[2] + t * (w[2] - u[2]),
        ]
    };
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2_) = (dot(&ab, &ap), dot(&ac, &ap));
    if d1 <= 0.0 && d2_ <= 0.0 {
        return d2(*a);
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(&ab, &bp), dot(&ac, &bp));
    if d3 >= 0.0 && d4 <= d3 {
        return d2(*b);
    }
    let vc = d1 * d4 - d3 * d2_;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return d2(lerp(a, b, d1 / (d1 - d3)));
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(&ab, &cp), dot(&ac, &cp));
    if d6 >= 0.0 && d5 <= d6 {
        return d2(*c);
    }
    let vb = d5 * d2_ - d1 * d6;
    if vb <= 0.0 && d2_ >= 0.0 && d6 <= 0.0 {
        return d2(lerp(a, c, d2_ / (d2_ - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return d2(lerp(b, c, (d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        // Degenerate triangle: fall back to its centroid.
        return d2(centroid(a, b, c));
    }
    let n = cross(&ab, &ac);
    let dn = dot(&ap, &n);
    dn * dn / dot(&n, &n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_triangle_cases() {
        let (a, b, c) = ([0., 0., 0.], [1., 0., 0.], [0., 1., 0.]);
        let d = |p: [f64; 3]| point_triangle_distance_sq(&p, &a, &b, &c);
        assert!((d([0.2, 0.2, 2.0]) - 4.0).abs() < 1e-12); // above the interior
        assert!((d([-1., -1., 0.]) - 2.0).abs() < 1e-12); // vertex region a
        assert!((d([0.5, -1., 0.]) - 1.0).abs() < 1e-12); // edge ab
        assert!((d([1., 1., 0.]) - 0.5).abs() < 1e-12); // edge bc
    }

    #[test]
    fn votes_by_area_and_fallback() {
        // Simplified: two far-apart triangles; input: three small faces near the first one.
        let simplified = Mesh {
            vertices: vec![
                [0., 0., 0.],
                [1., 0., 0.],
                [0., 1., 0.],
                [10., 0., 0.],
                [11., 0., 0.],
                [10., 1., 0.],
            ],
            faces: vec![[0, 1, 2], [3, 4, 5]],
        };
        let input = Mesh {
            vertices: vec![
                [0., 0., 0.],
                [0.5, 0., 0.],
                [0., 0.5, 0.],
                [0.1, 0., 0.],
                [0.2, 0., 0.],
                [0.1, 0.1, 0.],
            ],
            faces: vec![[0, 1, 2], [3, 4, 5], [3, 5, 4]],
        };
        let loc = FaceLocator::new(&simplified).unwrap();
        let map = loc.nearest_to_faces(&input);
        assert_eq!(map, vec![0, 0, 0]);
        // The big face (label 2) outweighs two small ones (label 1); face 1 gets no votes and
        // takes the label of the nearest input face (the big one, whose corner is nearest).
        let labels = transfer_labels(&input, &[2, 1, 1], &simplified, &map);
        assert_eq!(labels, vec![2, 2]);
    }
}
