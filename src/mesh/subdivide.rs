//! Midpoint subdivision: the shape unchanged, four times the faces. Tests and benchmarks use it
//! to build large real meshes (over the prep limits) from small ones, with known face parents.

use super::Mesh;
use std::collections::HashMap;

/// Every triangle split into four at its edge midpoints (shared edges share their midpoint, so
/// a closed mesh stays closed). Face `f` of `mesh` becomes faces `4f..4f + 4` of the result,
/// each with the parent's orientation; the original vertices keep their ids.
pub fn subdivide(mesh: &Mesh) -> Mesh {
    let mut vertices = mesh.vertices.clone();
    let mut mid: HashMap<[u32; 2], u32> = HashMap::with_capacity(mesh.faces.len() * 3 / 2);
    let mut faces = Vec::with_capacity(mesh.faces.len() * 4);
    for t in &mesh.faces {
        let mut e = [0u32; 3];
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            e[i] = *mid.entry([a.min(b), a.max(b)]).or_insert_with(|| {
                let (p, q) = (mesh.vertices[a as usize], mesh.vertices[b as usize]);
                vertices.push([0, 1, 2].map(|k| 0.5 * (p[k] + q[k])));
                (vertices.len() - 1) as u32
            });
        }
        faces.extend([
            [t[0], e[0], e[2]],
            [e[0], t[1], e[1]],
            [e[2], e[1], t[2]],
            [e[0], e[1], e[2]],
        ]);
    }
    Mesh { vertices, faces }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tetrahedron_keeps_area_and_stays_closed() {
        let m = Mesh {
            vertices: vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]],
            faces: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        };
        let s = subdivide(&m);
        assert_eq!((s.vertices.len(), s.faces.len()), (4 + 6, 16));
        let area = |m: &Mesh| m.face_areas().iter().sum::<f64>();
        assert!((area(&s) - area(&m)).abs() < 1e-12);
        // Each child's area is a quarter of its parent's.
        let (pa, ca) = (m.face_areas(), s.face_areas());
        for (f, a) in ca.iter().enumerate() {
            assert!((a - pa[f / 4] / 4.0).abs() < 1e-12, "child {f}");
        }
        // Closed: every edge is shared by exactly two faces.
        assert_eq!(crate::mesh::clean::edge_manifold_stats(&s.faces), (0, 0));
    }
}
