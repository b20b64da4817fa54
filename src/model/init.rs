//! Seeded initialisation: candle's CPU RNG cannot be seeded, so runs and tests that must be
//! reproducible redraw every variable from a ChaCha RNG after `MeT::new`.

use candle_core::{Result, Tensor};
use candle_nn::VarMap;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Redraw every variable of `varmap` from `seed`, in sorted name order (so the result does not
/// depend on HashMap order). Linear weights [out, in] and their biases: uniform in
/// +-1/sqrt(in) (PyTorch's default); LayerNorm: weight 1, bias 0; `cluster_embed.weight`:
/// standard normal.
pub fn seeded_init(varmap: &VarMap, seed: u64) -> Result<()> {
    let data = varmap
        .data()
        .lock()
        .map_err(|_| candle_core::Error::Msg("VarMap lock poisoned".into()))?;
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for name in names {
        let var = &data[name];
        let shape = var.shape().clone();
        let n = shape.elem_count();
        let values: Vec<f32> = if name.ends_with("norm.weight") {
            vec![1.0; n]
        } else if name.ends_with("norm.bias") {
            vec![0.0; n]
        } else if name.starts_with("cluster_embed") {
            (0..n).map(|_| normal(&mut rng)).collect()
        } else {
            // Fan-in of a Linear: columns of its weight.
            let weight = name.strip_suffix(".bias").map(|p| format!("{p}.weight"));
            let fan_in = match weight.as_ref().and_then(|w| data.get(w)) {
                Some(w) => w.dims().last().copied().unwrap_or(1),
                None => shape.dims().last().copied().unwrap_or(1),
            };
            let bound = 1.0 / (fan_in as f32).sqrt();
            (0..n).map(|_| rng.random_range(-bound..bound)).collect()
        };
        var.set(&Tensor::from_vec(values, shape, var.device())?.to_dtype(var.dtype())?)?;
    }
    Ok(())
}

/// Standard normal sample (Box-Muller).
fn normal(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random::<f32>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f32::consts::PI * u2).cos()
}
