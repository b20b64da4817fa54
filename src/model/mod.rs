//! MeT (DESIGN.md section 5). PLACEHOLDER: a per-face MLP with the final API, so that the
//! commands around the model can be written before the transformer lands.

use crate::bundle::Bundle;
use candle_core::{DType, Device, Module, Result, Tensor};
use candle_nn::{linear, Linear, VarBuilder};

/// Which attention implementation computes the model.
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
    /// Padded N x N masked attention (the reference).
    #[default]
    Dense,
    /// The same function on the real structure (K + 1 keys per face, M cluster tokens).
    Compact,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Config {
    /// 12 + E
    pub in_dim: usize,
    pub num_classes: usize,
    pub d_t: usize,
    pub d_p: usize,
    pub layers: usize,
    pub heads: usize,
    pub dropout: f64,
    pub max_clusters: usize,
}

impl Config {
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
        }
    }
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
        }
    }
}

/// A batch of B bundles, all padded to the same N.
pub struct Batch {
    /// features: [B, N, 12 + E]
    pub features: Tensor,
    /// neighbors: [B, N, K] i64, -1 padded
    pub neighbors: Tensor,
    /// cluster: [B, N] i64, -1 for padding
    pub cluster: Tensor,
    /// valid: [B, N] f32, 1 for real faces
    pub valid: Tensor,
    pub num_faces: Vec<usize>,
    pub num_clusters: Vec<usize>,
}

impl Batch {
    pub fn from_bundles(bundles: &[&Bundle], device: &Device) -> Result<Self> {
        let b = bundles.len();
        let n = bundles[0].n;
        let d = bundles[0].feature_dim();
        let k = bundles.iter().map(|x| x.k).max().unwrap_or(3);
        let mut feats = Vec::with_capacity(b * n * d);
        let mut nb = Vec::with_capacity(b * n * k);
        let (mut cl, mut va) = (Vec::new(), Vec::new());
        for x in bundles {
            feats.extend_from_slice(&x.features);
            for i in 0..n {
                nb.extend_from_slice(&x.neighbors[i * x.k..(i + 1) * x.k]);
                nb.extend(std::iter::repeat_n(-1i64, k - x.k));
            }
            cl.extend_from_slice(&x.cluster);
            va.extend(x.valid.iter().map(|&v| v as f32));
        }
        Ok(Self {
            features: Tensor::from_vec(feats, (b, n, d), device)?,
            neighbors: Tensor::from_vec(nb, (b, n, k), device)?,
            cluster: Tensor::from_vec(cl, (b, n), device)?,
            valid: Tensor::from_vec(va, (b, n), device)?,
            num_faces: bundles.iter().map(|x| x.meta.num_faces).collect(),
            num_clusters: bundles.iter().map(|x| x.meta.num_clusters).collect(),
        })
    }
}

pub struct MeT {
    embed: Linear,
    head: Linear,
}

impl MeT {
    pub fn new(cfg: &Config, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            embed: linear(cfg.in_dim, cfg.d_t, vb.pp("embed"))?,
            head: linear(cfg.d_t, cfg.num_classes, vb.pp("head.1"))?,
        })
    }

    /// logits: [B, N, num_classes]
    pub fn forward(&self, batch: &Batch, attention: Attention, train: bool) -> Result<Tensor> {
        let _ = (attention, train);
        let x = self.embed.forward(&batch.features)?.relu()?;
        self.head.forward(&x)?.to_dtype(DType::F32)
    }
}
