//! MeT, the graph transformer of Vecchio et al. ("MeT: A Graph Transformer for Semantic
//! Segmentation of 3D Meshes", section "Network architecture"), as fixed by DESIGN.md section 5.
//!
//! ```text
//! E = ReLU(FF_t(t))            [B, N, d_t]   triangle tokens          (`embed`)
//! P = Embedding(cluster id)    [B, N, d_p]   cluster tokens           (`cluster_embed`)
//! L x MeTLayer (TC, CT, SA_t, SA_p, R)                                (`layers.{i}`, block.rs)
//! logits = FF_2(Dropout(ReLU(FF_1(E_L))))    [B, N, num_classes]      (`head.0`, `head.1`)
//! ```
//!
//! The last layer carries no cluster stream (CT, SA_p, R_p): the head reads E_L only, so
//! those weights could never be trained (block.rs).
//!
//! Two implementations of the same function, chosen per call with [`Attention`]: `Dense`, the
//! padded N x N masked reference, and `Compact` (compact.rs), which works on the real structure
//! only. Logits of padding rows are 0 on both paths.
//!
//! Gradients: a model built from a `VarMap` records the graph of every forward pass. For
//! validation or predict, build the model from plain tensors instead: [`detached`] turns a
//! `VarMap` into a `VarBuilder` over detached tensors that share the variables' storage (so it
//! follows the optimiser's in-place updates), or load a checkpoint with
//! `VarBuilder::from_mmaped_safetensors`.

pub mod alloc;
mod attention;
mod batch;
mod block;
mod compact;
mod config;
pub mod fused;
mod init;
mod layers;

pub use attention::MultiHeadAttention;
pub use batch::Batch;
pub use block::MeTLayer;
pub use config::{Attention, Config, Preset};
pub use fused::Ops;
pub use init::seeded_init;
pub use layers::{Dropout, DropoutRng, LayerNorm, Linear, NEG_INF};

use batch::{CompactIndex, DenseMasks, Structure};
use candle_core::{DType, Device, Error, Module, Result, Tensor};
use candle_nn::{Embedding, VarBuilder, VarMap};
use std::sync::Mutex;

/// The model. Build with [`MeT::new`]; weights live under the checkpoint keys of DESIGN.md.
pub struct MeT {
    cfg: Config,
    /// in_dim - skip_columns -> d_t
    embed: Linear,
    /// [max_clusters, d_p]
    cluster_embed: Embedding,
    layers: Vec<MeTLayer>,
    /// d_t -> d_t
    head0: Linear,
    /// d_t -> num_classes
    head1: Linear,
    dropout: Dropout,
    /// The stream of `forward(.., train = true)` (see [`MeT::set_dropout_seed`]).
    rng: Mutex<DropoutRng>,
}

impl MeT {
    /// Refuses a config that fails [`Config::check`].
    pub fn new(cfg: &Config, vb: VarBuilder) -> Result<Self> {
        Self::with_ops(cfg, vb, Ops::default())
    }

