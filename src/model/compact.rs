//! Compact attention (DESIGN.md section 5, "Compact attention"): the same function as the dense
//! masked attention, computed on the real structure only.
//!
//! * SA_t: each face attends to its own K + 1 keys (self + neighbours, gathered; missing
//!   neighbours masked): O(F K d) instead of O(N^2 d).
//! * The cluster stream runs on M cluster tokens instead of N face tokens. In eval mode every
//!   face token of a cluster is equal (same embedding row at the input, and CT, SA_p and R keep
//!   them equal), so:
//!   - CT is one query per cluster over the faces of that cluster (gathered into [M, S] slots,
//!     S = largest cluster of the batch, empty slots masked);
//!   - SA_p is attention over the M cluster tokens with log(cluster size) added to each key's
//!     logit (a cluster of s equal keys carries weight s * exp(q.k) = exp(q.k + log s));
//!   - Cbar P (cluster mean) is a gather of each face's cluster token, and TC's FF runs on the
//!     M tokens before the gather.
//! * Padding faces cost nothing beyond the padding to the batch's largest real face count F.
//!
//! Training with dropout is where the paths differ (both are valid dropout regularisers, not
//! the same random function): on the dense path dropout masks each of the N face copies of the
//! cluster stream independently (so they drift apart within a cluster and Cbar averages them);
//! here one mask per cluster token is shared by all its faces, and TC's dropout is drawn per
//! cluster token before the gather. With dropout off (or in eval) the two paths agree to
//! float rounding, gradients included (tests/model_compact.rs).

use super::attention::MultiHeadAttention;
use super::batch::CompactIndex;
use super::layers::split_heads;
use candle_core::{Result, Tensor, D};

/// Attention of R queries over L gathered keys each.
/// q: [R, H, dh] (scaled), k, v: [S, H * dh] source tokens, index: [R * L] u32 into S,
/// bias: [R, L, 1] (0 or NEG_INF) -> [R, H * dh]
pub fn gathered_attention(
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
    index: &Tensor,
    bias: &Tensor,
) -> Result<Tensor> {
    let (r, h, dh) = q.dims3()?;
    let l = bias.dim(1)?;
    let kg = k.index_select(index, 0)?.reshape((r, l, h, dh))?;
    let vg = v.index_select(index, 0)?.reshape((r, l, h, dh))?;
    let scores = kg.broadcast_mul(&q.unsqueeze(1)?)?.sum(D::Minus1)?; // [R, L, H]
    let p = candle_nn::ops::softmax(&scores.broadcast_add(bias)?, 1)?;
    let y = vg.broadcast_mul(&p.unsqueeze(D::Minus1)?)?.sum(1)?; // [R, H, dh]
    y.reshape((r, h * dh))
}

/// SA_t on the neighbour structure. x: [B, F, d_t] (normalised) -> [B, F, d_t]
pub(crate) fn face_attention(
    mha: &MultiHeadAttention,
    x: &Tensor,
    idx: &CompactIndex,
) -> Result<Tensor> {
    let (b, f, d) = x.dims3()?;
    let x = x.reshape((b * f, d))?;
    let q = split_heads(&mha.queries(&x)?, mha.heads())?;
    let y = gathered_attention(
        &q,
        &mha.keys(&x)?,
        &mha.values(&x)?,
        &idx.sa_t_index,
        &idx.sa_t_bias,
    )?;
    mha.output(&y)?.reshape((b, f, ()))
}

/// CT per cluster: each cluster token attends to the faces of its cluster.
/// p: [B, M, d_p] (normalised), e: [B, F, d_t] -> [B, M, d_p]
pub(crate) fn cluster_attention(
    mha: &MultiHeadAttention,
    p: &Tensor,
    e: &Tensor,
    idx: &CompactIndex,
) -> Result<Tensor> {
    let (b, m, d) = p.dims3()?;
    let (_, f, dt) = e.dims3()?;
    let q = split_heads(&mha.queries(&p.reshape((b * m, d))?)?, mha.heads())?;
    let e = e.reshape((b * f, dt))?;
    let y = gathered_attention(
        &q,
        &mha.keys(&e)?,
        &mha.values(&e)?,
        &idx.ct_index,
        &idx.ct_bias,
    )?;
    mha.output(&y)?.reshape((b, m, ()))
}

/// Cbar P as a gather: the cluster token of every face. x: [B, M, d] -> [B, F, d]
pub(crate) fn gather_to_faces(x: &Tensor, idx: &CompactIndex) -> Result<Tensor> {
    let (b, m, d) = x.dims3()?;
    x.reshape((b * m, d))?
        .index_select(&idx.face_cluster, 0)?
        .reshape((b, idx.faces, d))
}
