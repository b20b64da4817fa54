//! Model configuration and the choice of attention implementation (DESIGN.md section 5,
//! "Presets" and "Compact attention").

/// Which attention implementation computes the model. Both compute the same function from the
/// same checkpoint (see `compact.rs` for where they differ while training with dropout).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Attention {
    /// Padded N x N masked attention (the reference; O(N^2) time and memory).
    Dense,
    /// The same function on the real structure (K + 1 keys per face, M cluster tokens); the
    /// default, tested equal to `Dense` (tests/model_compact.rs).
    #[default]
    Compact,
}

/// Model size presets of DESIGN.md section 5 (`met train --preset`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Preset {
    /// d_t 128, d_p 256, 4 layers, 4 heads.
    #[default]
    Small,
    /// The paper's widths: d_t 512, d_p 1024, 4 layers, 8 heads.
    Paper,
}

impl Preset {
    pub fn config(self, in_dim: usize, num_classes: usize) -> Config {
        match self {
            Preset::Small => Config::small(in_dim, num_classes),
            Preset::Paper => Config::paper(in_dim, num_classes),
        }
    }
}

/// Model hyper-parameters, stored in a model directory's `config.json`.
///
/// Feed-forward widths (our choice, the paper leaves them open): every FF of the equations is one
/// Linear layer to the width of the stream it feeds (`embed`: in_dim -> d_t, `tc.ff`: d_p -> d_t,
/// `r_t.ff`: d_t -> d_t, `r_p.ff`: d_p -> d_p); the head is `head.0`: d_t -> d_t, ReLU, dropout,
/// `head.1`: d_t -> num_classes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Config {
    /// Width of a feature row, 12 + E.
    pub in_dim: usize,
    pub num_classes: usize,
    /// Width of the triangle (face) stream.
    pub d_t: usize,
    /// Width of the cluster stream.
    pub d_p: usize,
    pub layers: usize,
    /// Attention heads of every MHA (d_t and d_p must both be multiples).
    pub heads: usize,
    /// Dropout after every FF and every attention output while training.
    pub dropout: f64,
    /// Rows of the cluster embedding: the most clusters a mesh may have.
    pub max_clusters: usize,
    /// Leading feature columns the model does not read (`embed` takes in_dim - skip_columns).
    /// 12 leaves out the vertex coordinates and the normal: such a model sees the eigenvectors
    /// and heat kernel signatures only, which do not move when a body turns or bends. 0 where
    /// config.json has no such field (models from before it).
    #[serde(default)]
    pub skip_columns: usize,
}

impl Config {
    /// d_t 128, d_p 256, 4 layers, 4 heads.
    pub fn small(in_dim: usize, num_classes: usize) -> Self {
        Self {
            in_dim,
            num_classes,
            d_t: 128,
            d_p: 256,
            layers: 4,
            heads: 4,
            dropout: 0.1,
            max_clusters: 256,
            skip_columns: 0,
        }
    }

    /// The paper's widths: d_t 512, d_p 1024; 4 layers, 8 heads.
    pub fn paper(in_dim: usize, num_classes: usize) -> Self {
        Self {
            in_dim,
            num_classes,
            d_t: 512,
            d_p: 1024,
            layers: 4,
            heads: 8,
            dropout: 0.1,
            max_clusters: 256,
            skip_columns: 0,
        }
    }

    /// Refuse a config the layers cannot be built with, or one beyond the limits of
    /// [`crate::limits`] (which keep a typo such as `d_t: 1000000000` from allocating).
    pub fn check(&self) -> crate::Result<()> {
        use crate::limits::*;
        let bad = |m: String| Err(crate::Error::invalid(format!("model config: {m}")));
        let ranges = [
            (
                "in_dim",
                self.in_dim,
                crate::features::feature_width(MAX_EIGENVECTORS, MAX_HKS, MAX_SDF),
            ),
            ("num_classes", self.num_classes, MAX_CLASSES),
            ("d_t", self.d_t, MAX_WIDTH),
            ("d_p", self.d_p, MAX_WIDTH),
            ("layers", self.layers, MAX_LAYERS),
            ("heads", self.heads, MAX_HEADS),
            ("max_clusters", self.max_clusters, MAX_CLUSTERS),
        ];
        for (name, v, max) in ranges {
            if !(1..=max).contains(&v) {
                return bad(format!("{name} is {v}; it must lie in 1..={max}"));
            }
        }
        if !self.d_t.is_multiple_of(self.heads) || !self.d_p.is_multiple_of(self.heads) {
            return bad(format!(
                "d_t {} and d_p {} must be multiples of heads {}",
                self.d_t, self.d_p, self.heads
            ));
        }
        if self.skip_columns >= self.in_dim {
            return bad(format!(
                "skip_columns {} leaves none of the {} feature columns",
                self.skip_columns, self.in_dim
            ));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return bad(format!("dropout {} must lie in [0, 1)", self.dropout));
        }
        let p = self.parameter_bound();
        if p > MAX_PARAMETERS {
            return bad(format!(
                "about {p} parameters; at most {MAX_PARAMETERS} are accepted"
            ));
        }
        Ok(())
    }

    /// An upper bound of the parameter count (every attention as 4 square projections of the
    /// wider stream, every FF as a square layer of it), to refuse huge configs before building.
    pub fn parameter_bound(&self) -> u64 {
        let (t, p) = (self.d_t as u64, self.d_p as u64);
        let w = t.max(p);
        let per_layer = 3 * 4 * w * w + 3 * w * w;
        (self.in_dim - self.skip_columns.min(self.in_dim)) as u64 * t
            + self.max_clusters as u64 * p
            + self.layers as u64 * per_layer
            + t * t
            + t * self.num_classes as u64
    }
}
