//! Fused CPU kernels of the model, as candle custom ops with a hand-written backward: each
//! replaces a chain of small composed ops (and their backward graph) by one pass over the
//! data, without the temporaries. They run where every input is an f32 CPU tensor and
//! [`Ops::Fused`] is chosen; elsewhere (CUDA, other dtypes, [`Ops::Composed`]) the composed
//! ops of layers.rs / compact.rs run, which tests/fused_ops.rs compares them with.
//!
//! * [`linear`]: x W^T + b, optionally ReLU'd, one GEMM per product forward and backward, the
//!   bias sum done in the same pass as the ReLU mask (candle: reshape, transpose, matmul,
//!   broadcast add, ReLU, each with a zero-filled gradient buffer in backward).
//! * [`layer_norm`]: LayerNorm over the last dimension (8 composed ops forward).
//! * [`softmax`]: softmax over the last dimension (5 ops forward).
//! * [`gathered_attention`]: attention of each query over a few gathered keys (SA_t's K + 1
//!   neighbour slots, CT's faces of a cluster): gathers, scores, masked softmax and the
//!   weighted sum of values in one pass, the gathered keys never stored.

use candle_core::{CpuStorage, CustomOp1, CustomOp3, DType, Error, Layout, Result, Shape, Tensor};
use std::sync::Arc;

/// Which implementation of the fused operations a model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Ops {
    /// The kernels of this module where the tensors allow (f32 on the CPU).
    #[default]
    Fused,
    /// Composed candle ops everywhere (the reference the kernels are tested against).
    Composed,
}

impl Ops {
    /// Whether the kernels apply to ops on these tensors.
    pub(crate) fn fused(self, ts: &[&Tensor]) -> bool {
        self == Ops::Fused
            && ts
                .iter()
                .all(|t| t.device().is_cpu() && t.dtype() == DType::F32)
    }
}

fn bad(op: &str, m: impl std::fmt::Display) -> Error {
    Error::Msg(format!("{op}: {m}"))
}

/// The f32 values of a contiguous CPU storage.
fn slice<'a>(op: &str, s: &'a CpuStorage, l: &Layout) -> Result<&'a [f32]> {
    let (a, b) = l
        .contiguous_offsets()
        .ok_or_else(|| bad(op, "non-contiguous input"))?;
    Ok(&s.as_slice::<f32>()?[a..b])
}

/// Run `f` on the f32 values of `t` (made contiguous first; CPU only).
fn with_values<R>(op: &str, t: &Tensor, f: impl FnOnce(&[f32]) -> Result<R>) -> Result<R> {
    let t = t.contiguous()?;
    let (s, l) = t.storage_and_layout();
    match &*s {
        candle_core::Storage::Cpu(s) => f(slice(op, s, l)?),
        _ => Err(bad(op, "CPU tensors only")),
    }
}

fn last_dim(op: &str, l: &Layout) -> Result<(usize, usize)> {
    let d = *l.dims().last().ok_or_else(|| bad(op, "scalar input"))?;
    Ok((l.shape().elem_count() / d.max(1), d))
}

// ---------------------------------------------------------------------------------------
// Linear

/// y = x W^T + b, ReLU'd when `relu`. x: [R, in], w: [out, in], b: [out] -> [R, out]
pub fn linear(x: &Tensor, w: &Tensor, b: &Tensor, relu: bool) -> Result<Tensor> {
    x.contiguous()?
        .apply_op3(&w.contiguous()?, &b.contiguous()?, LinearOp { relu })
}

struct LinearOp {
    relu: bool,
}

/// A row-major [rows, cols] matrix (or its transpose) for `gemm`: (pointer, column stride,
/// row stride).
struct Mat<'a> {
    data: &'a [f32],
    cs: isize,
    rs: isize,
}

impl<'a> Mat<'a> {
    fn rows(data: &'a [f32], cols: usize) -> Self {
        Self {
            data,
            cs: 1,
            rs: cols as isize,
        }
    }

