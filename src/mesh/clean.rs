//! Triangulation and cleaning, with the face maps that let labels follow the faces.

use super::{InputMesh, Mesh};
use std::collections::HashMap;

/// A polygon mesh fanned into triangles.
#[derive(Debug, Clone)]
pub struct Triangulated {
    pub mesh: Mesh,
    /// tri_to_input: [triangles]  the input polygon each triangle came from
    pub tri_to_input: Vec<u32>,
}

/// Fan every polygon (v0, vi, vi+1) into triangles, in file order; a triangle stays as it is.
/// The input must have passed [`super::check`] (>= 3 in-range vertex ids per face).
pub fn triangulate(input: &InputMesh) -> Triangulated {
    let n: usize = input.faces.iter().map(|f| f.len().saturating_sub(2)).sum();
    let mut faces = Vec::with_capacity(n);
    let mut tri_to_input = Vec::with_capacity(n);
    for (p, f) in input.faces.iter().enumerate() {
        for i in 1..f.len().saturating_sub(1) {
            faces.push([f[0], f[i], f[i + 1]]);
            tri_to_input.push(p as u32);
        }
    }
    Triangulated {
        mesh: Mesh {
            vertices: input.vertices.clone(),
            faces,
        },
        tri_to_input,
    }
}

/// A cleaned mesh and where its faces came from.
#[derive(Debug, Clone)]
pub struct Cleaned {
    pub mesh: Mesh,
    /// kept: [output faces]  the input triangle each output face is (ascending)
    pub kept: Vec<u32>,
    /// input_to_output: [input triangles]  the output face of each input triangle: itself when
    /// kept, the kept copy for a duplicate, `None` for a degenerate triangle
    pub input_to_output: Vec<Option<u32>>,
}

impl Cleaned {
    /// Whether cleaning changed nothing (same vertices, same faces, same order).
    pub fn unchanged(&self, input: &Mesh) -> bool {
        self.mesh == *input
    }
}

/// Relative area below which a triangle counts as degenerate (times the squared bounding-box
/// diagonal): catches collinear corners that rounding keeps from an exact zero.
const DEGENERATE_AREA: f64 = 1e-14;

/// Merge exactly equal vertices, drop degenerate triangles (a repeated corner or zero area) and
/// duplicate triangles (same three corners in any order), then drop unreferenced vertices.
/// Surviving faces and vertices keep their relative order, so a mesh that needs no change comes
/// back identical.
pub fn clean(mesh: &Mesh) -> Cleaned {
    // 1. Exactly equal positions share the first vertex that has them (-0.0 counts as 0.0).
    let key = |v: &[f64; 3]| v.map(|x| (x + 0.0).to_bits());
    let mut first: HashMap<[u64; 3], u32> = HashMap::with_capacity(mesh.vertices.len());
    let canon: Vec<u32> = mesh
        .vertices
        .iter()
        .enumerate()
        .map(|(i, v)| *first.entry(key(v)).or_insert(i as u32))
        .collect();

    let diag2 = bbox_diagonal_sq(&mesh.vertices);
    let min_area = DEGENERATE_AREA * diag2;

    // 2. Faces: degenerate ones go, duplicates point at their first copy.
    let mut seen: HashMap<[u32; 3], u32> = HashMap::with_capacity(mesh.faces.len());
    let mut kept = Vec::with_capacity(mesh.faces.len());
    let mut faces = Vec::with_capacity(mesh.faces.len());
    let mut input_to_output = Vec::with_capacity(mesh.faces.len());
    for (t, f) in mesh.faces.iter().enumerate() {
        let g = f.map(|v| canon[v as usize]);
        let [a, b, c] = g.map(|v| &mesh.vertices[v as usize]);
        if g[0] == g[1] || g[1] == g[2] || g[0] == g[2] || super::triangle_area(a, b, c) <= min_area
        {
            input_to_output.push(None);
            continue;
        }
        let mut sorted = g;
        sorted.sort_unstable();
        let next = faces.len() as u32;
        let out = *seen.entry(sorted).or_insert(next);
        if out == next {
            faces.push(g);
            kept.push(t as u32);
        }
        input_to_output.push(Some(out));
    }

    // 3. Compact vertices in their original order.
    let (vertices, faces) = compact(&mesh.vertices, &faces);
    Cleaned {
        mesh: Mesh { vertices, faces },
        kept,
        input_to_output,
    }
}

