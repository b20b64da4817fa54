//! Wavefront OBJ via `tobj`. Only positions and faces are read; texture coordinates, normals
//! and materials are ignored (the `mtllib` files are never opened).

use super::InputMesh;
use crate::error::{Error, Result};
use std::io::BufRead;
use std::path::Path;

/// Read every object/group of an OBJ as one mesh, polygons in file order.
///
/// `tobj` numbers vertices per object in order of first use, so vertex ids can differ from the
/// file's `v` order; geometry, face order and face corners (hence MeshCNN's edge order) are
/// exactly the file's. Vertices shared by two objects come out duplicated; cleaning merges them.
/// `path` names the file in errors.
pub fn read(mut reader: impl BufRead, path: &Path) -> Result<InputMesh> {
    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        // Points and lines are kept so that a face with < 3 vertices is reported, not hidden.
        ignore_points: false,
        ignore_lines: false,
    };
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| Error::input(path, format!("malformed OBJ: {}", explain(e))))?;
    let mut mesh = InputMesh::default();
    for model in &models {
        let m = &model.mesh;
        let base = mesh.vertices.len() as u32;
        mesh.vertices.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]),
        );
        let mut next = 0usize;
        let mut take = |n: usize, mesh: &mut InputMesh| -> Result<()> {
            let idx = m
                .indices
                .get(next..next + n)
                .ok_or_else(|| Error::input(path, "malformed OBJ: face list is inconsistent"))?;
            mesh.faces.push(idx.iter().map(|&i| base + i).collect());
            next += n;
            Ok(())
        };
        if m.face_arities.is_empty() {
            for _ in 0..m.indices.len() / 3 {
                take(3, &mut mesh)?;
            }
        } else {
            for &n in &m.face_arities {
                take(n as usize, &mut mesh)?;
            }
        }
    }
    if mesh.faces.is_empty() {
        // tobj keeps vertices only with the faces of their object, so say nothing about them.
        return Err(Error::input(path, "OBJ has no faces (`f` lines)"));
    }
    Ok(mesh)
}

/// tobj's error in terms of the OBJ lines a user can look for.
fn explain(e: tobj::LoadError) -> String {
    use tobj::LoadError as E;
    match e {
        E::PositionParseError | E::ColorParseError => {
            "a `v` line does not hold 3 numbers (or 6 with a colour)".into()
        }
        E::FaceParseError | E::InvalidPolygon => {
            "an `f` line has a malformed vertex reference".into()
        }
        E::FaceVertexOutOfBounds => "an `f` line refers to a vertex that does not exist".into(),
        E::ReadError => "cannot read the file (not text, or unreadable)".into(),
        e => e.to_string(),
    }
}
