//! The dual graph of a triangle mesh (faces are nodes, shared edges are arcs) and the per-face
//! geometry (areas, unit normals) the features need.

/// Dual graph of F faces.
#[derive(Debug, Clone, PartialEq)]
pub struct DualGraph {
    /// neighbors: [F][deg] faces sharing an edge with the face, ascending, no self, no repeats.
    /// A non-manifold edge (three or more faces) makes all its faces mutually adjacent.
    pub neighbors: Vec<Vec<u32>>,
    /// component: [F] connected-component id of each face, numbered by smallest face.
    pub component: Vec<u32>,
    pub num_components: usize,
}

impl DualGraph {
    /// Builds the dual graph. Errors when a face indexes a vertex outside `0..num_vertices`.
    pub fn new(faces: &[[u32; 3]], num_vertices: usize) -> crate::Result<Self> {
        // (lo, hi, face) for every edge of every face; sorting groups the faces of one edge,
        // which is faster than a hash map at these sizes and deterministic.
        let mut edges: Vec<(u32, u32, u32)> = Vec::with_capacity(faces.len() * 3);
        for (f, face) in faces.iter().enumerate() {
            if let Some(&bad) = face.iter().find(|&&v| v as usize >= num_vertices) {
                return Err(crate::Error::invalid(format!(
                    "face {f} references vertex {bad}, but the mesh has {num_vertices} vertices"
                )));
            }
            for (a, b) in [(face[0], face[1]), (face[1], face[2]), (face[2], face[0])] {
                if a != b {
                    edges.push((a.min(b), a.max(b), f as u32));
                }
            }
        }
        edges.sort_unstable();

        let mut neighbors: Vec<Vec<u32>> = vec![Vec::with_capacity(3); faces.len()];
        let mut start = 0;
        while start < edges.len() {
            let key = (edges[start].0, edges[start].1);
            let mut end = start + 1;
            while end < edges.len() && (edges[end].0, edges[end].1) == key {
                end += 1;
            }
            let group = &edges[start..end];
            for (x, &(_, _, fa)) in group.iter().enumerate() {
                for &(_, _, fb) in &group[x + 1..] {
                    if fa != fb {
                        neighbors[fa as usize].push(fb);
                        neighbors[fb as usize].push(fa);
                    }
                }
            }
            start = end;
        }
        for list in &mut neighbors {
            list.sort_unstable();
            list.dedup();
        }

        let (component, num_components) = components(&neighbors);
        Ok(Self {
            neighbors,
            component,
            num_components,
        })
    }

    pub fn num_faces(&self) -> usize {
        self.neighbors.len()
    }
}

/// Connected components by breadth-first search; ids ordered by each component's smallest face.
fn components(neighbors: &[Vec<u32>]) -> (Vec<u32>, usize) {
    const UNSEEN: u32 = u32::MAX;
    let mut component = vec![UNSEEN; neighbors.len()];
    let mut queue = Vec::new();
    let mut count = 0u32;
    for seed in 0..neighbors.len() {
        if component[seed] != UNSEEN {
            continue;
        }
        component[seed] = count;
        queue.clear();
        queue.push(seed as u32);
        while let Some(f) = queue.pop() {
            for &g in &neighbors[f as usize] {
                if component[g as usize] == UNSEEN {
                    component[g as usize] = count;
                    queue.push(g);
                }
            }
        }
        count += 1;
    }
    (component, count as usize)
}

/// Per-face area and unit normal of (v2 - v1) x (v3 - v1).
/// Returns (area: [F], normal: [F]). A degenerate face (zero-length cross product) gets area 0
/// and normal (0, 0, 0): there is no direction to report, and a NaN would poison the model.
pub fn face_geometry(vertices: &[[f64; 3]], faces: &[[u32; 3]]) -> (Vec<f64>, Vec<[f64; 3]>) {
    let mut area = Vec::with_capacity(faces.len());
    let mut normal = Vec::with_capacity(faces.len());
    for face in faces {
        let [a, b, c] = face.map(|v| vertices[v as usize]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        area.push(len / 2.0);
        if len > f64::MIN_POSITIVE && len.is_finite() {
            normal.push(n.map(|x| x / len));
        } else {
            normal.push([0.0; 3]);
        }
    }
    (area, normal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_and_fan() {
        // strip of three faces: 0-1 share (1,2), 1-2 share (2,3)
        let g = DualGraph::new(&[[0, 1, 2], [2, 1, 3], [2, 3, 4]], 5).unwrap();
        assert_eq!(g.neighbors, vec![vec![1], vec![0, 2], vec![1]]);
        assert_eq!(g.num_components, 1);
        // three faces on one edge (0,1): all mutually adjacent
        let g = DualGraph::new(&[[0, 1, 2], [1, 0, 3], [0, 1, 4]], 5).unwrap();
        assert_eq!(g.neighbors, vec![vec![1, 2], vec![0, 2], vec![0, 1]]);
    }

    #[test]
    fn out_of_range_vertex_is_an_error() {
        assert!(DualGraph::new(&[[0, 1, 7]], 3).is_err());
    }

    #[test]
    fn degenerate_face_has_no_nan() {
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let (a, n) = face_geometry(&v, &[[0, 1, 2], [0, 0, 1]]);
        assert_eq!(a, vec![0.0, 0.0]);
        assert_eq!(n, vec![[0.0; 3], [0.0; 3]]);
    }
}