    /// The transpose of a row-major matrix with `cols` columns.
    fn transposed(data: &'a [f32], cols: usize) -> Self {
        Self {
            data,
            cs: cols as isize,
            rs: 1,
        }
    }
}

/// dst [m, n] (row-major) = (dst if `acc`) + lhs [m, k] rhs [k, n].
fn matmul(dst: &mut [f32], acc: bool, lhs: Mat, rhs: Mat, m: usize, n: usize, k: usize) {
    assert!(dst.len() >= m * n && lhs.data.len() >= m * k && rhs.data.len() >= k * n);
    let threads = candle_core::utils::get_num_threads();
    // On a mesh-parallel worker (parallel.rs: ops single-threaded, threads = 1) a product is
    // still split in two rayon tasks of the workers' pool: a worker whose mesh is done
    // steals half of a busy one's product instead of idling (a chair beside a larger human
    // mesh), and with every worker busy the caller runs both halves itself. Each output
    // element is summed in the same order either way, so the numbers do not change.
    let workers = match rayon::current_thread_index() {
        Some(_) => rayon::current_num_threads(),
        None => 1,
    };
    let parallelism = if threads > 1 {
        gemm::Parallelism::Rayon(threads)
    } else if workers > 1 {
        gemm::Parallelism::Rayon(workers)
    } else {
        gemm::Parallelism::None
    };
    // SAFETY: the slices hold the m x k, k x n and m x n matrices the strides describe (checked
    // above; all strides are those of row-major matrices of these sizes or their transposes),
    // and dst does not overlap the inputs (a distinct &mut).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            acc,
            lhs.data.as_ptr(),
            lhs.cs,
            lhs.rs,
            rhs.data.as_ptr(),
            rhs.cs,
            rhs.rs,
            if acc { 1.0 } else { 0.0 },
            1.0,
            false,
            false,
            false,
            parallelism,
        )
    }
}

impl CustomOp3 for LinearOp {
    fn name(&self) -> &'static str {
        "met-linear"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let op = self.name();
        let (x, w, b) = (slice(op, s1, l1)?, slice(op, s2, l2)?, slice(op, s3, l3)?);
        let (rows, inp) = last_dim(op, l1)?;
        let out = b.len();
        if w.len() != out * inp || l1.dims().len() != 2 {
            return Err(bad(
                op,
                format!("x {:?}, w {:?}, b {out}", l1.dims(), l2.dims()),
            ));
        }
        let mut y = Vec::with_capacity(rows * out);
        for _ in 0..rows {
            y.extend_from_slice(b);
        }
        matmul(
            &mut y,
            true,
            Mat::rows(x, inp),
            Mat::transposed(w, inp),
            rows,
            out,
            inp,
        );
        if self.relu {
            y.iter_mut().for_each(|v| *v = v.max(0.0));
        }
        Ok((CpuStorage::F32(y), Shape::from((rows, out))))
    }

    /// gz = g (masked by y > 0 after a ReLU); dx = gz W; dW = gz^T x; db = sum_rows gz.
    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        b: &Tensor,
        res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let op = self.name();
        let (rows, inp) = x.dims2()?;
        let out = b.dim(0)?;
        let mut gz = grad.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        if self.relu {
            with_values(op, res, |y| {
                gz.iter_mut().zip(y).for_each(|(g, &y)| {
                    if y <= 0.0 {
                        *g = 0.0
                    }
                });
                Ok(())
            })?;
        }
        let mut db = vec![0f32; out];
        for row in gz.chunks_exact(out) {
            db.iter_mut().zip(row).for_each(|(d, g)| *d += g);
        }
        let mut dx = vec![0f32; rows * inp];
        let mut dw = vec![0f32; out * inp];
        with_values(op, w, |wv| {
            matmul(
                &mut dx,
                false,
                Mat::rows(&gz, out),
                Mat::rows(wv, inp),
                rows,
                inp,
                out,
            );
            Ok(())
        })?;
        with_values(op, x, |xv| {
            matmul(
                &mut dw,
                false,
                Mat::transposed(&gz, out),
                Mat::rows(xv, inp),
                out,
                inp,
                rows,
            );
            Ok(())
        })?;
        let dev = x.device();
        Ok((
            Some(Tensor::from_vec(dx, (rows, inp), dev)?),
            Some(Tensor::from_vec(dw, (out, inp), dev)?),
            Some(Tensor::from_vec(db, out, dev)?),
        ))
    }
}

