//! `met prep`: labelled meshes in, bundles and a manifest out.

use std::collections::BTreeMap;

/// Settings of the whole prep pipeline; stored in `manifest.json` and in a model's
/// `config.json`, so that `met predict` prepares a new mesh exactly as training data was.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PrepSettings {
    /// Simplify meshes with more vertices than this.
    pub max_vertices: usize,
    /// Simplify meshes with more faces than this.
    pub max_faces: usize,
    /// N, the padded size of every bundle (>= max_faces).
    pub pad_to: usize,
    pub eigenvectors: usize,
    pub lambda: f64,
}

impl Default for PrepSettings {
    fn default() -> Self {
        Self {
            max_vertices: 1200,
            max_faces: 2412,
            pad_to: 2412,
            eigenvectors: 16,
            lambda: 8.0,
        }
    }
}

/// One mesh run through the whole pipeline, with the map back to its input faces.
#[derive(Debug, Clone)]
pub struct PreparedMesh {
    /// Labels are -1 when the mesh came without labels.
    pub bundle: crate::bundle::Bundle,
    /// input_to_face: [input faces]  the bundle face that carries each input face's label
    /// (after cleaning and simplification; every input face gets one, degenerate ones too).
    pub input_to_face: Vec<u32>,
    /// The mesh as read from the file.
    pub input: crate::mesh::InputMesh,
}

/// Prepare one unlabelled mesh file (OBJ, PLY or OFF) as `met predict` needs it.
pub fn prepare_file(
    path: &std::path::Path,
    settings: &PrepSettings,
) -> crate::Result<PreparedMesh> {
    let _ = (path, settings);
    Err(crate::Error::invalid(
        "prep::prepare_file is not implemented yet",
    ))
}

/// A mesh that failed to prepare, with the reason.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Failure {
    pub source: String,
    pub reason: String,
}

/// `<out>/manifest.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// Always "met-manifest".
    pub format: String,
    pub version: u32,
    /// Data set layout detected ("meshcnn", "coseg", "generic").
    pub layout: String,
    /// Absolute path of the data set root that was prepared (for `.seseg` lookups in eval).
    pub root: String,
    /// Class names, index = 0-based label.
    pub classes: Vec<String>,
    pub settings: PrepSettings,
    /// split name -> bundle paths relative to the output folder, sorted.
    pub splits: BTreeMap<String, Vec<String>>,
    pub failed: Vec<Failure>,
}

/// Arguments of `met prep`.
#[derive(Debug, Clone, clap::Args)]
pub struct PrepArgs {}

/// Run `met prep`.
pub fn run(args: &PrepArgs) -> crate::Result<()> {
    let _ = args;
    Err(crate::Error::invalid("met prep is not implemented yet"))
}
