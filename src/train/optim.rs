//! AdamW (Loshchilov & Hutter) with decoupled weight decay, written here rather than taken
//! from `candle_nn::AdamW` because `--resume` must save and restore the moment estimates and
//! candle's optimiser keeps them private.

use crate::error::{Error, Result};
use crate::parallel::Workers;
use candle_core::{Tensor, Var};
use candle_nn::VarMap;
use std::collections::HashMap;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdamWParams {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub weight_decay: f64,
}

impl Default for AdamWParams {
    fn default() -> Self {
        Self {
            lr: 5e-5,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.01,
        }
    }
}

/// Learning rate as a function of the optimiser step.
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
pub enum Schedule {
    /// The base rate at every step.
    #[default]
    Constant,
    /// Linear warmup over the first 5% of the steps, then cosine decay to 0 at the last.
    Cosine,
}

impl Schedule {
    /// Rate of step `step` (1-based) of `total` steps, for base rate `base`.
    pub fn lr(self, base: f64, step: u64, total: u64) -> f64 {
        match self {
            Schedule::Constant => base,
            Schedule::Cosine => {
                let total = total.max(1) as f64;
                let warmup = (0.05 * total).ceil().max(1.0);
                let s = step as f64;
                if s <= warmup {
                    return base * s / warmup;
                }
                let progress = ((s - warmup) / (total - warmup).max(1.0)).min(1.0);
                base * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos())
            }
        }
    }
}

/// AdamW over every variable of a `VarMap`, in key order.
pub struct AdamW {
    names: Vec<String>,
    vars: Vec<Var>,
    /// First and second moment estimates, one per variable.
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    /// Updates applied so far (for bias correction).
    pub step: u64,
    pub params: AdamWParams,
}

impl AdamW {
    pub fn new(varmap: &VarMap, params: AdamWParams) -> Result<Self> {
        let data = varmap.data().lock().unwrap_or_else(|e| e.into_inner());
        let mut named: Vec<(String, Var)> =
            data.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        drop(data);
        named.sort_by(|a, b| a.0.cmp(&b.0));
        // Separate storage for every moment: the CPU update writes them in place.
        let zeros = || -> Result<Vec<Tensor>> {
            Ok(named
                .iter()
                .map(|(_, var)| var.as_tensor().zeros_like().map(|t| t.detach()))
                .collect::<candle_core::Result<_>>()?)
        };
        let (m, v) = (zeros()?, zeros()?);
        let (names, vars) = named.into_iter().unzip();
        Ok(Self {
            names,
            vars,
            v,
            m,
            step: 0,
            params,
        })
    }

    /// The variables, in the order `apply` expects their gradients.
    pub fn vars(&self) -> &[Var] {
        &self.vars
    }

    /// One update. `grads[i]` is the gradient of `vars()[i]`; a variable without one (`None`)
    /// is left untouched, as PyTorch skips parameters whose `.grad` is None.
    pub fn apply(&mut self, grads: &[Option<Tensor>]) -> Result<()> {
        self.apply_on(grads, None)
    }

    /// [`Self::apply`] with the variables' in-place CPU updates shared out over `workers`
    /// (each variable's update is independent; the numbers do not depend on the workers).
    /// The paper preset's 33 M parameters made the serial update a tenth of a bench step.
    pub fn apply_on(&mut self, grads: &[Option<Tensor>], workers: Option<&Workers>) -> Result<()> {
        self.step += 1;
        let update = self.update_constants();
        let in_place = |i: usize| match &grads[i] {
            Some(g) => fused::fits(&[self.vars[i].as_tensor(), &self.m[i], &self.v[i], g]),
            None => true,
        };
        if (0..grads.len()).all(in_place) {
            let one = |i: usize| match &grads[i] {
                Some(g) => self.update_in_place(i, g, &update),
                None => Ok(()),
            };
            return match workers {
                Some(w) => w.map(grads.len(), one).map(drop),
                None => (0..grads.len()).try_for_each(one),
            };
        }
        for (i, g) in grads.iter().enumerate() {
            let Some(g) = g else { continue };
            self.update_composed(i, &g.detach(), &update)?;
        }
        Ok(())
    }

    /// This step's learning-rate, decay and bias-correction constants.
    fn update_constants(&self) -> fused::AdamStep {
        let p = self.params;
        let t = self.step as i32;
        fused::AdamStep {
            lr: p.lr,
            weight_decay: p.weight_decay,
            eps: p.eps,
            c1: 1.0 - p.beta1.powi(t),
            c2: 1.0 - p.beta2.powi(t),
        }
    }

