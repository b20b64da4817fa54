//! Per-face model inputs (DESIGN.md section 3): dual graph, Laplacian eigenvectors, normals,
//! standardised coordinates and connectivity-constrained Ward clusters.

use crate::mesh::Mesh;

/// Settings of the feature stage.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FeatureSettings {
    /// E, the number of Laplacian eigenvectors (default 16).
    pub eigenvectors: usize,
    /// lambda: M = round(V / lambda) clusters (default 8).
    pub lambda: f64,
}

impl Default for FeatureSettings {
    fn default() -> Self {
        Self {
            eigenvectors: 16,
            lambda: 8.0,
        }
    }
}

/// Features of one mesh with F faces and V vertices (unpadded).
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    /// vertices: [V] standardised to [-1, 1] (bbox centre, half the largest extent)
    pub vertices: Vec<[f64; 3]>,
    /// features: [F, 12 + E]  v1 v2 v3 normal eigvecs
    pub features: Vec<f32>,
    /// neighbors: [F][<= K]  dual-graph neighbours, ascending
    pub neighbors: Vec<Vec<u32>>,
    /// area: [F] in standardised coordinates
    pub area: Vec<f64>,
    /// cluster: [F] ids 0..num_clusters, numbered by each cluster's smallest face
    pub cluster: Vec<u32>,
    pub num_clusters: usize,
    /// The eigenvalues of the E eigenvectors kept.
    pub eigenvalues: Vec<f64>,
}

/// Compute every feature of `mesh` (a cleaned, already simplified mesh).
pub fn compute(mesh: &Mesh, settings: &FeatureSettings) -> crate::Result<Features> {
    let _ = (mesh, settings);
    Err(crate::Error::invalid(
        "features::compute is not implemented yet",
    ))
}
