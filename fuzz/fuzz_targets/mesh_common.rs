//! What the three mesh targets share: read, then the rest of prep's mesh stages on what was
//! read (triangulate, clean, and a simplification over the vertex limit only, the case that
//! used to abort inside meshoptimizer).

use met::mesh::{clean, simplify};
use std::path::Path;

pub fn read_and_clean(data: &[u8], ext: &str) {
    let Ok(mesh) = met::mesh::read(data, ext, Path::new("fuzz")) else {
        return;
    };
    let tri = clean::triangulate(&mesh);
    let cleaned = clean::clean(&tri.mesh).mesh;
    let (nv, nf) = (cleaned.vertices.len(), cleaned.faces.len());
    // Keep each run short: meshoptimizer on small meshes only.
    if nf > 0 && nf <= 4096 {
        let _ = simplify::simplify(&cleaned, (nv / 2).max(3), nf);
        let _ = simplify::simplify(&cleaned, nv, (nf / 2).max(1));
    }
}
