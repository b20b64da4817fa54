//! The normalised Laplacian L = I - D^-1/2 A D^-1/2 of the dual graph, and its null space.
//!
//! An isolated face (degree 0) has no D^-1/2; we give it L_ii = 0, as scipy's
//! `csgraph.laplacian(normed=True)` does. It is then a component of its own with eigenvalue 0
//! and null vector e_i, so "skip one zero eigenvalue per component" holds for it too.

use super::dual_graph::DualGraph;
use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;

#[derive(Debug, Clone)]
pub struct Laplacian<'g> {
    graph: &'g DualGraph,
    /// inv_sqrt_degree: [F], 0 for isolated faces
    inv_sqrt_degree: Vec<f64>,
    /// null: [F] entries of the unit null vectors, one per component (disjoint supports):
    /// sqrt(d_i) / sqrt(sum of d over the component), 1 for an isolated face.
    null: Vec<f64>,
}

impl<'g> Laplacian<'g> {
    pub fn new(graph: &'g DualGraph) -> Self {
        let degree: Vec<f64> = graph.neighbors.iter().map(|n| n.len() as f64).collect();
        let inv_sqrt_degree = degree
            .iter()
            .map(|&d| if d > 0.0 { 1.0 / d.sqrt() } else { 0.0 })
            .collect();
        let mut mass = vec![0.0f64; graph.num_components];
        for (f, &d) in degree.iter().enumerate() {
            mass[graph.component[f] as usize] += d;
        }
        let null = degree
            .iter()
            .enumerate()
            .map(|(f, &d)| {
                let m = mass[graph.component[f] as usize];
                if m > 0.0 {
                    (d / m).sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        Self {
            graph,
            inv_sqrt_degree,
            null,
        }
    }

    pub fn dim(&self) -> usize {
        self.graph.num_faces()
    }

    pub fn num_components(&self) -> usize {
        self.graph.num_components
    }

    /// y = L x. x, y: [F]
    pub fn apply(&self, x: &[f64], y: &mut [f64]) {
        for (i, nbrs) in self.graph.neighbors.iter().enumerate() {
            let si = self.inv_sqrt_degree[i];
            if nbrs.is_empty() {
                y[i] = 0.0;
                continue;
            }
            let mut acc = 0.0;
            for &j in nbrs {
                acc += self.inv_sqrt_degree[j as usize] * x[j as usize];
            }
            y[i] = x[i] - si * acc;
        }
    }

    /// Removes the null-space component of x in place (x -= sum_c u_c (u_c . x)). x: [F]
    pub fn project_out_null(&self, x: &mut [f64], dots: &mut Vec<f64>) {
        if self.graph.num_components == 1 {
            // the common case, without the per-face component lookups
            let d: f64 = self.null.iter().zip(x.iter()).map(|(u, v)| u * v).sum();
            x.iter_mut().zip(&self.null).for_each(|(v, u)| *v -= d * u);
            return;
        }
        dots.clear();
        dots.resize(self.graph.num_components, 0.0);
        for (i, &xi) in x.iter().enumerate() {
            dots[self.graph.component[i] as usize] += self.null[i] * xi;
        }
        for (i, xi) in x.iter_mut().enumerate() {
            *xi -= self.null[i] * dots[self.graph.component[i] as usize];
        }
    }

    /// Lower triangle (diagonal included) of L - sigma I: [F, F] sparse, for a Cholesky factor.
    pub fn shifted_lower(&self, sigma: f64) -> crate::Result<SparseColMat<usize, f64>> {
        let n = self.dim();
        let mut triplets = Vec::with_capacity(n * 4);
        for (i, nbrs) in self.graph.neighbors.iter().enumerate() {
            let diag = if nbrs.is_empty() { 0.0 } else { 1.0 };
            triplets.push(Triplet::new(i, i, diag - sigma));
            for &j in nbrs {
                let j = j as usize;
                if j > i {
                    let w = -self.inv_sqrt_degree[i] * self.inv_sqrt_degree[j];
                    triplets.push(Triplet::new(j, i, w));
                }
            }
        }
        SparseColMat::try_new_from_triplets(n, n, &triplets)
            .map_err(|e| crate::Error::invalid(format!("building the sparse Laplacian: {e:?}")))
    }

    /// Dense L + shift * sum_c u_c u_c^T: [F, F]. With shift above 2 (the largest possible
    /// eigenvalue of L) the null space moves to the top of the spectrum, so the smallest
    /// eigenvalues of this matrix are exactly the non-trivial ones of L.
    pub fn dense_deflated(&self, shift: f64) -> Mat<f64> {
        let n = self.dim();
        let mut m = Mat::<f64>::zeros(n, n);
        for (i, nbrs) in self.graph.neighbors.iter().enumerate() {
            m[(i, i)] = if nbrs.is_empty() { 0.0 } else { 1.0 };
            for &j in nbrs {
                m[(i, j as usize)] = -self.inv_sqrt_degree[i] * self.inv_sqrt_degree[j as usize];
            }
        }
        // Faces of one component, grouped, so the rank-one updates touch only their block.
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); self.graph.num_components];
        for (f, &c) in self.graph.component.iter().enumerate() {
            members[c as usize].push(f);
        }
        for comp in &members {
            for &i in comp {
                for &j in comp {
                    m[(i, j)] += shift * self.null[i] * self.null[j];
                }
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_vectors_are_in_the_kernel() {
        // two disjoint strips and an isolated face
        let faces = [
            [0, 1, 2],
            [2, 1, 3],
            [4, 5, 6],
            [6, 5, 7],
            [6, 7, 8],
            [9, 10, 11],
        ];
        let g = DualGraph::new(&faces, 12).unwrap();
        assert_eq!(g.num_components, 3);
        let l = Laplacian::new(&g);
        let mut y = vec![0.0; 6];
        l.apply(&l.null, &mut y);
        assert!(y.iter().all(|v| v.abs() < 1e-15), "{y:?}");
        let mut x = l.null.clone();
        let mut dots = Vec::new();
        l.project_out_null(&mut x, &mut dots);
        assert!(x.iter().all(|v| v.abs() < 1e-15), "{x:?}");
    }
}
