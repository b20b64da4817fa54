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

use crate::error::{Error, Result};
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
/// file, chosen by extension, and check it: at least
/// one face, every face with >= 3 vertices and in-range indices, finite coordinates.
pub fn load(path: &Path) -> Result<InputMesh> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let mesh = match ext.as_str() {
        "obj" => obj::load(path)?,
        "ply" => ply::load(path)?,
        "off" => off::load(path)?,
        "stl" => stl::load(path)?,
        "gltf" | "glb" => gltf::load(path)?,
        _ => {
            return Err(Error::input(
                path,
                "unknown mesh format (expected .obj, .ply, .off, .stl, .gltf or .glb)",
            ))
        }
    };
    check(&mesh).map_err(|msg| Error::input(path, msg))?;
    Ok(mesh)
}

/// The checks every loader's output must pass; the message names the first problem found.
pub fn check(mesh: &InputMesh) -> std::result::Result<(), String> {
    if mesh.faces.is_empty() {
        return Err("mesh has no faces".into());
    }
    if let Some(i) = mesh
        .vertices
        .iter()
        .position(|v| v.iter().any(|x| !x.is_finite()))
    {
        return Err(format!("vertex {i} has a NaN or infinite coordinate"));
    }
    let nv = mesh.vertices.len();
    for (i, f) in mesh.faces.iter().enumerate() {
        if f.len() < 3 {
            return Err(format!(
                "face {i} has {} vertices (at least 3 needed)",
                f.len()
            ));
        }
        if let Some(&v) = f.iter().find(|&&v| v as usize >= nv) {
            return Err(format!(
                "face {i} refers to vertex {v}, but the mesh has {nv} vertices"
            ));
        }
    }
    Ok(())
}

/// A parser's message on one line (some put the offending line on a line of its own).
pub(crate) fn one_line(msg: impl std::fmt::Display) -> String {
    msg.to_string()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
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
