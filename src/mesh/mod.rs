//! Triangle meshes: loading (OBJ, PLY, OFF, STL, glTF/GLB), cleaning, simplification, and carrying face data
//! between a mesh and its simplified version.
//!
//! The path of a mesh through prep: [`load`] gives an [`InputMesh`] (polygons in file order),
//! [`clean::triangulate`] fans its polygons into triangles, [`clean::clean`] merges duplicate
//! vertices and drops degenerate and duplicate faces, [`simplify::simplify`] brings a large mesh
//! under the face and vertex limits, and [`transfer`] carries labels and face ids across.

pub mod clean;
pub mod gltf;
pub mod obj;
pub mod off;
pub mod ply;
pub mod simplify;
pub mod stl;
pub mod subdivide;
pub mod transfer;

pub(crate) use crate::error::one_line;
use crate::error::{Error, Result};
use crate::limits::{MAX_MESH_ELEMENTS, MAX_MESH_FILE_BYTES, MAX_POLYGON_CORNERS};
use std::io::{BufRead, Read};
use std::path::Path;

/// A triangle mesh. Faces index `vertices`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f64; 3]>,
    pub faces: Vec<[u32; 3]>,
}

/// A mesh exactly as read from its file: polygons in file order (before triangulation and
/// cleaning). Labels, predictions and output colours refer to these faces.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct InputMesh {
    pub vertices: Vec<[f64; 3]>,
    pub faces: Vec<Vec<u32>>,
}

/// Mesh file extensions `load` understands (lower case).
pub const EXTENSIONS: [&str; 6] = ["obj", "ply", "off", "stl", "gltf", "glb"];

/// Whether `path` has one of the mesh [`EXTENSIONS`] (any case).
pub fn is_mesh_file(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// Read an OBJ, PLY (ascii or binary), OFF, STL (ascii or binary) or glTF (`.gltf`, `.glb`)
/// file, chosen by extension, and [`check`] it. The file is noted as an input of the run
/// ([`crate::atomic::note_input`]), so no output of the same command can overwrite it. Files
/// over [`MAX_MESH_FILE_BYTES`] are refused unread.
pub fn load(path: &Path) -> Result<InputMesh> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    if !EXTENSIONS.contains(&ext.as_str()) {
        return Err(Error::input(
            path,
            "unknown mesh format (expected .obj, .ply, .off, .stl, .gltf or .glb)",
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::input(path, "is a directory, not a mesh file"));
    }
    if meta.len() > MAX_MESH_FILE_BYTES {
        return Err(Error::input(
            path,
            format!(
                "{} bytes; the largest mesh file accepted is {}",
                meta.len(),
                crate::atomic::bytes_text(MAX_MESH_FILE_BYTES)
            ),
        ));
    }
    crate::atomic::note_input(path);
    let mesh = match ext.as_str() {
        "stl" => stl::load(path)?,
        // glTF may name buffers in other files beside it: read by path.
        "gltf" | "glb" => gltf::load(path)?,
        _ => {
            // A stream (FIFO, /dev/zero) has no length: stop reading it at the limit.
            let reader = std::io::BufReader::new(file.take(MAX_MESH_FILE_BYTES));
            return read(reader, &ext, path);
        }
    };
    check(&mesh, path)?;
    Ok(mesh)
}

/// Parse mesh data in the format of extension `ext` ("obj", "ply", "off": the formats read
/// from a stream) and [`check`] it; `path` names the mesh in errors.
pub fn read(reader: impl BufRead, ext: &str, path: &Path) -> Result<InputMesh> {
    let mesh = match ext {
        "obj" => obj::read(reader, path)?,
        "ply" => ply::read(reader, path)?,
        "off" => off::read(reader, path)?,
        _ => {
            return Err(Error::input(
                path,
                format!("unknown mesh format `{ext}` (expected obj, ply or off)"),
            ))
        }
    };
    check(&mesh, path)?;
    Ok(mesh)
}

/// Refuse a declared vertex or face count over [`MAX_MESH_ELEMENTS`] before reading any.
pub(crate) fn check_count(count: usize, what: &str, path: &Path) -> Result<()> {
    if count > MAX_MESH_ELEMENTS {
        return Err(Error::input(
            path,
            format!("{count} {what}; at most {MAX_MESH_ELEMENTS} are accepted"),
        ));
    }
    Ok(())
}

/// The checks every loader's output must pass: at least one face, at most
/// [`MAX_MESH_ELEMENTS`] vertices and faces, 3 to [`MAX_POLYGON_CORNERS`] in-range vertex ids
/// per face, coordinates within f32 range (the model computes in f32). The message names the
/// first problem found.
pub fn check(mesh: &InputMesh, path: &Path) -> Result<()> {
    let bad = |msg: String| Err(Error::input(path, msg));
    if mesh.faces.is_empty() {
        return bad("mesh has no faces".into());
    }
    check_count(mesh.vertices.len(), "vertices", path)?;
    check_count(mesh.faces.len(), "faces", path)?;
    let in_range = |x: f64| x.abs() <= f32::MAX as f64;
    if let Some(i) = mesh
        .vertices
        .iter()
        .position(|v| !v.iter().all(|&x| in_range(x)))
    {
        return bad(format!(
            "vertex {i} has a coordinate that is NaN, infinite or beyond +-3.4e38 (f32 range)"
        ));
    }
    let nv = mesh.vertices.len();
    for (i, f) in mesh.faces.iter().enumerate() {
        if f.len() < 3 {
            return bad(format!(
                "face {i} has {} vertices (at least 3 needed)",
                f.len()
            ));
        }
        if f.len() > MAX_POLYGON_CORNERS {
            return bad(format!(
                "face {i} has {} vertices; at most {MAX_POLYGON_CORNERS} are accepted",
                f.len()
            ));
        }
        if let Some(&v) = f.iter().find(|&&v| v as usize >= nv) {
            return bad(format!(
                "face {i} refers to vertex {v}, but the mesh has {nv} vertices"
            ));
        }
    }
    Ok(())
}

/// Triangle area.
pub fn triangle_area(a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> f64 {
    0.5 * norm(&cross(&sub(b, a), &sub(c, a)))
}

/// Mean of the three corners.
pub fn centroid(a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> [f64; 3] {
    [
        (a[0] + b[0] + c[0]) / 3.0,
        (a[1] + b[1] + c[1]) / 3.0,
        (a[2] + b[2] + c[2]) / 3.0,
    ]
}

impl Mesh {
    /// Corner positions of face `f`.
    pub fn corners(&self, f: usize) -> [&[f64; 3]; 3] {
        let t = self.faces[f];
        [
            &self.vertices[t[0] as usize],
            &self.vertices[t[1] as usize],
            &self.vertices[t[2] as usize],
        ]
    }

    /// areas: [F]
    pub fn face_areas(&self) -> Vec<f64> {
        (0..self.faces.len())
            .map(|f| {
                let [a, b, c] = self.corners(f);
                triangle_area(a, b, c)
            })
            .collect()
    }

    /// centroids: [F]
    pub fn face_centroids(&self) -> Vec<[f64; 3]> {
        (0..self.faces.len())
            .map(|f| {
                let [a, b, c] = self.corners(f);
                centroid(a, b, c)
            })
            .collect()
    }
}

pub(crate) fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn norm(a: &[f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
