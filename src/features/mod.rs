//! Per-face model inputs (DESIGN.md section 3): dual graph, Laplacian eigenvectors, normals,
//! standardised coordinates and connectivity-constrained Ward clusters.
//!
//! Files: [`standardise`] (coordinates to [-1, 1]), [`dual_graph`] (adjacency, areas,
//! normals), [`laplacian`] and [`eigen`] (sparse shift-invert eigensolver on faer),
//! [`ward`] (scikit-learn-compatible constrained Ward), [`hks`] (heat kernel signature) and
//! [`sdf`] (shape diameter function), optional extras over DESIGN.md's rows.

pub mod dual_graph;
pub mod eigen;
pub mod hks;
pub mod lanczos;
pub mod laplacian;
pub mod sdf;
pub mod standardise;
pub mod ward;

use std::borrow::Cow;

use crate::mesh::Mesh;
use standardise::Standardise;

/// Settings of the feature stage.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FeatureSettings {
    /// E, the number of Laplacian eigenvectors (default 16).
    pub eigenvectors: usize,
    /// lambda: M = round(V / lambda) clusters (default 8).
    pub lambda: f64,
    /// H, heat-kernel-signature columns after the eigenvectors (default 0: DESIGN.md's rows).
    #[serde(default)]
    pub hks: usize,
    /// Eigenpairs the signature sums over: more than E gives it finer detail than the
    /// eigenvector columns carry (0: the E eigenvectors).
    #[serde(default)]
    pub hks_basis: usize,
    /// S, shape-diameter columns after the signature's: 0 (default) or 1.
    #[serde(default)]
    pub sdf: usize,
    /// How coordinates are centred and scaled (default: the bounding box, DESIGN.md's).
    #[serde(default, skip_serializing_if = "Standardise::is_bbox")]
    pub standardise: Standardise,
}

impl FeatureSettings {
    /// The eigenpairs the signature sums over: `hks_basis`, or E where it is 0.
    pub fn signature_basis(&self) -> usize {
        match self.hks_basis {
            0 => self.eigenvectors,
            b => b,
        }
    }
}

impl Default for FeatureSettings {
    fn default() -> Self {
        Self {
            eigenvectors: 16,
            lambda: 8.0,
            hks: 0,
            hks_basis: 0,
            sdf: 0,
            standardise: Standardise::Bbox,
        }
    }
}

/// Features of one mesh with F faces and V vertices (unpadded).
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    /// vertices: [V] standardised (`settings.standardise`; by default to [-1, 1])
    pub vertices: Vec<[f64; 3]>,
    /// features: [F, 12 + E + H + S]  v1 v2 v3 normal eigvecs hks sdf
    pub features: Vec<f32>,
    /// neighbors: [F][<= K]  dual-graph neighbours, ascending
    pub neighbors: Vec<Vec<u32>>,
    /// area: [F] in standardised coordinates
    pub area: Vec<f64>,
    /// cluster: [F] ids 0..num_clusters, numbered by each cluster's smallest face
    pub cluster: Vec<u32>,
    pub num_clusters: usize,
    /// The eigenvalues of the E eigenvectors kept. Fewer than E when the dual graph has fewer
    /// than E + components faces; the eigenvector columns without an eigenvalue are zero.
    pub eigenvalues: Vec<f64>,
    /// Connected components of the dual graph (one zero eigenvalue skipped per component).
    pub num_components: usize,
}

/// Width of a feature row: v1, v2, v3, normal, E eigenvector entries, H heat kernel
/// signature entries, then S shape diameters (12 + E + H + S). The one place that says so:
/// bundles, prep and the model's `in_dim` all use it.
pub fn feature_width(eigenvectors: usize, hks: usize, sdf: usize) -> usize {
    12 + eigenvectors + hks + sdf
}

/// M = round(V / lambda) (ties to even, as Python's `round`), at least the number of
/// components (one cluster per component at least) and at most the number of faces.
pub fn cluster_count(
    num_vertices: usize,
    num_faces: usize,
    components: usize,
    lambda: f64,
) -> usize {
    let m = (num_vertices as f64 / lambda).round_ties_even() as usize;
    m.max(components).max(1).min(num_faces)
}