// ---------------------------------------------------------------------------------------
// LayerNorm

/// LayerNorm over the last dimension: (x - mean) / sqrt(var + eps) * weight + bias.
/// x: [.., d], weight, bias: [d] -> [.., d]
pub fn layer_norm(x: &Tensor, weight: &Tensor, bias: &Tensor, eps: f64) -> Result<Tensor> {
    x.contiguous()?.apply_op3(weight, bias, LayerNormOp { eps })
}

struct LayerNormOp {
    eps: f64,
}

/// Per row: (mean, 1 / sqrt(var + eps)).
fn row_stats(x: &[f32], eps: f64) -> (f32, f32) {
    let d = x.len() as f32;
    let mean = x.iter().sum::<f32>() / d;
    let var = x.iter().map(|&v| (v - mean) * (v - mean)).sum::<f32>() / d;
    (mean, 1.0 / (var + eps as f32).sqrt())
}

impl CustomOp3 for LayerNormOp {
    fn name(&self) -> &'static str {
        "met-layer-norm"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let op = self.name();
        let (x, w, b) = (slice(op, s1, l1)?, slice(op, s2, l2)?, slice(op, s3, l3)?);
        let (_, d) = last_dim(op, l1)?;
        if w.len() != d || b.len() != d {
            return Err(bad(
                op,
                format!("weight/bias of {} for rows of {d}", w.len()),
            ));
        }
        let mut y = vec![0f32; x.len()];
        for (xr, yr) in x.chunks_exact(d).zip(y.chunks_exact_mut(d)) {
            let (mean, inv) = row_stats(xr, self.eps);
            for (((y, &x), &w), &b) in yr.iter_mut().zip(xr).zip(w).zip(b) {
                *y = (x - mean) * inv * w + b;
            }
        }
        Ok((CpuStorage::F32(y), l1.shape().clone()))
    }

    /// With xh = (x - mean) * inv and gw = g * weight, per row:
    /// dx = inv * (gw - mean(gw) - xh * mean(gw * xh)); dweight = sum_rows g * xh;
    /// dbias = sum_rows g.
    fn bwd(
        &self,
        x: &Tensor,
        weight: &Tensor,
        _bias: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let op = self.name();
        let d = x.dim(candle_core::D::Minus1)?;
        let (dx, dw, db) = with_values(op, x, |x| {
            with_values(op, weight, |w| {
                with_values(op, grad, |g| {
                    let mut dx = vec![0f32; x.len()];
                    let (mut dw, mut db) = (vec![0f32; d], vec![0f32; d]);
                    let mut xh = vec![0f32; d];
                    for ((xr, gr), dxr) in x
                        .chunks_exact(d)
                        .zip(g.chunks_exact(d))
                        .zip(dx.chunks_exact_mut(d))
                    {
                        let (mean, inv) = row_stats(xr, self.eps);
                        let (mut s_gw, mut s_gwx) = (0f32, 0f32);
                        for c in 0..d {
                            xh[c] = (xr[c] - mean) * inv;
                            let gw = gr[c] * w[c];
                            s_gw += gw;
                            s_gwx += gw * xh[c];
                            dw[c] += gr[c] * xh[c];
                            db[c] += gr[c];
                        }
                        let (m_gw, m_gwx) = (s_gw / d as f32, s_gwx / d as f32);
                        for c in 0..d {
                            dxr[c] = inv * (gr[c] * w[c] - m_gw - xh[c] * m_gwx);
                        }
                    }
                    Ok((dx, dw, db))
                })
            })
        })?;
        let dev = x.device();
        Ok((
            Some(Tensor::from_vec(dx, x.shape(), dev)?),
            Some(Tensor::from_vec(dw, d, dev)?),
            Some(Tensor::from_vec(db, d, dev)?),
        ))
    }
}

