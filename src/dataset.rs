//! Data set layouts (DESIGN.md section 2): MeshCNN, original COSEG, generic.

/// MeshCNN's edge order: walk faces in file order, take edges (f0,f1), (f1,f2), (f2,f0), sort
/// each pair; an edge not seen before gets the next id.
/// edges: [num_edges] of sorted vertex pairs
pub fn meshcnn_edges(faces: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut seen = std::collections::HashSet::with_capacity(faces.len() * 2);
    let mut edges = Vec::with_capacity(faces.len() * 3 / 2);
    for f in faces {
        for i in 0..3 {
            let (a, b) = (f[i], f[(i + 1) % 3]);
            let e = [a.min(b), a.max(b)];
            if seen.insert(e) {
                edges.push(e);
            }
        }
    }
    edges
}

#[cfg(test)]
mod tests {
    #[test]
    fn strip_edge_order() {
        let e = super::meshcnn_edges(&[[0, 1, 2], [2, 1, 3]]);
        assert_eq!(e, vec![[0, 1], [1, 2], [0, 2], [1, 3], [2, 3]]);
    }
}
