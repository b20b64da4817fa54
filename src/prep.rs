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