/// Keep only the vertices `faces` use, in their original order, and renumber the faces.
pub fn compact(vertices: &[[f64; 3]], faces: &[[u32; 3]]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut new_id = vec![u32::MAX; vertices.len()];
    for f in faces {
        for &v in f {
            new_id[v as usize] = 0;
        }
    }
    let mut out = Vec::new();
    for (i, v) in vertices.iter().enumerate() {
        if new_id[i] == 0 {
            new_id[i] = out.len() as u32;
            out.push(*v);
        }
    }
    let faces = faces
        .iter()
        .map(|f| f.map(|v| new_id[v as usize]))
        .collect();
    (out, faces)
}

fn bbox_diagonal_sq(vertices: &[[f64; 3]]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    if vertices.is_empty() {
        return 0.0;
    }
    (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum()
}

/// Edges used by more than two faces, and edges used by exactly one (boundary).
/// Returns (non-manifold edge count, boundary edge count).
pub fn edge_manifold_stats(faces: &[[u32; 3]]) -> (usize, usize) {
    let mut count: HashMap<[u32; 2], u32> = HashMap::with_capacity(faces.len() * 2);
    for f in faces {
        for i in 0..3 {
            let (a, b) = (f[i], f[(i + 1) % 3]);
            *count.entry([a.min(b), a.max(b)]).or_default() += 1;
        }
    }
    let non_manifold = count.values().filter(|&&c| c > 2).count();
    let boundary = count.values().filter(|&&c| c == 1).count();
    (non_manifold, boundary)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> InputMesh {
        InputMesh {
            vertices: vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]],
            faces: vec![vec![0, 1, 2, 3]],
        }
    }

    #[test]
    fn fan_triangulation_keeps_polygon_map() {
        let mut m = quad();
        m.faces.push(vec![0, 1, 2]);
        let t = triangulate(&m);
        assert_eq!(t.mesh.faces, vec![[0, 1, 2], [0, 2, 3], [0, 1, 2]]);
        assert_eq!(t.tri_to_input, vec![0, 0, 1]);
    }

    #[test]
    fn clean_mesh_is_unchanged() {
        let t = triangulate(&quad());
        let c = clean(&t.mesh);
        assert!(c.unchanged(&t.mesh));
        assert_eq!(c.kept, vec![0, 1]);
        assert_eq!(c.input_to_output, vec![Some(0), Some(1)]);
    }

    #[test]
    fn merges_drops_and_maps() {
        // Vertex 4 duplicates vertex 2, vertex 5 is unused; face 1 is face 0 reversed and via the
        // duplicate vertex; face 2 repeats a corner; face 3 has zero area (collinear).
        let mesh = Mesh {
            vertices: vec![
                [0., 0., 0.],
                [1., 0., 0.],
                [1., 1., 0.],
                [0., 1., 0.],
                [1., 1., 0.],
                [9., 9., 9.],
                [2., 0., 0.],
            ],
            faces: vec![[0, 1, 2], [4, 1, 0], [0, 0, 3], [0, 1, 6], [0, 2, 3]],
        };
        let c = clean(&mesh);
        assert_eq!(c.mesh.faces, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(c.mesh.vertices.len(), 4);
        assert_eq!(c.kept, vec![0, 4]);
        assert_eq!(
            c.input_to_output,
            vec![Some(0), Some(0), None, None, Some(1)]
        );
    }

    #[test]
    fn manifold_stats() {
        // Three triangles on one edge: one non-manifold edge, six boundary edges.
        let f = [[0, 1, 2], [0, 1, 3], [0, 1, 4]];
        assert_eq!(edge_manifold_stats(&f), (1, 6));
    }
}