/// Compute every feature of `mesh` (a cleaned, already simplified mesh). Single-threaded
/// (callers parallelise over meshes). Errors on a mesh without faces, an out-of-range vertex
/// index, non-finite coordinates, a zero-extent mesh, or bad settings.
pub fn compute(mesh: &Mesh, settings: &FeatureSettings) -> crate::Result<Features> {
    if !(settings.lambda.is_finite() && settings.lambda > 0.0) {
        return Err(crate::Error::invalid(format!(
            "lambda must be a positive number, got {}",
            settings.lambda
        )));
    }
    if mesh.faces.is_empty() {
        return Err(crate::Error::invalid("mesh has no faces"));
    }
    let graph = dual_graph::DualGraph::new(&mesh.faces, mesh.vertices.len())?;
    let vertices =
        standardise::standardise_with(settings.standardise, &mesh.vertices, &mesh.faces)?;
    let (area, normal) = dual_graph::face_geometry(&vertices, &mesh.faces);

    let e = settings.eigenvectors;
    let lap = laplacian::Laplacian::new(&graph);
    // One solve for both: the eigenvector columns are the first E of the signature's basis
    // (which needs no pairs beyond E when there is no signature).
    let basis = match settings.hks {
        0 => e,
        _ => settings.signature_basis(),
    };
    let solved = eigen::smallest_nontrivial(&lap, e.max(basis))?;
    let spectrum = leading(&solved, mesh.faces.len(), e);
    let signature_basis = leading(&solved, mesh.faces.len(), basis);

    // rows t_i in f64: Ward runs on these, as sklearn ran on the float64 features.
    let width = feature_width(e, 0, 0);
    let f = mesh.faces.len();
    let mut rows = vec![0.0f64; f * width];
    for (i, face) in mesh.faces.iter().enumerate() {
        let row = &mut rows[i * width..(i + 1) * width];
        for (c, &v) in face.iter().enumerate() {
            row[3 * c..3 * c + 3].copy_from_slice(&vertices[v as usize]);
        }
        row[9..12].copy_from_slice(&normal[i]);
        row[12..].copy_from_slice(&spectrum.vectors[i * e..(i + 1) * e]);
    }

    let num_clusters = cluster_count(
        mesh.vertices.len(),
        f,
        graph.num_components,
        settings.lambda,
    );
    let cluster = ward::ward_labels(&rows, width, &graph.neighbors, num_clusters);
    let num_clusters = cluster.iter().max().map_or(0, |&m| m as usize + 1);
    let s = &signature_basis;
    let signature = hks::heat_kernel_signature(&s.vectors, &s.values, f, settings.hks);
    let diameter = match settings.sdf {
        0 => Vec::new(),
        _ => sdf::shape_diameter(&vertices, &mesh.faces, &normal, &area),
    };
    let features = with_extras(&rows, width, &signature, settings.hks, &diameter);

    Ok(Features {
        vertices,
        features,
        neighbors: graph.neighbors,
        area,
        cluster,
        num_clusters,
        eigenvalues: spectrum.values.clone(),
        num_components: graph.num_components,
    })
}

/// The first `k` eigenpairs of `s` (all of them, borrowed, when it holds no more): vectors [F, k].
fn leading(s: &eigen::Spectrum, faces: usize, k: usize) -> Cow<'_, eigen::Spectrum> {
    let width = s.vectors.len().checked_div(faces).unwrap_or(0);
    if k >= width {
        return Cow::Borrowed(s);
    }
    Cow::Owned(eigen::Spectrum {
        values: s.values.iter().copied().take(k).collect(),
        vectors: s
            .vectors
            .chunks_exact(width)
            .flat_map(|r| &r[..k])
            .copied()
            .collect(),
        solver: s.solver,
    })
}

/// The rows t_i (width 12 + E) as f32, each followed by its `h` signature entries
/// (signature: [F, h]) and its shape diameter (diameter: [F], or empty for none). Ward has
/// clustered the rows without them, so clusters are DESIGN.md's whatever they are.
fn with_extras(
    rows: &[f64],
    width: usize,
    signature: &[f64],
    h: usize,
    diameter: &[f64],
) -> Vec<f32> {
    rows.chunks_exact(width)
        .enumerate()
        .flat_map(|(i, row)| {
            row.iter()
                .chain(&signature[i * h..(i + 1) * h])
                .chain(diameter.get(i))
        })
        .map(|&x| x as f32)
        .collect()
}
