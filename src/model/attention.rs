//! Multi-head attention with an additive mask (DESIGN.md section 5: CT, SA_t, SA_p), in the dense
//! form of the reference path. The compact path (`compact.rs`) reuses the same projections.
//!
//! Softmax is layers.rs's (fused on the CPU, else candle_nn's composed one, because
//! `softmax_last_dim` has no backward pass).

use super::fused::Ops;
use super::layers::{softmax, split_heads, Linear};
use candle_core::{Module, Result, Tensor};
use candle_nn::VarBuilder;

/// MHA with projections `q` [d, q_in], `k` and `v` [d, kv_in], `o` [d, d] (paths `{path}.q`, ...).
///
/// In CT the queries are LN(P) of width d_p and the keys/values are E of width d_t, so there
/// `k` and `v` map d_t -> d_p and the attention runs at width d_p.
#[derive(Debug, Clone)]
pub struct MultiHeadAttention {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    heads: usize,
    head_dim: usize,
    ops: Ops,
}

impl MultiHeadAttention {
    pub fn new(q_in: usize, kv_in: usize, d: usize, heads: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            q: Linear::new(q_in, d, vb.pp("q"))?,
            k: Linear::new(kv_in, d, vb.pp("k"))?,
            v: Linear::new(kv_in, d, vb.pp("v"))?,
            o: Linear::new(d, d, vb.pp("o"))?,
            heads,
            head_dim: d / heads,
            ops: Ops::default(),
        })
    }

    /// The same attention with the projections and the softmax on `ops`.
    pub fn with_ops(self, ops: Ops) -> Self {
        Self {
            q: self.q.with_ops(ops),
            k: self.k.with_ops(ops),
            v: self.v.with_ops(ops),
            o: self.o.with_ops(ops),
            ops,
            ..self
        }
    }

    pub fn heads(&self) -> usize {
        self.heads
    }

    pub(crate) fn ops(&self) -> Ops {
        self.ops
    }

    /// Queries already scaled by 1/sqrt(head_dim): [.., q_in] -> [.., d]
    pub fn queries(&self, x: &Tensor) -> Result<Tensor> {
        self.q.forward(x)? * (1.0 / (self.head_dim as f64).sqrt())
    }

    /// [.., kv_in] -> [.., d]
    pub fn keys(&self, x: &Tensor) -> Result<Tensor> {
        self.k.forward(x)
    }

    /// [.., kv_in] -> [.., d]
    pub fn values(&self, x: &Tensor) -> Result<Tensor> {
        self.v.forward(x)
    }

    /// The key projection (CT's compact form folds it into the queries).
    pub fn key_proj(&self) -> &Linear {
        &self.k
    }

    /// The value projection (CT's compact form applies it after the weighted sum).
    pub fn value_proj(&self) -> &Linear {
        &self.v
    }

    /// Output projection: [.., d] -> [.., d]
    pub fn output(&self, x: &Tensor) -> Result<Tensor> {
        self.o.forward(x)
    }

    /// Dense masked attention.
    /// xq: [B, Nq, q_in], xkv: [B, Nk, kv_in], bias: additive, broadcastable to [B, H, Nq, Nk]
    /// (0 = attend, `NEG_INF` = masked; every row must allow at least one key) -> [B, Nq, d]
    pub fn dense(&self, xq: &Tensor, xkv: &Tensor, bias: &Tensor) -> Result<Tensor> {
        let (b, nq, _) = xq.dims3()?;
        // [B, N, d] -> [B, H, N, dh]
        let heads = |x: Tensor| split_heads(&x, self.heads)?.transpose(1, 2)?.contiguous();
        let q = heads(self.queries(xq)?)?;
        let k = heads(self.keys(xkv)?)?;
        let v = heads(self.values(xkv)?)?;
        let scores = q.matmul(&k.t()?)?.broadcast_add(bias)?; // [B, H, Nq, Nk]
        let p = softmax(&scores, self.ops)?;
        let y = p.matmul(&v)?.transpose(1, 2)?.reshape((b, nq, ()))?; // [B, Nq, d]
        self.output(&y)
    }
}