    /// [`MeT::new`] with the fused kernels or the composed ops ([`Ops`]; the fused kernels
    /// only run on f32 CPU tensors in any case).
    pub fn with_ops(cfg: &Config, vb: VarBuilder, ops: Ops) -> Result<Self> {
        cfg.check()
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        let dropout = Dropout::new(cfg.dropout);
        let layers = (0..cfg.layers)
            .map(|i| {
                let last = i + 1 == cfg.layers;
                MeTLayer::new(cfg, last, dropout, ops, vb.pp("layers").pp(i))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            cfg: cfg.clone(),
            embed: Linear::new(cfg.in_dim - cfg.skip_columns, cfg.d_t, vb.pp("embed"))?
                .with_ops(ops),
            cluster_embed: candle_nn::embedding(cfg.max_clusters, cfg.d_p, vb.pp("cluster_embed"))?,
            layers,
            head0: Linear::new(cfg.d_t, cfg.d_t, vb.pp("head.0"))?.with_ops(ops),
            head1: Linear::new(cfg.d_t, cfg.num_classes, vb.pp("head.1"))?.with_ops(ops),
            dropout,
            rng: Mutex::new(DropoutRng::single(0)),
        })
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Restart the masks of `forward(.., train = true)` from `seed`: one stream shared by every
    /// call, so the masks depend on the order of the calls ([`MeT::forward_with`] takes
    /// per-mesh streams instead).
    pub fn set_dropout_seed(&self, seed: u64) -> Result<()> {
        *self.lock_rng()? = DropoutRng::single(seed);
        Ok(())
    }

    fn lock_rng(&self) -> Result<std::sync::MutexGuard<'_, DropoutRng>> {
        self.rng
            .lock()
            .map_err(|_| Error::Msg("dropout RNG poisoned by a panicked thread".into()))
    }

    /// Refuse a batch the model cannot read (feature width, too many clusters).
    fn check(&self, batch: &Batch, s: &Structure) -> Result<()> {
        let d = batch.features.dim(2)?;
        if d != self.cfg.in_dim {
            return Err(Error::Msg(format!(
                "features have {d} columns but the model expects in_dim = {} (12 + eigenvectors + hks + sdf)",
                self.cfg.in_dim
            )));
        }
        let clusters = s.clusters.iter().chain(&batch.num_clusters).max().copied();
        if let Some(m) = clusters.filter(|&m| m > self.cfg.max_clusters) {
            return Err(Error::Msg(format!(
                "a mesh has {m} clusters, more than the model's max_clusters = {}",
                self.cfg.max_clusters
            )));
        }
        Ok(())
    }

    /// logits: [B, N, num_classes] (0 on padding rows). `train` enables dropout, drawn from
    /// the model's own stream (see [`MeT::set_dropout_seed`]).
    pub fn forward(&self, batch: &Batch, attention: Attention, train: bool) -> Result<Tensor> {
        if !train {
            return self.forward_with(batch, attention, None);
        }
        let rng = self.lock_rng()?;
        self.forward_with(batch, attention, Some(&rng))
    }

    /// logits: [B, N, num_classes] (0 on padding rows), with dropout drawn from `rng` (None:
    /// eval mode). With [`DropoutRng::per_mesh`] a mesh's logits do not depend on the other
    /// meshes of the batch nor on other forward passes.
    pub fn forward_with(
        &self,
        batch: &Batch,
        attention: Attention,
        rng: Option<&DropoutRng>,
    ) -> Result<Tensor> {
        let s = &batch.structure;
        self.check(batch, s)?;
        let device = batch.features.device();
        match attention {
            Attention::Dense => self.forward_dense(batch, &DenseMasks::new(s, device)?, rng),
            Attention::Compact => {
                self.forward_compact(batch, &CompactIndex::new(s, device)?, s.n, rng)
            }
        }
    }

    /// E = Dropout(ReLU(FF_t(t))), on the columns after `skip_columns`.
    /// features: [B, R, in_dim] -> [B, R, d_t]
    fn embed(&self, features: &Tensor, rng: Option<&DropoutRng>) -> Result<Tensor> {
        let skip = self.cfg.skip_columns;
        let read = if skip == 0 {
            features.clone()
        } else {
            features
                .narrow(2, skip, self.cfg.in_dim - skip)?
                .contiguous()?
        };
        let x = read.to_dtype(DType::F32)?;
        self.dropout.forward(&self.embed.forward_relu(&x)?, rng)
    }

    /// x: [B, R, d_t] -> [B, R, num_classes]
    fn head(&self, x: &Tensor, rng: Option<&DropoutRng>) -> Result<Tensor> {
        let h = self.dropout.forward(&self.head0.forward_relu(x)?, rng)?;
        self.head1.forward(&h)
    }

