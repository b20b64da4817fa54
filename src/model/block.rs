//! One MeT layer (DESIGN.md section 5, the paper's "Network architecture"): TC, CT, SA_t, SA_p
//! and R on the triangle stream E and the cluster stream P, in dense and compact form.
//!
//! ```text
//! TC:   E1 = LN(E) + ReLU(FF_tc(Cbar P))
//! CT:   P1 = MHA(q = LN(P), k = v = E, mask C) + P
//! SA_t: E2 = MHA(LN(E1), mask A + I) + E1
//! SA_p: P2 = MHA(LN(P1), mask valid keys) + P1
//! R:    E' = ReLU(FF_rt(LN(E2))) + E2;   P' = ReLU(FF_rp(LN(P2))) + P2
//! ```
//! Dropout follows every FF and every attention output while training: every forward below
//! takes `rng`, the dropout streams of the pass, None in eval mode.

use super::attention::MultiHeadAttention;
use super::batch::{CompactIndex, DenseMasks};
use super::compact;
use super::config::Config;
use super::fused::Ops;
use super::layers::{Dropout, DropoutRng, LayerNorm, Linear};
use candle_core::{Module, Result, Tensor};
use candle_nn::VarBuilder;

/// Weights under `layers.{i}`: `tc.{norm,ff}`, `ct.{norm,q,k,v,o}`, `sa_t.{norm,q,k,v,o}`,
/// `sa_p.{norm,q,k,v,o}`, `r_t.{norm,ff}`, `r_p.{norm,ff}`.
///
/// The last layer has no cluster stream (`ct`, `sa_p`, `r_p`): the head reads E_L only, so P1,
/// P2 and P' of the last layer cannot reach the logits, and weights there would never receive a
/// gradient (nor would their compute, the largest part of a dense layer, change any output).
#[derive(Debug, Clone)]
pub struct MeTLayer {
    tc_norm: LayerNorm,
    /// d_p -> d_t
    tc_ff: Linear,
    sa_t_norm: LayerNorm,
    sa_t: MultiHeadAttention,
    r_t_norm: LayerNorm,
    r_t_ff: Linear,
    /// None in the last layer.
    cluster: Option<ClusterStream>,
    dropout: Dropout,
}

/// CT, SA_p and R_p: the part of a layer that updates P.
#[derive(Debug, Clone)]
struct ClusterStream {
    ct_norm: LayerNorm,
    /// q: d_p -> d_p, k/v: d_t -> d_p, width d_p
    ct: MultiHeadAttention,
    sa_p_norm: LayerNorm,
    sa_p: MultiHeadAttention,
    r_p_norm: LayerNorm,
    r_p_ff: Linear,
}

impl ClusterStream {
    fn new(cfg: &Config, ops: Ops, vb: &VarBuilder) -> Result<Self> {
        let (dt, dp, h) = (cfg.d_t, cfg.d_p, cfg.heads);
        let norm = |path: &str| {
            Ok::<_, candle_core::Error>(LayerNorm::new(dp, vb.pp(path).pp("norm"))?.with_ops(ops))
        };
        Ok(Self {
            ct_norm: norm("ct")?,
            ct: MultiHeadAttention::new(dp, dt, dp, h, vb.pp("ct"))?.with_ops(ops),
            sa_p_norm: norm("sa_p")?,
            sa_p: MultiHeadAttention::new(dp, dp, dp, h, vb.pp("sa_p"))?.with_ops(ops),
            r_p_norm: norm("r_p")?,
            r_p_ff: Linear::new(dp, dp, vb.pp("r_p").pp("ff"))?.with_ops(ops),
        })
    }
}

impl MeTLayer {
    /// `last`: the last layer of the model, built without a cluster stream.
    pub fn new(
        cfg: &Config,
        last: bool,
        dropout: Dropout,
        ops: Ops,
        vb: VarBuilder,
    ) -> Result<Self> {
        let (dt, dp, h) = (cfg.d_t, cfg.d_p, cfg.heads);
        let norm = |path: &str| {
            Ok::<_, candle_core::Error>(LayerNorm::new(dt, vb.pp(path).pp("norm"))?.with_ops(ops))
        };
        Ok(Self {
            tc_norm: norm("tc")?,
            tc_ff: Linear::new(dp, dt, vb.pp("tc").pp("ff"))?.with_ops(ops),
            sa_t_norm: norm("sa_t")?,
            sa_t: MultiHeadAttention::new(dt, dt, dt, h, vb.pp("sa_t"))?.with_ops(ops),
            r_t_norm: norm("r_t")?,
            r_t_ff: Linear::new(dt, dt, vb.pp("r_t").pp("ff"))?.with_ops(ops),
            cluster: if last {
                None
            } else {
                Some(ClusterStream::new(cfg, ops, &vb)?)
            },
            dropout,
        })
    }

