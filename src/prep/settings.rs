//! [`PrepSettings`]: the knobs of the per-mesh pipeline.

use crate::error::{Error, Result};
use crate::features::standardise::Standardise;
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
    /// H heat-kernel-signature columns after the eigenvectors (0: none; older settings lack it).
    #[serde(default)]
    pub hks: usize,
    /// Eigenpairs the signature sums over (0: the E eigenvectors; older settings lack it).
    #[serde(default)]
    pub hks_basis: usize,
    /// S shape-diameter columns after the signature's (0 or 1; older settings lack it).
    #[serde(default)]
    pub sdf: usize,
    /// How coordinates are centred and scaled (older settings lack it: the bounding box).
    #[serde(default, skip_serializing_if = "Standardise::is_bbox")]
    pub standardise: Standardise,
}

impl Default for PrepSettings {
    fn default() -> Self {
        Self {
            max_vertices: 1200,
            max_faces: 2412,
            pad_to: 2412,
            eigenvectors: 16,
            lambda: 8.0,
            hks: 0,
            hks_basis: 0,
            sdf: 0,
            standardise: Standardise::Bbox,
        }
    }
}

impl PrepSettings {
    /// Reject settings no mesh could be prepared with, and sizes beyond [`crate::limits`].
    pub fn check(&self) -> Result<()> {
        self.check_limits()?;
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

    /// Refuse sizes beyond [`crate::limits`], each named by its `met prep` flag (a model's
    /// config.json holds the same settings: they are checked before anything is allocated).
    pub fn check_limits(&self) -> Result<()> {
        use crate::limits::{MAX_EIGENVECTORS, MAX_FACES, MAX_HKS, MAX_SDF, MAX_VERTICES};
        let over = |flag: &str, v: usize, max: usize| {
            Err(Error::invalid(format!(
                "{flag} {v} is over the limit of {max}"
            )))
        };
        if self.max_faces > MAX_FACES {
            return over("--max-faces", self.max_faces, MAX_FACES);
        }
        if self.pad_to > MAX_FACES {
            return over("padded size (pad_to)", self.pad_to, MAX_FACES);
        }
        if self.max_vertices > MAX_VERTICES {
            return over("--max-vertices", self.max_vertices, MAX_VERTICES);
        }
        if self.eigenvectors > MAX_EIGENVECTORS {
            return over("--eigenvectors", self.eigenvectors, MAX_EIGENVECTORS);
        }
        if self.hks > MAX_HKS {
            return over("--hks", self.hks, MAX_HKS);
        }
        if self.hks_basis > MAX_EIGENVECTORS {
            return over("--hks-basis", self.hks_basis, MAX_EIGENVECTORS);
        }
        if self.sdf > MAX_SDF {
            return over("sdf (shape-diameter columns)", self.sdf, MAX_SDF);
        }
        if self.hks > 0 && self.eigenvectors == 0 && self.hks_basis == 0 {
            return Err(Error::invalid(
                "--hks needs eigenvectors to sum over (--eigenvectors 0 given)",
            ));
        }
        Ok(())
    }

    /// The feature columns after the first 12, in their order: E eigenvectors, H signature
    /// entries, S shape diameters.
    pub fn columns(&self) -> [usize; 3] {
        [self.eigenvectors, self.hks, self.sdf]
    }

    /// The eigenpairs the signature sums over (`hks_basis`, or E where it is 0).
    pub fn signature_basis(&self) -> usize {
        self.features().signature_basis()
    }

    pub fn features(&self) -> FeatureSettings {
        FeatureSettings {
            eigenvectors: self.eigenvectors,
            lambda: self.lambda,
            hks: self.hks,
            hks_basis: self.hks_basis,
            sdf: self.sdf,
            standardise: self.standardise,
        }
    }
}
