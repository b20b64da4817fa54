//! Triangle meshes: loading (OBJ, PLY, OFF), cleaning, simplification.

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