// ---------------------------------------------------------------------------------------
// Softmax

/// Softmax over the last dimension. x: [.., n] -> [.., n]
pub fn softmax(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1(SoftmaxOp)
}

struct SoftmaxOp;

fn softmax_row(x: &[f32], y: &mut [f32]) {
    let max = x.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
    let mut sum = 0f32;
    for (y, &x) in y.iter_mut().zip(x) {
        *y = (x - max).exp();
        sum += *y;
    }
    let inv = 1.0 / sum;
    y.iter_mut().for_each(|y| *y *= inv);
}

impl CustomOp1 for SoftmaxOp {
    fn name(&self) -> &'static str {
        "met-softmax"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = slice(self.name(), s, l)?;
        let (_, n) = last_dim(self.name(), l)?;
        let mut y = vec![0f32; x.len()];
        for (xr, yr) in x.chunks_exact(n).zip(y.chunks_exact_mut(n)) {
            softmax_row(xr, yr);
        }
        Ok((CpuStorage::F32(y), l.shape().clone()))
    }

    /// dx = y * (g - sum(g * y)) per row.
    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad: &Tensor) -> Result<Option<Tensor>> {
        let op = self.name();
        let n = res.dim(candle_core::D::Minus1)?;
        let dx = with_values(op, res, |y| {
            with_values(op, grad, |g| {
                let mut dx = vec![0f32; y.len()];
                for ((yr, gr), dr) in y
                    .chunks_exact(n)
                    .zip(g.chunks_exact(n))
                    .zip(dx.chunks_exact_mut(n))
                {
                    let dot: f32 = yr.iter().zip(gr).map(|(y, g)| y * g).sum();
                    for ((d, &y), &g) in dr.iter_mut().zip(yr).zip(gr) {
                        *d = y * (g - dot);
                    }
                }
                Ok(dx)
            })
        })?;
        Ok(Some(Tensor::from_vec(dx, res.shape(), res.device())?))
    }
}

// ---------------------------------------------------------------------------------------
// Attention over gathered keys

/// Which keys each query sees: `index[r * slots + l]` is the key row of slot l of query row r,
/// `bias[r * slots + l]` is added to its score (0, or `NEG_INF` for an empty slot).
#[derive(Debug, Clone)]
pub struct Gather {
    pub slots: usize,
    pub index: Arc<Vec<u32>>,
    pub bias: Arc<Vec<f32>>,
}

/// Attention of every query over its gathered key slots, per head (SA_t):
/// `y[r, h] = sum_l softmax_l(q[r, h] . k[j_l, h] + bias[r, l]) v[j_l, h]`, `j_l = index[r, l]`.
///
/// q: [R, H, c] (already scaled), k, v: [Rk, H, c] -> y: [R, H, c]
pub fn gathered_attention(q: &Tensor, k: &Tensor, v: &Tensor, g: &Gather) -> Result<Tensor> {
    let (r, h, c) = q.dims3()?;
    let op = GatheredAttention::new(r, h, c, false, g)?;
    q.contiguous()?
        .apply_op3(&k.contiguous()?, &v.contiguous()?, op)
}

/// The same with one key per row shared by every head, which is also the value, and a score
/// offset per query and head (CT: the cluster tokens' queries folded through W_k over the
/// faces, plus the key-bias term q_h . b_k^h):
/// `y[r, h] = sum_l softmax_l(q[r, h] . e[j_l] + offset[r, h] + bias[r, l]) e[j_l]`.
///
/// q: [R, H, c], e: [Rk, c], offset: [R, H, 1] -> y: [R, H, c]
pub fn gathered_attention_shared(
    q: &Tensor,
    e: &Tensor,
    offset: &Tensor,
    g: &Gather,
) -> Result<Tensor> {
    let (r, h, c) = q.dims3()?;
    let op = GatheredAttention::new(r, h, c, true, g)?;
    q.contiguous()?
        .apply_op3(&e.contiguous()?, &offset.contiguous()?, op)
}