    fn drop(&self, x: &Tensor, rng: Option<&DropoutRng>) -> Result<Tensor> {
        self.dropout.forward(x, rng)
    }

    /// ReLU(FF(LN(x))) + x with dropout: R of either stream.
    fn residual_ff(
        &self,
        norm: &LayerNorm,
        ff: &Linear,
        x: &Tensor,
        rng: Option<&DropoutRng>,
    ) -> Result<Tensor> {
        self.drop(&ff.forward_relu(&norm.forward(x)?)?, rng)? + x
    }

    /// Dense reference. e: [B, N, d_t], p: [B, N, d_p] -> (E', P'), P' None in the last layer.
    pub(crate) fn forward_dense(
        &self,
        e: &Tensor,
        p: &Tensor,
        masks: &DenseMasks,
        rng: Option<&DropoutRng>,
    ) -> Result<(Tensor, Option<Tensor>)> {
        let cbar_p = masks.cluster_mean.matmul(p)?;
        let tc = self.drop(&self.tc_ff.forward_relu(&cbar_p)?, rng)?;
        let e1 = (self.tc_norm.forward(e)? + tc)?;

        let x = self.sa_t_norm.forward(&e1)?;
        let e2 = (self.drop(&self.sa_t.dense(&x, &x, &masks.sa_t)?, rng)? + &e1)?;
        let e_out = self.residual_ff(&self.r_t_norm, &self.r_t_ff, &e2, rng)?;

        let Some(c) = &self.cluster else {
            return Ok((e_out, None));
        };
        let ct = c.ct.dense(&c.ct_norm.forward(p)?, e, &masks.ct)?;
        let p1 = (self.drop(&ct, rng)? + p)?;

        let x = c.sa_p_norm.forward(&p1)?;
        let p2 = (self.drop(&c.sa_p.dense(&x, &x, &masks.sa_p)?, rng)? + &p1)?;

        let p_out = self.residual_ff(&c.r_p_norm, &c.r_p_ff, &p2, rng)?;
        Ok((e_out, Some(p_out)))
    }

    /// Compact form. e: [B, F, d_t] (real faces), p: [B, M, d_p] (cluster tokens)
    /// -> (E', P') of the same shapes, P' None in the last layer.
    pub(crate) fn forward_compact(
        &self,
        e: &Tensor,
        p: &Tensor,
        idx: &CompactIndex,
        rng: Option<&DropoutRng>,
    ) -> Result<(Tensor, Option<Tensor>)> {
        let tc = self.drop(&self.tc_ff.forward_relu(p)?, rng)?; // [B, M, d_t]
        let e1 = (self.tc_norm.forward(e)? + compact::gather_to_faces(&tc, idx)?)?;

        let x = self.sa_t_norm.forward(&e1)?;
        let sa_t = compact::face_attention(&self.sa_t, &x, idx)?;
        let e2 = (self.drop(&sa_t, rng)? + &e1)?;
        let e_out = self.residual_ff(&self.r_t_norm, &self.r_t_ff, &e2, rng)?;

        let Some(c) = &self.cluster else {
            return Ok((e_out, None));
        };
        let ct = compact::cluster_attention(&c.ct, &c.ct_norm.forward(p)?, e, idx)?;
        let p1 = (self.drop(&ct, rng)? + p)?;

        let x = c.sa_p_norm.forward(&p1)?;
        let p2 = (self.drop(&c.sa_p.dense(&x, &x, &idx.sa_p_bias)?, rng)? + &p1)?;

        let p_out = self.residual_ff(&c.r_p_norm, &c.r_p_ff, &p2, rng)?;
        Ok((e_out, Some(p_out)))
    }

    /// Layer-0 probe: the SA_t attention output MHA(LN(E1), mask A + I), dense form.
    pub(crate) fn first_sa_t_dense(
        &self,
        e: &Tensor,
        p: &Tensor,
        masks: &DenseMasks,
    ) -> Result<Tensor> {
        let cbar_p = masks.cluster_mean.matmul(p)?;
        let e1 = (self.tc_norm.forward(e)? + self.tc_ff.forward_relu(&cbar_p)?)?;
        let x = self.sa_t_norm.forward(&e1)?;
        self.sa_t.dense(&x, &x, &masks.sa_t)
    }

    /// Layer-0 probe, compact form of [`Self::first_sa_t_dense`].
    pub(crate) fn first_sa_t_compact(
        &self,
        e: &Tensor,
        p: &Tensor,
        idx: &CompactIndex,
    ) -> Result<Tensor> {
        let tc = self.tc_ff.forward_relu(p)?;
        let e1 = (self.tc_norm.forward(e)? + compact::gather_to_faces(&tc, idx)?)?;
        compact::face_attention(&self.sa_t, &self.sa_t_norm.forward(&e1)?, idx)
    }
}