    /// In place on f32 CPU storage, three passes, no allocation (the arithmetic of
    /// [`Self::update_composed`]).
    fn update_in_place(&self, i: usize, g: &Tensor, step: &fused::AdamStep) -> Result<()> {
        let p = self.params;
        let g = g.detach().contiguous()?;
        let ema = |beta, square| fused::Ema { beta, square };
        self.m[i].inplace_op2(&g, &ema(p.beta1, false))?;
        self.v[i].inplace_op2(&g, &ema(p.beta2, true))?;
        self.vars[i]
            .as_tensor()
            .inplace_op3(&self.m[i], &self.v[i], step)?;
        Ok(())
    }

    /// With composed ops, on any device.
    fn update_composed(&mut self, i: usize, g: &Tensor, k: &fused::AdamStep) -> Result<()> {
        let p = self.params;
        let m = ((&self.m[i] * p.beta1)? + (g * (1.0 - p.beta1))?)?.detach();
        let v = ((&self.v[i] * p.beta2)? + (g.sqr()? * (1.0 - p.beta2))?)?.detach();
        let update = ((&m / k.c1)? / ((&v / k.c2)?.sqrt()? + p.eps)?)?;
        let theta = self.vars[i].as_tensor().detach();
        let next = ((theta * (1.0 - p.lr * p.weight_decay))? - (update * p.lr)?)?;
        self.vars[i].set(&next)?;
        self.m[i] = m;
        self.v[i] = v;
        Ok(())
    }

    /// Moments as named tensors (`m.<key>`, `v.<key>`) for `optimizer.safetensors`.
    pub fn state_tensors(&self) -> Vec<(String, Tensor)> {
        let mut out = Vec::with_capacity(2 * self.names.len());
        for (i, name) in self.names.iter().enumerate() {
            out.push((format!("m.{name}"), self.m[i].clone()));
            out.push((format!("v.{name}"), self.v[i].clone()));
        }
        out
    }

    /// Restore moments saved by `state_tensors`; `path` names the file in errors.
    pub fn load_state(
        &mut self,
        tensors: &HashMap<String, Tensor>,
        step: u64,
        path: &Path,
    ) -> Result<()> {
        for (i, name) in self.names.iter().enumerate() {
            for (slot, prefix) in [(&mut self.m[i], "m"), (&mut self.v[i], "v")] {
                let key = format!("{prefix}.{name}");
                let t = tensors
                    .get(&key)
                    .ok_or_else(|| Error::input(path, format!("tensor `{key}` missing")))?;
                if t.dims() != self.vars[i].dims() {
                    return Err(Error::input(
                        path,
                        format!("tensor `{key}` has shape {:?}", t.dims()),
                    ));
                }
                // A copy of its own (updated in place on the CPU).
                *slot = t.to_device(self.vars[i].device())?.copy()?.detach();
            }
        }
        self.step = step;
        Ok(())
    }
}

/// Sums the gradients of several backward passes (gradient accumulation over micro-batches),
/// in the order they are added. On the CPU the sums are made in place.
pub struct GradAccumulator {
    pub grads: Vec<Option<Tensor>>,
}

impl GradAccumulator {
    pub fn new(n: usize) -> Self {
        Self {
            grads: vec![None; n],
        }
    }

    /// Add one backward pass's gradients, `grads[i]` that of `vars[i]`.
    pub fn add(&mut self, vars: &[Var], grads: Vec<Option<Tensor>>) -> Result<()> {
        for ((slot, var), g) in self.grads.iter_mut().zip(vars).zip(grads) {
            let Some(g) = g else { continue };
            if g.dims() != var.dims() {
                return Err(Error::invalid(format!(
                    "a gradient of shape {:?} for a variable of shape {:?}",
                    g.dims(),
                    var.dims()
                )));
            }
            let g = g.detach();
            *slot = Some(match slot.take() {
                // A fresh contiguous tensor owned here alone, so that adding in place is safe.
                None if fused::fits(&[&g]) => g.contiguous()?.copy()?,
                None => g,
                Some(acc) if fused::fits(&[&acc, &g]) => {
                    acc.inplace_op2(&g.contiguous()?, &fused::AddAssign)?;
                    acc
                }
                Some(acc) => (acc + g)?.detach(),
            });
        }
        Ok(())
    }

    /// Euclidean norm of all gradients together.
    pub fn norm(&self) -> Result<f64> {
        let mut sq = 0f64;
        for g in self.grads.iter().flatten() {
            sq += match fused::sum_squares(g) {
                Some(s) => s,
                None => g
                    .sqr()?
                    .sum_all()?
                    .to_dtype(candle_core::DType::F64)?
                    .to_scalar::<f64>()?,
            };
        }
        Ok(sq.sqrt())
    }
}

