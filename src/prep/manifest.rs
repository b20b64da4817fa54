//! `<out>/manifest.json`, the index of a prepared data set: written by `met prep`, read (here,
//! and only here) by `met prep` itself to reuse bundles and by [`crate::data::PreparedData`].

use super::PrepSettings;
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::Path;

pub const MANIFEST_FILE: &str = "manifest.json";
pub const MANIFEST_FORMAT: &str = "met-manifest";
pub const MANIFEST_VERSION: u32 = 1;

/// A mesh that failed to prepare, with the reason.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Failure {
    pub source: String,
    pub reason: String,
}

/// The manifest of one prepared data set.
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

impl Manifest {
    /// Read and check a manifest file; errors name the file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => Error::input(
                path,
                "not found: not a prepared data folder (make it with `met prep`)",
            ),
            _ => Error::io(path, e),
        })?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| Error::input(path, format!("not a valid met manifest: {e}")))?;
        if m.format != MANIFEST_FORMAT {
            return Err(Error::input(
                path,
                format!("format is not `{MANIFEST_FORMAT}`"),
            ));
        }
        Ok(m)
    }
}
