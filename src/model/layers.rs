//! Building blocks with a backward pass on every path: LayerNorm from basic ops (candle_nn's
//! fused CPU LayerNorm drops the gradient), a Linear that folds leading dimensions into one GEMM,
//! and dropout drawn from a seeded RNG (candle's CPU RNG cannot be seeded).

use candle_core::{Module, Result, Tensor, D};
use candle_nn::VarBuilder;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::{Arc, Mutex};

/// Finite "minus infinity" of the attention masks: exp underflows to exactly 0, and adding it
/// twice stays finite (f32::MIN would overflow to -inf and give NaN in a fully masked row).
pub const NEG_INF: f32 = -1e9;

const LN_EPS: f64 = 1e-5;

/// LayerNorm over the last dimension; weights `{path}.weight` and `{path}.bias`, [dim].
#[derive(Debug, Clone)]
pub struct LayerNorm {
    weight: Tensor,
    bias: Tensor,
}

impl LayerNorm {
    pub fn new(dim: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            weight: vb.get_with_hints(dim, "weight", candle_nn::Init::Const(1.0))?,
            bias: vb.get_with_hints(dim, "bias", candle_nn::Init::Const(0.0))?,
        })
    }
}

impl Module for LayerNorm {
    /// x: [.., dim] -> [.., dim]
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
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
        })
    }

    /// [out, in]
    pub fn weight(&self) -> &Tensor {
        &self.weight
    }

    /// [out]
    pub fn bias(&self) -> &Tensor {
        &self.bias
    }
}

impl Module for Linear {
    /// x: [.., in] -> [.., out]
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut dims = x.dims().to_vec();
        let in_dim = dims.pop().unwrap_or(1);
        let rows: usize = dims.iter().product();
        let y = x
            .reshape((rows, in_dim))?
            .matmul(&self.weight.t()?)?
            .broadcast_add(&self.bias)?;
        dims.push(self.bias.dim(0)?);
        y.reshape(dims)
    }
}

/// Inverted dropout whose masks come from a seeded ChaCha RNG shared by the whole model, so a
/// training run is reproducible from its seed.
#[derive(Debug, Clone)]
pub struct Dropout {
    p: f64,
    rng: Arc<Mutex<ChaCha8Rng>>,
}

impl Dropout {
    pub fn new(p: f64, rng: Arc<Mutex<ChaCha8Rng>>) -> Self {
        Self { p, rng }
    }

    /// Identity unless `train` and p > 0.
    pub fn forward(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        if !train || self.p <= 0.0 {
            return Ok(x.clone());
        }
        let keep = 1.0 - self.p;
        let scale = (1.0 / keep) as f32;
        let mask: Vec<f32> = {
            let mut rng = self.rng.lock().map_err(|_| {
                candle_core::Error::Msg("dropout RNG poisoned by a panicked thread".into())
            })?;
            (0..x.elem_count())
                .map(|_| {
                    if rng.random::<f64>() < keep {
                        scale
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let mask = Tensor::from_vec(mask, x.shape(), x.device())?.to_dtype(x.dtype())?;
        x.mul(&mask)
    }
}

/// A fresh shared dropout RNG.
pub fn dropout_rng(seed: u64) -> Arc<Mutex<ChaCha8Rng>> {
    Arc::new(Mutex::new(ChaCha8Rng::seed_from_u64(seed)))
}

/// Split the last dimension into heads: [.., H * dh] -> [.., H, dh].
pub fn split_heads(x: &Tensor, heads: usize) -> Result<Tensor> {
    let mut dims = x.dims().to_vec();
    let d = dims.pop().unwrap_or(0);
    dims.push(heads);
    dims.push(d / heads);
    x.reshape(dims)
}