/// The optimiser's CPU kernels: in-place f32 loops over contiguous storage, used where every
/// tensor involved is an f32 CPU tensor (elsewhere the composed ops run).
mod fused {
    use candle_core::{CpuStorage, DType, InplaceOp2, InplaceOp3, Layout, Result, Tensor};

    pub fn fits(ts: &[&Tensor]) -> bool {
        ts.iter()
            .all(|t| t.device().is_cpu() && t.dtype() == DType::F32)
    }

    fn slice<'a>(s: &'a CpuStorage, l: &Layout) -> Result<&'a [f32]> {
        let (a, b) = l
            .contiguous_offsets()
            .ok_or_else(|| candle_core::Error::Msg("optimizer: non-contiguous input".into()))?;
        Ok(&s.as_slice::<f32>()?[a..b])
    }

    fn slice_mut<'a>(s: &'a mut CpuStorage, l: &Layout) -> Result<&'a mut [f32]> {
        let (a, b) = l
            .contiguous_offsets()
            .ok_or_else(|| candle_core::Error::Msg("optimizer: non-contiguous target".into()))?;
        match s {
            CpuStorage::F32(v) => Ok(&mut v[a..b]),
            _ => Err(candle_core::Error::Msg(
                "optimizer: f32 tensors only".into(),
            )),
        }
    }

    fn same_len(a: usize, b: usize) -> Result<()> {
        if a == b {
            Ok(())
        } else {
            Err(candle_core::Error::Msg(format!(
                "optimizer: {a} vs {b} elements"
            )))
        }
    }

    /// acc += g
    pub struct AddAssign;

    impl InplaceOp2 for AddAssign {
        fn name(&self) -> &'static str {
            "add-assign"
        }

        fn cpu_fwd(
            &self,
            s1: &mut CpuStorage,
            l1: &Layout,
            s2: &CpuStorage,
            l2: &Layout,
        ) -> Result<()> {
            let (acc, g) = (slice_mut(s1, l1)?, slice(s2, l2)?);
            same_len(acc.len(), g.len())?;
            acc.iter_mut().zip(g).for_each(|(a, g)| *a += g);
            Ok(())
        }
    }

    /// Moment update: m = beta m + (1 - beta) g (g squared for the second moment).
    pub struct Ema {
        pub beta: f64,
        pub square: bool,
    }

    impl InplaceOp2 for Ema {
        fn name(&self) -> &'static str {
            "adamw-moment"
        }

        fn cpu_fwd(
            &self,
            s1: &mut CpuStorage,
            l1: &Layout,
            s2: &CpuStorage,
            l2: &Layout,
        ) -> Result<()> {
            let (m, g) = (slice_mut(s1, l1)?, slice(s2, l2)?);
            same_len(m.len(), g.len())?;
            let (b, a) = (self.beta as f32, (1.0 - self.beta) as f32);
            if self.square {
                m.iter_mut()
                    .zip(g)
                    .for_each(|(m, g)| *m = *m * b + g * g * a);
            } else {
                m.iter_mut().zip(g).for_each(|(m, g)| *m = *m * b + g * a);
            }
            Ok(())
        }
    }

    /// theta = theta (1 - lr wd) - lr (m / c1) / (sqrt(v / c2) + eps)
    pub struct AdamStep {
        pub lr: f64,
        pub weight_decay: f64,
        pub eps: f64,
        /// Bias corrections 1 - beta1^t and 1 - beta2^t.
        pub c1: f64,
        pub c2: f64,
    }

    impl InplaceOp3 for AdamStep {
        fn name(&self) -> &'static str {
            "adamw-step"
        }

        fn cpu_fwd(
            &self,
            s1: &mut CpuStorage,
            l1: &Layout,
            s2: &CpuStorage,
            l2: &Layout,
            s3: &CpuStorage,
            l3: &Layout,
        ) -> Result<()> {
            let theta = slice_mut(s1, l1)?;
            let (m, v) = (slice(s2, l2)?, slice(s3, l3)?);
            same_len(theta.len(), m.len())?;
            same_len(theta.len(), v.len())?;
            let decay = (1.0 - self.lr * self.weight_decay) as f32;
            let (lr, eps) = (self.lr as f32, self.eps as f32);
            let (c1, c2) = (self.c1 as f32, self.c2 as f32);
            for ((t, &m), &v) in theta.iter_mut().zip(m).zip(v) {
                *t = *t * decay - lr * ((m / c1) / ((v / c2).sqrt() + eps));
            }
            Ok(())
        }
    }

    /// Sum of squares of an f32 CPU tensor, in f64; None elsewhere.
    pub fn sum_squares(t: &Tensor) -> Option<f64> {
        if !fits(&[t]) {
            return None;
        }
        let t = t.contiguous().ok()?;
        let (s, l) = t.storage_and_layout();
        let candle_core::Storage::Cpu(s) = &*s else {
            return None;
        };
        let x = slice(s, l).ok()?;
        Some(x.iter().map(|&v| (v as f64) * (v as f64)).sum())
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn cosine_warms_up_then_decays_to_zero() {
        let s = Schedule::Cosine;
        // 100 steps: warmup over 5, peak at 5, half at the middle of the decay, 0 at the end.
        assert!((s.lr(1.0, 1, 100) - 0.2).abs() < 1e-12);
        assert!((s.lr(1.0, 5, 100) - 1.0).abs() < 1e-12);
        assert!((s.lr(1.0, 52, 100) - 0.5).abs() < 0.02);
        assert!(s.lr(1.0, 100, 100).abs() < 1e-12);
        assert!(s.lr(1.0, 150, 100).abs() < 1e-12);
        let mut prev = f64::INFINITY;
        for step in 5..=100 {
            let lr = s.lr(1.0, step, 100);
            assert!(lr <= prev);
            prev = lr;
        }
        assert_eq!(Schedule::Constant.lr(3e-4, 77, 100), 3e-4);
    }

    use super::*;
    use candle_core::{DType, Device};

    /// The fused CPU update equals the composed one (the path of other devices).
    #[test]
    fn fused_update_equals_composed() {
        let dev = Device::Cpu;
        let run = |fused: bool| {
            let vm = VarMap::new();
            let dt = if fused { DType::F32 } else { DType::F64 };
            let w = vm
                .get((5,), "w", candle_nn::Init::Const(0.5), dt, &dev)
                .unwrap();
            let mut opt = AdamW::new(
                &vm,
                AdamWParams {
                    lr: 0.01,
                    ..Default::default()
                },
            )
            .unwrap();
            for k in 0..4 {
                let g: Vec<f64> = (0..5)
                    .map(|i| (i as f64 - 2.0) * (k + 1) as f64 * 0.3)
                    .collect();
                let g = Tensor::new(g, &dev).unwrap().to_dtype(dt).unwrap();
                let mut acc = GradAccumulator::new(1);
                acc.add(opt.vars(), vec![Some(g.clone())]).unwrap();
                acc.add(opt.vars(), vec![Some(g)]).unwrap();
                opt.apply(&acc.grads).unwrap();
            }
            w.to_dtype(DType::F64).unwrap().to_vec1::<f64>().unwrap()
        };
        let (a, b) = (run(true), run(false));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-6, "{a:?} vs {b:?}");
        }
    }

    /// One step against a hand computation: with bias correction the first update is
    /// lr * sign(g) (plus decoupled decay).
    #[test]
    fn first_step_matches_hand_computation() {
        let vm = VarMap::new();
        let dev = Device::Cpu;
        let w = vm
            .get((2,), "w", candle_nn::Init::Const(1.0), DType::F32, &dev)
            .unwrap();
        let params = AdamWParams {
            lr: 0.1,
            weight_decay: 0.5,
            ..Default::default()
        };
        let mut opt = AdamW::new(&vm, params).unwrap();
        let g = Tensor::new(&[2f32, -3.], &dev).unwrap();
        opt.apply(&[Some(g)]).unwrap();
        let got = w.to_vec1::<f32>().unwrap();
        let decay = 1.0 - 0.1 * 0.5;
        assert!((got[0] - (decay - 0.1)).abs() < 1e-5, "{got:?}");
        assert!((got[1] - (decay + 0.1)).abs() < 1e-5, "{got:?}");
        assert_eq!(opt.step, 1);
    }

    #[test]
    fn state_round_trip() {
        let vm = VarMap::new();
        let dev = Device::Cpu;
        vm.get((3,), "a", candle_nn::Init::Const(1.0), DType::F32, &dev)
            .unwrap();
        let mut opt = AdamW::new(&vm, AdamWParams::default()).unwrap();
        opt.apply(&[Some(Tensor::new(&[1f32, 2., 3.], &dev).unwrap())])
            .unwrap();
        let saved: HashMap<String, Tensor> = opt.state_tensors().into_iter().collect();
        let mut fresh = AdamW::new(&vm, AdamWParams::default()).unwrap();
        fresh.load_state(&saved, opt.step, Path::new("x")).unwrap();
        assert_eq!(fresh.step, 1);
        assert_eq!(
            fresh.m[0].to_vec1::<f32>().unwrap(),
            opt.m[0].to_vec1::<f32>().unwrap()
        );
        let mut missing = saved.clone();
        missing.remove("v.a");
        let e = fresh.load_state(&missing, 1, Path::new("opt.safetensors"));
        assert!(e.unwrap_err().to_string().contains("v.a"));
    }
}