struct GatheredAttention {
    heads: usize,
    c: usize,
    /// Keys = values [Rk, c] for every head, and arg 3 is the score offset [R, H].
    shared: bool,
    g: Gather,
}

/// The f32 views of one call: queries, keys, values and the score offsets (shared mode).
struct Views<'a> {
    q: &'a [f32],
    k: &'a [f32],
    v: &'a [f32],
    offset: Option<&'a [f32]>,
}

impl GatheredAttention {
    fn new(rows: usize, heads: usize, c: usize, shared: bool, g: &Gather) -> Result<Self> {
        if g.index.len() != rows * g.slots || g.bias.len() != rows * g.slots {
            return Err(bad(
                "met-gathered-attention",
                "index/bias do not fit the queries",
            ));
        }
        Ok(Self {
            heads,
            c,
            shared,
            g: g.clone(),
        })
    }

    /// Offset of key row j, head h in k / v.
    fn key(&self, j: usize, h: usize) -> usize {
        if self.shared {
            j * self.c
        } else {
            (j * self.heads + h) * self.c
        }
    }

    fn check(&self, x: &Views) -> Result<()> {
        let op = "met-gathered-attention";
        let row = if self.shared {
            self.c
        } else {
            self.heads * self.c
        };
        let rows = x.q.len() / (self.heads * self.c).max(1);
        let rk = x.k.len() / row.max(1);
        if x.k.len() != x.v.len() || x.offset.is_some_and(|o| o.len() != rows * self.heads) {
            return Err(bad(op, "keys, values and offsets do not fit"));
        }
        if self.g.index.iter().any(|&j| j as usize >= rk) {
            return Err(bad(op, "key index out of range"));
        }
        Ok(())
    }

    /// Softmax weights of query row r, head h into `p` (slots long; `scores` is scratch of
    /// the same length).
    fn weights(&self, x: &Views, r: usize, h: usize, scores: &mut [f32], p: &mut [f32]) {
        let (c, s) = (self.c, self.g.slots);
        let qv = &x.q[(r * self.heads + h) * c..][..c];
        let shift = x.offset.map_or(0.0, |o| o[r * self.heads + h]);
        let (index, bias) = (&self.g.index[r * s..][..s], &self.g.bias[r * s..][..s]);
        for ((score, &j), &b) in scores.iter_mut().zip(index).zip(bias) {
            *score = dot(qv, &x.k[self.key(j as usize, h)..][..c]) + shift + b;
        }
        softmax_row(scores, p);
    }

    fn forward(&self, x: &Views) -> Vec<f32> {
        let (h, c, s) = (self.heads, self.c, self.g.slots);
        let rows = x.q.len() / (h * c).max(1);
        let mut y = vec![0f32; x.q.len()];
        let (mut scores, mut p) = (vec![0f32; s], vec![0f32; s]);
        for r in 0..rows {
            for hh in 0..h {
                self.weights(x, r, hh, &mut scores, &mut p);
                let yv = &mut y[(r * h + hh) * c..][..c];
                for (l, &pl) in p.iter().enumerate() {
                    if pl != 0.0 {
                        let j = self.g.index[r * s + l] as usize;
                        axpy(yv, pl, &x.v[self.key(j, hh)..][..c]);
                    }
                }
            }
        }
        y
    }

