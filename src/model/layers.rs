//! Building blocks with a backward pass on every path: LayerNorm (candle_nn's fused CPU
//! LayerNorm drops the gradient), a Linear that folds leading dimensions into one GEMM, softmax,
//! and dropout drawn from seeded per-mesh RNGs (candle's CPU RNG cannot be seeded). LayerNorm,
//! Linear and softmax run fused.rs's kernels on f32 CPU tensors and composed ops elsewhere.

use super::fused::{self, Ops};
use candle_core::{Module, Result, Tensor, D};
use candle_nn::VarBuilder;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Mutex;

/// Finite "minus infinity" of the attention masks: exp underflows to exactly 0, and adding it
/// twice stays finite (f32::MIN would overflow to -inf and give NaN in a fully masked row).
pub const NEG_INF: f32 = -1e9;

const LN_EPS: f64 = 1e-5;

/// LayerNorm over the last dimension; weights `{path}.weight` and `{path}.bias`, [dim].
#[derive(Debug, Clone)]
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
    ops: Ops,
}

impl LayerNorm {
    pub fn new(dim: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            weight: vb.get_with_hints(dim, "weight", candle_nn::Init::Const(1.0))?,
            bias: vb.get_with_hints(dim, "bias", candle_nn::Init::Const(0.0))?,
            ops: Ops::default(),
        })
    }

    pub fn with_ops(self, ops: Ops) -> Self {
        Self { ops, ..self }
    }
}

impl Module for LayerNorm {
    /// x: [.., dim] -> [.., dim]
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        if self.ops.fused(&[x, &self.weight, &self.bias]) {
            return fused::layer_norm(x, &self.weight, &self.bias, LN_EPS);
        }
        let mean = x.mean_keepdim(D::Minus1)?;
        let xc = x.broadcast_sub(&mean)?;
        let var = xc.sqr()?.mean_keepdim(D::Minus1)?;
        let xn = xc.broadcast_div(&(var + LN_EPS)?.sqrt()?)?;
        xn.broadcast_mul(&self.weight)?.broadcast_add(&self.bias)
    }
}

/// Linear layer, `{path}.weight` [out, in] and `{path}.bias` [out]. Leading dimensions are folded
/// into one matrix product (candle_nn's Linear broadcasts the weight per batch instead).
#[derive(Debug, Clone)]
pub struct Linear {
    weight: Tensor,
    bias: Tensor,
    ops: Ops,
}

impl Linear {
    pub fn new(in_dim: usize, out_dim: usize, vb: VarBuilder) -> Result<Self> {
        let l = candle_nn::linear(in_dim, out_dim, vb)?;
        let bias = l
            .bias()
            .cloned()
            .ok_or_else(|| candle_core::Error::Msg("bias".into()))?;
        Ok(Self {
            weight: l.weight().clone(),
            bias,
            ops: Ops::default(),
        })
    }

    pub fn with_ops(self, ops: Ops) -> Self {
        Self { ops, ..self }
    }

    /// [out, in]
    pub fn weight(&self) -> &Tensor {
        &self.weight
    }

    /// [out]
    pub fn bias(&self) -> &Tensor {
        &self.bias
    }

    /// ReLU(x W^T + b). x: [.., in] -> [.., out]
    pub fn forward_relu(&self, x: &Tensor) -> Result<Tensor> {
        self.apply(x, true)
    }

    fn apply(&self, x: &Tensor, relu: bool) -> Result<Tensor> {
        let mut dims = x.dims().to_vec();
        let in_dim = dims.pop().unwrap_or(1);
        let rows: usize = dims.iter().product();
        let x = x.reshape((rows, in_dim))?;
        let y = if self.ops.fused(&[&x, &self.weight, &self.bias]) {
            fused::linear(&x, &self.weight, &self.bias, relu)?
        } else {
            let y = x.matmul(&self.weight.t()?)?.broadcast_add(&self.bias)?;
            if relu {
                y.relu()?
            } else {
                y
            }
        };
        dims.push(self.bias.dim(0)?);
        y.reshape(dims)
    }
}