    fn forward_dense(
        &self,
        batch: &Batch,
        masks: &DenseMasks,
        rng: Option<&DropoutRng>,
    ) -> Result<Tensor> {
        let mut e = self.embed(&batch.features, rng)?;
        let mut p = self.cluster_embed.forward(&masks.cluster_ids)?;
        for layer in &self.layers {
            let (e_next, p_next) = layer.forward_dense(&e, &p, masks, rng)?;
            e = e_next;
            // P' is None after the last layer, whose cluster stream does not exist.
            if let Some(p_next) = p_next {
                p = p_next;
            }
        }
        let valid = batch.valid.to_dtype(DType::F32)?.unsqueeze(2)?;
        self.head(&e, rng)?.broadcast_mul(&valid)
    }

    fn forward_compact(
        &self,
        batch: &Batch,
        idx: &CompactIndex,
        n: usize,
        rng: Option<&DropoutRng>,
    ) -> Result<Tensor> {
        let f = idx.faces;
        let mut e = self.embed(&batch.features.narrow(1, 0, f)?, rng)?;
        let mut p = self.cluster_embed.forward(&idx.cluster_ids)?;
        for layer in &self.layers {
            let (e_next, p_next) = layer.forward_compact(&e, &p, idx, rng)?;
            e = e_next;
            // P' is None after the last layer, whose cluster stream does not exist.
            if let Some(p_next) = p_next {
                p = p_next;
            }
        }
        let logits = self.head(&e, rng)?.broadcast_mul(&idx.face_valid)?; // [B, F, C]
        if f == n {
            return Ok(logits);
        }
        let (b, _, c) = logits.dims3()?;
        let pad = Tensor::zeros((b, n - f, c), DType::F32, logits.device())?;
        Tensor::cat(&[&logits, &pad], 1)
    }

    /// The attention output of layer 0's SA_t, MHA(LN(E1), mask A + I): [B, N, d_t] (rows of
    /// padding faces are 0 on the compact path). For tests and inspection of the masks: it
    /// depends only on the features of a face and of its neighbours.
    pub fn first_sa_t(&self, batch: &Batch, attention: Attention) -> Result<Tensor> {
        let s = &batch.structure;
        self.check(batch, s)?;
        let Some(layer) = self.layers.first() else {
            return Err(Error::Msg("the model has no layers".into()));
        };
        let device = batch.features.device();
        match attention {
            Attention::Dense => {
                let masks = DenseMasks::new(s, device)?;
                let e = self.embed(&batch.features, None)?;
                let p = self.cluster_embed.forward(&masks.cluster_ids)?;
                layer.first_sa_t_dense(&e, &p, &masks)
            }
            Attention::Compact => {
                let idx = CompactIndex::new(s, device)?;
                let e = self.embed(&batch.features.narrow(1, 0, idx.faces)?, None)?;
                let p = self.cluster_embed.forward(&idx.cluster_ids)?;
                let y = layer.first_sa_t_compact(&e, &p, &idx)?;
                let (b, f, d) = y.dims3()?;
                let y = y.broadcast_mul(&idx.face_valid)?;
                if f == s.n {
                    return Ok(y);
                }
                let pad = Tensor::zeros((b, s.n - f, d), DType::F32, device)?;
                Tensor::cat(&[&y, &pad], 1)
            }
        }
    }
}

/// A `VarBuilder` over detached copies of a `VarMap`'s variables (same storage, no graph): a
/// model built from it runs validation and predict without recording gradients, and sees every
/// optimiser step, since `Var::set` writes in place.
pub fn detached(varmap: &VarMap, device: &Device) -> VarBuilder<'static> {
    let data = varmap.data().lock().map(|d| {
        d.iter()
            .map(|(k, v)| (k.clone(), v.as_tensor().detach()))
            .collect()
    });
    VarBuilder::from_tensors(data.unwrap_or_default(), DType::F32, device)
}
