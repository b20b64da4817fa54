//! Subdivision, four times the faces with known face parents: midpoint (the shape unchanged)
//! and Loop's (a smooth surface through the same control mesh). Tests and benchmarks use them
//! to build large real meshes (over the prep limits) from small ones: a Loop-subdivided body
//! stands in for a dense scan, which prep's edge collapse then tessellates its own way.
//! Written here because it is a few lines over the edge map; the mesh crates we use do not
//! subdivide.

use super::Mesh;
use std::collections::HashMap;

/// Every triangle split into four at its edge midpoints (shared edges share their midpoint, so
/// a closed mesh stays closed). Face `f` of `mesh` becomes faces `4f..4f + 4` of the result,
/// each with the parent's orientation; the original vertices keep their ids.
pub fn subdivide(mesh: &Mesh) -> Mesh {
    split(mesh, |a, b| {
        let (p, q) = (mesh.vertices[a as usize], mesh.vertices[b as usize]);
        [0, 1, 2].map(|k| 0.5 * (p[k] + q[k]))
    })
}

/// Loop subdivision (Loop 1987): the faces of [`subdivide`] (face `f` becomes `4f..4f + 4`),
/// with an interior edge's new vertex at 3/8 of its ends plus 1/8 of the two opposite corners,
/// and an old vertex of n neighbours moved to (1 - n beta) v + beta (their sum), beta = 3/16
/// for n = 3, else 3 / (8 n). Border and non-manifold edges take their midpoint, and vertices
/// on them stay put, so an open mesh keeps its outline.
pub fn loop_subdivide(mesh: &Mesh) -> Mesh {
    let v = &mesh.vertices;
    // Edge (sorted ends) -> the corners opposite it, one per face; `edges` in the order first
    // seen, so that the sums below do not depend on the map's hashing.
    let mut opposite: HashMap<[u32; 2], Vec<u32>> =
        HashMap::with_capacity(mesh.faces.len() * 3 / 2);
    let mut edges = Vec::with_capacity(mesh.faces.len() * 3 / 2);
    for t in &mesh.faces {
        for i in 0..3 {
            let (a, b, c) = (t[i], t[(i + 1) % 3], t[(i + 2) % 3]);
            let key = [a.min(b), a.max(b)];
            opposite
                .entry(key)
                .or_insert_with(|| {
                    edges.push(key);
                    Vec::new()
                })
                .push(c);
        }
    }
    let mut out = split(mesh, |a, b| match opposite[&[a.min(b), a.max(b)]][..] {
        [c, d] => {
            let [p, q, r, s] = [a, b, c, d].map(|i| v[i as usize]);
            [0, 1, 2].map(|k| 0.375 * (p[k] + q[k]) + 0.125 * (r[k] + s[k]))
        }
        _ => [0, 1, 2].map(|k| 0.5 * (v[a as usize][k] + v[b as usize][k])),
    });
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); v.len()];
    let mut fixed = vec![false; v.len()];
    for &[a, b] in &edges {
        neighbours[a as usize].push(b);
        neighbours[b as usize].push(a);
        if opposite[&[a, b]].len() != 2 {
            (fixed[a as usize], fixed[b as usize]) = (true, true);
        }
    }
    for (i, ring) in neighbours.iter().enumerate() {
        let n = ring.len();
        if fixed[i] || n < 3 {
            continue;
        }
        let beta = if n == 3 {
            3.0 / 16.0
        } else {
            3.0 / (8.0 * n as f64)
        };
        let sum = ring
            .iter()
            .fold([0.0; 3], |s, &j| [0, 1, 2].map(|k| s[k] + v[j as usize][k]));
        out.vertices[i] = [0, 1, 2].map(|k| (1.0 - n as f64 * beta) * v[i][k] + beta * sum[k]);
    }
    out
}

/// The four-way split of every triangle, each edge's new vertex placed by `edge_point(a, b)`.
fn split(mesh: &Mesh, edge_point: impl Fn(u32, u32) -> [f64; 3]) -> Mesh {
    let mut vertices = mesh.vertices.clone();
    let mut mid: HashMap<[u32; 2], u32> = HashMap::with_capacity(mesh.faces.len() * 3 / 2);
    let mut faces = Vec::with_capacity(mesh.faces.len() * 4);
    for t in &mesh.faces {
        let mut e = [0u32; 3];
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            e[i] = *mid.entry([a.min(b), a.max(b)]).or_insert_with(|| {
                vertices.push(edge_point(a, b));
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

    fn octahedron() -> Mesh {
        let vertices = vec![
            [1., 0., 0.],
            [-1., 0., 0.],
            [0., 1., 0.],
            [0., -1., 0.],
            [0., 0., 1.],
            [0., 0., -1.],
        ];
        let faces = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        Mesh { vertices, faces }
    }

    #[test]
    fn loop_shrinks_an_octahedron_towards_a_sphere_and_keeps_it_closed() {
        let m = octahedron();
        let s = loop_subdivide(&m);
        assert_eq!((s.vertices.len(), s.faces.len()), (6 + 12, 32));
        assert_eq!(s.faces, subdivide(&m).faces, "the midpoint split's faces");
        assert_eq!(crate::mesh::clean::edge_manifold_stats(&s.faces), (0, 0));
        let norm = |p: [f64; 3]| p.iter().map(|x| x * x).sum::<f64>().sqrt();
        // A corner of 4 neighbours: beta = 3/32, so 1 - 4 beta = 5/8 of it stays (its
        // neighbours sum to 0); an edge point: 3/8 (a + b) + 1/8 (c + d), here of norm
        // |3/8 (a + b)| = 3/8 sqrt 2 (its two opposite corners are antipodal).
        for p in &s.vertices[..6] {
            assert!((norm(*p) - 0.625).abs() < 1e-12, "{p:?}");
        }
        for p in &s.vertices[6..] {
            assert!((norm(*p) - 0.375 * 2f64.sqrt()).abs() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn loop_keeps_a_flat_open_grid_flat_and_its_border_in_place() {
        // Two triangles of the unit square: every edge but the diagonal is a border.
        let m = Mesh {
            vertices: vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]],
            faces: vec![[0, 1, 2], [0, 2, 3]],
        };
        let s = loop_subdivide(&m);
        assert_eq!(&s.vertices[..4], &m.vertices[..], "border vertices stay");
        assert!(s.vertices.iter().all(|p| p[2] == 0.0), "flat");
        // The diagonal's point: 3/8 of (0,0) + (1,1) plus 1/8 of (1,0) + (0,1).
        assert!(s.vertices.contains(&[0.5, 0.5, 0.0]));
        let area: f64 = s.face_areas().iter().sum();
        assert!((area - 1.0).abs() < 1e-12, "{area}");
    }
}