impl Module for Linear {
    /// x: [.., in] -> [.., out]
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.apply(x, false)
    }
}

/// Softmax over the last dimension (candle_nn's `softmax_last_dim` has no backward pass).
pub fn softmax(x: &Tensor, ops: Ops) -> Result<Tensor> {
    if ops.fused(&[x]) {
        fused::softmax(x)
    } else {
        candle_nn::ops::softmax(x, D::Minus1)
    }
}

/// Inverted dropout (rate `p`); its masks come from a [`DropoutRng`] passed to every forward
/// pass, so that a training run is reproducible from its seed whatever runs beside it.
#[derive(Debug, Clone, Copy)]
pub struct Dropout {
    p: f64,
}

impl Dropout {
    pub fn new(p: f64) -> Self {
        Self { p }
    }

    /// Identity when `rng` is None (eval mode) or p is 0. x: [B, ..] -> [B, ..]
    pub fn forward(&self, x: &Tensor, rng: Option<&DropoutRng>) -> Result<Tensor> {
        match rng {
            Some(rng) if self.p > 0.0 => {
                let mask = rng.mask(x.dims(), self.p)?;
                x.mul(&Tensor::from_vec(mask, x.shape(), x.device())?.to_dtype(x.dtype())?)
            }
            _ => Ok(x.clone()),
        }
    }
}

/// The dropout streams of one forward pass: one ChaCha stream per mesh of the batch (batch row
/// b of every masked tensor is drawn from stream b, so a mesh's masks do not depend on the
/// meshes beside it), or a single stream for the whole batch.
#[derive(Debug)]
pub struct DropoutRng {
    streams: Mutex<Vec<ChaCha8Rng>>,
}

impl DropoutRng {
    /// One stream per mesh of the batch, `seeds[b]` for row b.
    pub fn per_mesh(seeds: &[u64]) -> Self {
        Self {
            streams: Mutex::new(
                seeds
                    .iter()
                    .map(|&s| ChaCha8Rng::seed_from_u64(s))
                    .collect(),
            ),
        }
    }

    /// One stream drawing the masks of every row.
    pub fn single(seed: u64) -> Self {
        Self::per_mesh(&[seed])
    }

    /// Keep-mask of a tensor of shape `dims` ([B, ..]): 1 / (1 - p) with probability 1 - p,
    /// else 0, one u32 draw per element (ChaCha's block output, compared with a threshold).
    fn mask(&self, dims: &[usize], p: f64) -> Result<Vec<f32>> {
        let n: usize = dims.iter().product();
        let mut streams = self.streams.lock().map_err(|_| {
            candle_core::Error::Msg("dropout RNG poisoned by a panicked thread".into())
        })?;
        let rows = match streams.len() {
            1 => 1,
            s if dims.first() == Some(&s) => s,
            s => {
                return Err(candle_core::Error::Msg(format!(
                    "{s} dropout streams for a batch of {:?}",
                    dims.first()
                )))
            }
        };
        let keep = 1.0 - p;
        let scale = (1.0 / keep) as f32;
        // P(u < threshold) = keep for u uniform on 0..2^32.
        let threshold = (keep * 4_294_967_296.0).round() as u64;
        let mut bits = vec![0u32; n];
        let per_row = n / rows.max(1);
        for (chunk, rng) in bits.chunks_mut(per_row.max(1)).zip(streams.iter_mut()) {
            rng.fill(chunk);
        }
        Ok(bits
            .into_iter()
            .map(|u| if (u as u64) < threshold { scale } else { 0.0 })
            .collect())
    }
}

/// Split the last dimension into heads: [.., H * dh] -> [.., H, dh].
pub fn split_heads(x: &Tensor, heads: usize) -> Result<Tensor> {
    let mut dims = x.dims().to_vec();
    let d = dims.pop().unwrap_or(0);
    dims.push(heads);
    dims.push(d / heads);
    x.reshape(dims)
}
