//! Triangle meshes: loading (OBJ, PLY, OFF), cleaning, simplification.

/// A triangle mesh. Faces index `vertices`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f64; 3]>,
    pub faces: Vec<[u32; 3]>,
}