    /// With p the slot weights and gy the output gradient of (r, h):
    /// dv[j_l] += p_l gy; dp_l = gy . v[j_l]; ds = p * (dp - sum(p dp));
    /// dq = sum_l ds_l k[j_l]; dk[j_l] += ds_l q; doffset = sum_l ds_l.
    /// Returns (dq, dk, dv, doffset); in shared mode dk includes dv.
    fn backward(&self, x: &Views, gy: &[f32]) -> (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>) {
        let (h, c, s) = (self.heads, self.c, self.g.slots);
        let rows = x.q.len() / (h * c).max(1);
        let mut dq = vec![0f32; x.q.len()];
        let mut dk = vec![0f32; x.k.len()];
        let mut dv = if self.shared {
            Vec::new()
        } else {
            vec![0f32; x.v.len()]
        };
        let mut doffset = vec![0f32; if self.shared { rows * h } else { 0 }];
        let (mut p, mut dp) = (vec![0f32; s], vec![0f32; s]);
        for r in 0..rows {
            for hh in 0..h {
                // dp is scratch here, overwritten below.
                self.weights(x, r, hh, &mut dp, &mut p);
                let at = (r * h + hh) * c;
                let g = &gy[at..][..c];
                let mut sum = 0f32;
                for l in 0..s {
                    let o = self.key(self.g.index[r * s + l] as usize, hh);
                    dp[l] = dot(g, &x.v[o..][..c]);
                    sum += p[l] * dp[l];
                    if p[l] != 0.0 {
                        let dv = if self.shared { &mut dk } else { &mut dv };
                        axpy(&mut dv[o..][..c], p[l], g);
                    }
                }
                let mut ds_sum = 0f32;
                for l in 0..s {
                    let ds = p[l] * (dp[l] - sum);
                    ds_sum += ds;
                    if ds != 0.0 {
                        let o = self.key(self.g.index[r * s + l] as usize, hh);
                        axpy(&mut dq[at..][..c], ds, &x.k[o..][..c]);
                        axpy(&mut dk[o..][..c], ds, &x.q[at..][..c]);
                    }
                }
                if self.shared {
                    doffset[r * h + hh] = ds_sum;
                }
            }
        }
        (dq, dk, dv, doffset)
    }
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    // Eight partial sums: the compiler vectorises them.
    let mut acc = [0f32; 8];
    let (ac, bc) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ar, br) = (ac.remainder(), bc.remainder());
    for (x, y) in ac.zip(bc) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    let mut s: f32 = acc.iter().sum();
    for (x, y) in ar.iter().zip(br) {
        s += x * y;
    }
    s
}

/// y += a x
fn axpy(y: &mut [f32], a: f32, x: &[f32]) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

impl CustomOp3 for GatheredAttention {
    fn name(&self) -> &'static str {
        "met-gathered-attention"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let op = self.name();
        let (q, k, a3) = (slice(op, s1, l1)?, slice(op, s2, l2)?, slice(op, s3, l3)?);
        let x = if self.shared {
            Views {
                q,
                k,
                v: k,
                offset: Some(a3),
            }
        } else {
            Views {
                q,
                k,
                v: a3,
                offset: None,
            }
        };
        self.check(&x)?;
        Ok((CpuStorage::F32(self.forward(&x)), l1.shape().clone()))
    }

    fn bwd(
        &self,
        q: &Tensor,
        k: &Tensor,
        a3: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let op = self.name();
        let (dq, dk, dv, doffset) = with_values(op, q, |q| {
            with_values(op, k, |k| {
                with_values(op, a3, |a3| {
                    with_values(op, grad, |gy| {
                        let x = if self.shared {
                            Views {
                                q,
                                k,
                                v: k,
                                offset: Some(a3),
                            }
                        } else {
                            Views {
                                q,
                                k,
                                v: a3,
                                offset: None,
                            }
                        };
                        self.check(&x)?;
                        Ok(self.backward(&x, gy))
                    })
                })
            })
        })?;
        let dev = q.device();
        let d3 = if self.shared { doffset } else { dv };
        Ok((
            Some(Tensor::from_vec(dq, q.shape(), dev)?),
            Some(Tensor::from_vec(dk, k.shape(), dev)?),
            Some(Tensor::from_vec(d3, a3.shape(), dev)?),
        ))
    }
}
