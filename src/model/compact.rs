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
//! * On f32 CPU tensors, SA_t's and CT's gathers, scores, softmax and weighted sums run as one
//!   fused kernel (fused.rs `gathered_attention`); the composed ops below are the reference.
//!
//! Training with dropout is where the paths differ (both are valid dropout regularisers, not
//! the same random function): on the dense path dropout masks each of the N face copies of the
//! cluster stream independently (so they drift apart within a cluster and Cbar averages them);
//! here one mask per cluster token is shared by all its faces, and TC's dropout is drawn per
//! cluster token before the gather. With dropout off (or in eval) the two paths agree to
//! float rounding, gradients included (tests/model_compact.rs).

use super::attention::MultiHeadAttention;
use super::batch::CompactIndex;
use super::fused;
use super::layers::split_heads;
use candle_core::{Result, Tensor, D};

/// SA_t on the neighbour structure: each face attends to its K + 1 key slots.
/// x: [B, F, d_t] (normalised) -> [B, F, d_t]
///
/// Written slot by slot (K + 1 gathers of [B F, d_t]) so that every op is contiguous and every
/// reduction runs over the last dimension, the fast paths of candle's CPU backend; a batched
/// matmul here would be B F H products of 1 x dh by dh x (K + 1).
pub(crate) fn face_attention(
    mha: &MultiHeadAttention,
    x: &Tensor,
    idx: &CompactIndex,
) -> Result<Tensor> {
    let (b, f, d) = x.dims3()?;
    let h = mha.heads();
    let x = x.reshape((b * f, d))?;
    let q = split_heads(&mha.queries(&x)?, h)?; // [R, H, dh]
    let k = mha.keys(&x)?;
    let v = mha.values(&x)?;
    if mha.ops().fused(&[&q, &k, &v]) {
        let (k, v) = (split_heads(&k, h)?, split_heads(&v, h)?);
        let y = fused::gathered_attention(&q, &k, &v, &idx.sa_t_gather)?; // [R, H, dh]
        return mha.output(&y.reshape((b * f, d))?)?.reshape((b, f, d));
    }
    let scores = idx
        .sa_t_index
        .iter()
        .map(|slot| {
            let k = split_heads(&k.index_select(slot, 0)?, h)?;
            (&q * k)?.sum_keepdim(D::Minus1) // [R, H, 1]
        })
        .collect::<Result<Vec<_>>>()?;
    let scores = Tensor::cat(&scores, 2)?.broadcast_add(&idx.sa_t_bias)?; // [R, H, K + 1]
    let p = candle_nn::ops::softmax(&scores, D::Minus1)?;
    let mut y: Option<Tensor> = None;
    for (l, slot) in idx.sa_t_index.iter().enumerate() {
        let v = split_heads(&v.index_select(slot, 0)?, h)?; // [R, H, dh]
        let term = v.broadcast_mul(&p.narrow(2, l, 1)?.contiguous()?)?;
        y = Some(match y {
            Some(y) => (y + term)?,
            None => term,
        });
    }
    let y = y.ok_or_else(|| candle_core::Error::Msg("no key slots".into()))?;
    mha.output(&y.reshape((b * f, d))?)?.reshape((b, f, d))
}

/// CT per cluster: each cluster token attends to the faces of its cluster.
/// p: [B, M, d_p] (normalised), e: [B, F, d_t] -> [B, M, d_p]
///
/// The key and value projections (d_t -> d_p) are folded into the queries and the weighted
/// sum, per head h: q_h . (W_k^h e + b_k^h) = (W_k^h^T q_h) . e + q_h . b_k^h, and
/// sum_f a_f (W_v^h e_f + b_v^h) = W_v^h (sum_f a_f e_f) + b_v^h (the weights sum to 1). So no
/// face is ever projected to d_p: O(M H d_t (d_p / H + S)) instead of O(F d_t d_p).
pub(crate) fn cluster_attention(
    mha: &MultiHeadAttention,
    p: &Tensor,
    e: &Tensor,
    idx: &CompactIndex,
) -> Result<Tensor> {
    let (b, m, dp) = p.dims3()?;
    let (_, f, dt) = e.dims3()?;
    let (h, bm) = (mha.heads(), b * m);
    let dh = dp / h;
    // [H, BM, dh]
    let q = mha
        .queries(&p.reshape((bm, dp))?)?
        .reshape((bm, h, dh))?
        .transpose(0, 1)?
        .contiguous()?;
    let (wk, bk) = (mha.key_proj().weight(), mha.key_proj().bias());
    let qk = q.matmul(&wk.reshape((h, dh, dt))?)?; // [H, BM, d_t]
    let qk = qk.transpose(0, 1)?.contiguous()?; // [BM, H, d_t]
                                                // The key-bias term is the same for every key of a query (softmax ignores it; kept so
                                                // the graph matches the dense path).
    let qb = q
        .broadcast_mul(&bk.reshape((h, 1, dh))?)?
        .sum_keepdim(D::Minus1)? // [H, BM, 1]
        .transpose(0, 1)?; // [BM, H, 1]
    let s = idx.ct_bias.dim(2)?;
    let u = if mha.ops().fused(&[&qk, e]) {
        let e = e.reshape((b * f, dt))?;
        let u = fused::gathered_attention_shared(&qk, &e, &qb, &idx.ct_gather)?; // [BM, H, d_t]
        u.transpose(0, 1)?.contiguous()? // [H, BM, d_t]
    } else {
        cluster_weighted_faces(&qk, &qb, e, idx, s)?
    };
    let (wv, bv) = (mha.value_proj().weight(), mha.value_proj().bias());
    let y = u
        .matmul(&wv.reshape((h, dh, dt))?.transpose(1, 2)?)? // [H, BM, dh]
        .transpose(0, 1)?
        .reshape((bm, dp))?
        .broadcast_add(bv)?;
    mha.output(&y)?.reshape((b, m, dp))
}

/// The composed form of CT's attention weights applied to the faces of each cluster:
/// qk: [BM, H, d_t], qb: [BM, H, 1], e: [B, F, d_t] -> [H, BM, d_t]
fn cluster_weighted_faces(
    qk: &Tensor,
    qb: &Tensor,
    e: &Tensor,
    idx: &CompactIndex,
    s: usize,
) -> Result<Tensor> {
    let (bm, _, dt) = qk.dims3()?;
    let (b, f, _) = e.dims3()?;
    let eg = e
        .reshape((b * f, dt))?
        .index_select(&idx.ct_index, 0)?
        .reshape((bm, s, dt))?; // faces of each cluster
    let scores = qk
        .matmul(&eg.t()?)?
        .broadcast_add(qb)?
        .broadcast_add(&idx.ct_bias)?; // [BM, H, S]
    let a = candle_nn::ops::softmax(&scores, D::Minus1)?;
    a.matmul(&eg)?.transpose(0, 1)?.contiguous() // [H, BM, d_t]
}
/// Cbar P as a gather: the cluster token of every face. x: [B, M, d] -> [B, F, d]
pub(crate) fn gather_to_faces(x: &Tensor, idx: &CompactIndex) -> Result<Tensor> {
    let (b, m, d) = x.dims3()?;
    x.reshape((b * m, d))?
        .index_select(&idx.face_cluster, 0)?
        .reshape((b, idx.faces, d))
}
