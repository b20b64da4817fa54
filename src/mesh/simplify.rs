//! Quadric-error edge collapse with meshoptimizer (the `meshopt` crate), down to a vertex and a
//! face limit.

use super::clean::{clean, compact};
use super::Mesh;

/// Why simplification could not meet the limits (prep names the mesh file with it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SimplifyError(pub String);

/// Edge collapse (meshoptimizer's `classifyVertices`) scans, for every edge, the adjacency of
/// its far vertex, so its cost is the sum of squared vertex valences: about 6 * indices on an
/// ordinary mesh, quadratic on a fan (a 300k-triangle fan took 30 s). Above this many times the
/// index count, vertex clustering (linear) first brings the mesh near the limits.
const QUADRATIC_COST_FACTOR: u64 = 64;

/// Simplify `mesh` to at most `max_vertices` vertices and `max_faces` faces; a mesh already
/// within both limits comes back unchanged.
///
/// meshoptimizer's `simplify` takes a target index count and stops early when no collapse is
/// left under the error bound, and the vertex count follows the face count only roughly
/// (V ~ F / 2 for closed meshes), so the target is lowered until both limits hold. The error
/// bound is unlimited and borders are not locked: the limits are hard, the shape is best effort.
/// Should edge collapse stall (many tiny components, say), `simplify_sloppy` (vertex clustering)
/// finishes the job. The result is cleaned: only used vertices, no degenerate or duplicate faces.
pub fn simplify(mesh: &Mesh, max_vertices: usize, max_faces: usize) -> Result<Mesh, SimplifyError> {
    if mesh.vertices.len() <= max_vertices && mesh.faces.len() <= max_faces {
        return Ok(mesh.clone());
    }
    if max_faces == 0 || max_vertices < 3 {
        return Err(SimplifyError(format!(
            "limits of {max_vertices} vertices and {max_faces} faces are too small"
        )));
    }
    let positions: Vec<[f32; 3]> = mesh
        .vertices
        .iter()
        .map(|v| [v[0] as f32, v[1] as f32, v[2] as f32])
        .collect();
    let mut indices: Vec<u32> = mesh.faces.iter().flatten().copied().collect();
    if collapse_cost(&indices, mesh.vertices.len()) > QUADRATIC_COST_FACTOR * indices.len() as u64 {
        let target = (4 * max_faces).min(mesh.faces.len());
        let clustered =
            meshopt::simplify_sloppy_decoder(&indices, &positions, target * 3, f32::MAX, None);
        if !clustered.is_empty() {
            indices = clustered;
        }
    }
    // meshoptimizer asserts (aborts the process) on a target above the index count: a mesh
    // over the vertex limit only has fewer faces than max_faces.
    let mut target = max_faces.min(indices.len() / 3);
    let mut best: Option<Mesh> = None;
    for attempt in 0..24 {
        let sloppy = attempt >= 12;
        let out = if sloppy {
            meshopt::simplify_sloppy_decoder(&indices, &positions, target * 3, f32::MAX, None)
        } else {
            meshopt::simplify_decoder(
                &indices,
                &positions,
                target * 3,
                f32::MAX,
                meshopt::SimplifyOptions::None,
                None,
            )
        };
        let faces: Vec<[u32; 3]> = out.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
        let (vertices, faces) = compact(&mesh.vertices, &faces);
        let cleaned = clean(&Mesh { vertices, faces }).mesh;
        let (nv, nf) = (cleaned.vertices.len(), cleaned.faces.len());
        if nf > 0 && nv <= max_vertices && nf <= max_faces {
            return Ok(cleaned);
        }
        if nf == 0 {
            break;
        }
        // Shrink the face target by the worse of the two overshoots, and at least by 2%.
        // (target <= nf <= index count / 3 from here on.)
        let ratio = (max_vertices as f64 / nv as f64).min(max_faces as f64 / nf as f64);
        let shrink = (ratio * 0.99).min(0.98);
        target = ((target.min(nf) as f64) * shrink).floor().max(1.0) as usize;
        best = Some(cleaned);
    }
    let (nv, nf) = best
        .map(|m| (m.vertices.len(), m.faces.len()))
        .unwrap_or((0, 0));
    Err(SimplifyError(format!(
        "could not simplify {} vertices / {} faces to <= {max_vertices} vertices and <= \
         {max_faces} faces (best: {nv} / {nf})",
        mesh.vertices.len(),
        mesh.faces.len()
    )))
}

/// Sum over vertices of valence squared (the work of meshoptimizer's vertex classification).
fn collapse_cost(indices: &[u32], num_vertices: usize) -> u64 {
    let mut valence = vec![0u64; num_vertices];
    for &v in indices {
        valence[v as usize] += 1;
    }
    valence.iter().map(|&k| k * k).sum()
}
