//! Shared by tests/simplify.rs and benches/prep.rs: builds large real meshes from small ones.

use met::mesh::Mesh;
use std::collections::HashMap;

/// Midpoint subdivision: every triangle into four; children keep the parent's label.
pub fn subdivide(m: &Mesh, labels: &[i64]) -> (Mesh, Vec<i64>) {
    let mut vertices = m.vertices.clone();
    let mut mid: HashMap<[u32; 2], u32> = HashMap::new();
    let mut faces = Vec::with_capacity(m.faces.len() * 4);
    let mut out_labels = Vec::with_capacity(m.faces.len() * 4);
    for (f, t) in m.faces.iter().enumerate() {
        let mut e = [0u32; 3];
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            e[i] = *mid.entry([a.min(b), a.max(b)]).or_insert_with(|| {
                let (p, q) = (m.vertices[a as usize], m.vertices[b as usize]);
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
        out_labels.extend([labels[f]; 4]);
    }
    (Mesh { vertices, faces }, out_labels)
}
