//! [`PrepSettings`]: the knobs of the per-mesh pipeline.

use crate::error::{Error, Result};
use crate::features::FeatureSettings;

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

impl PrepSettings {
    /// Reject settings no mesh could be prepared with.
    pub fn check(&self) -> Result<()> {
        if self.pad_to < self.max_faces {
            return Err(Error::invalid(format!(
                "padded size {} is smaller than max faces {}",
                self.pad_to, self.max_faces
            )));
        }
        if self.max_faces < 1 || self.max_vertices < 3 {
            return Err(Error::invalid(
                "max faces must be >= 1 and max vertices >= 3",
            ));
        }
        if !(self.lambda.is_finite() && self.lambda > 0.0) {
            return Err(Error::invalid(format!(
                "lambda must be positive, got {}",
                self.lambda
            )));
        }
        Ok(())
    }

    pub fn features(&self) -> FeatureSettings {
        FeatureSettings {
            eigenvectors: self.eigenvectors,
            lambda: self.lambda,
        }
    }
}
