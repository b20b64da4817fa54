//! The E smallest non-trivial eigenpairs of the normalised dual-graph Laplacian.
//!
//! Sparse path (the normal one): shift-invert block Lanczos ([`super::lanczos`]). The operator
//! is `P (L - sigma I)^-1 P`, with sigma slightly below 0 so L - sigma I is positive definite
//! and has a sparse Cholesky factor (faer, AMD ordering), and P the projector that removes the
//! known null space of L (one vector D^1/2 1_C per component C). The wanted eigenvalues of L
//! (the smallest above 0) become the largest of the operator, and the null space, projected
//! out, cannot take any of the E slots. Eigenvalues are then recomputed as Rayleigh quotients
//! x^T L x on L itself, and every pair is checked by its residual ||L x - lambda x||: a pair
//! that fails the check (or no convergence) sends the mesh to the dense path instead of
//! returning a wrong answer.
//!
//! Dense path: small graphs (where Krylov subspaces would be as large as the graph) and the
//! fallback. Eigen-decomposition of L + 3 sum_c u_c u_c^T, whose null space is moved above the
//! spectrum of L (at most 2).

use super::lanczos;
use super::laplacian::Laplacian;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::{Mat, Par};

/// Graphs with at most this many faces use the dense solver (a few ms there, and the Krylov
/// space would cover a sizeable part of the graph anyway).
pub const DENSE_MAX_FACES: usize = 256;
/// sigma of the shift-invert operator: just below the spectrum [0, 2] of L.
const SHIFT: f64 = -1e-3;
/// Accept an eigenpair only if ||L x - lambda x|| is below this (the Lanczos tolerance gives
/// about 1e-10; this leaves room while still catching a pair that did not converge).
const RESIDUAL_MAX: f64 = 1e-7;

/// Eigenpairs of one Laplacian.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// values: [k] ascending, k = min(E, F - components): the kept non-trivial eigenvalues.
    pub values: Vec<f64>,
    /// vectors: [F, E] row-major, unit columns, each signed so that its largest-magnitude
    /// entry is positive. Columns k..E (a graph with too few faces) are zero.
    pub vectors: Vec<f64>,
    /// Which solver produced them.
    pub solver: Solver,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Solver {
    /// Shift-invert Lanczos with blocks of `block` vectors.
    Sparse {
        block: usize,
    },
    Dense,
}

/// The `count` smallest non-trivial eigenpairs of `lap` (single-threaded).
pub fn smallest_nontrivial(lap: &Laplacian, count: usize) -> crate::Result<Spectrum> {
    let n = lap.dim();
    let k = count.min(n.saturating_sub(lap.num_components()));
    let (values, columns, solver) = if k == 0 {
        (Vec::new(), Vec::new(), Solver::Dense)
    } else if n <= DENSE_MAX_FACES {
        let (v, c) = dense(lap, k)?;
        (v, c, Solver::Dense)
    } else {
        match sparse(lap, k) {
            Some((v, c, block)) => (v, c, Solver::Sparse { block }),
            None => {
                let (v, c) = dense(lap, k)?;
                (v, c, Solver::Dense)
            }
        }
    };
    Ok(finish(n, count, values, columns, solver))
}

/// The dense solver alone (for cross-checks and tests); same output contract.
pub fn dense_smallest_nontrivial(lap: &Laplacian, count: usize) -> crate::Result<Spectrum> {
    let n = lap.dim();
    let k = count.min(n.saturating_sub(lap.num_components()));
    let (values, columns) = if k == 0 {
        (Vec::new(), Vec::new())
    } else {
        dense(lap, k)?
    };
    Ok(finish(n, count, values, columns, Solver::Dense))
}

fn finish(
    n: usize,
    count: usize,
    values: Vec<f64>,
    columns: Vec<Vec<f64>>,
    solver: Solver,
) -> Spectrum {
    let mut vectors = vec![0.0; n * count];
    for (e, mut col) in columns.into_iter().enumerate() {
        canonical_sign(&mut col);
        for (i, x) in col.into_iter().enumerate() {
            vectors[i * count + e] = x;
        }
    }
    Spectrum {
        values,
        vectors,
        solver,
    }
}

/// Flips x so that its largest-magnitude entry (the first one, on ties) is positive.
fn canonical_sign(x: &mut [f64]) {
    let mut best = 0usize;
    for (i, v) in x.iter().enumerate() {
        if v.abs() > x[best].abs() {
            best = i;
        }
    }
    if x.get(best).is_some_and(|&v| v < 0.0) {
        x.iter_mut().for_each(|v| *v = -*v);
    }
}

fn dense(lap: &Laplacian, k: usize) -> crate::Result<(Vec<f64>, Vec<Vec<f64>>)> {
    let n = lap.dim();
    let (s, u) = symmetric_eigen(&lap.dense_deflated(3.0))?;
    let values = s[..k].to_vec();
    let columns = (0..k)
        .map(|j| (0..n).map(|i| u[(i, j)]).collect())
        .collect();
    Ok((values, columns))
}

/// Every eigenvalue of the symmetric matrix `m` ([n, n]), nondecreasing, and the unit
/// eigenvectors as the columns of the second matrix (faer, single-threaded).
pub fn symmetric_eigen(m: &Mat<f64>) -> crate::Result<(Vec<f64>, Mat<f64>)> {
    let n = m.nrows();
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let par = Par::Seq;
    let mut buf = MemBuffer::new(faer::linalg::evd::self_adjoint_evd_scratch::<f64>(
        n,
        faer::linalg::evd::ComputeEigenvectors::Yes,
        par,
        Default::default(),
    ));
    faer::linalg::evd::self_adjoint_evd(
        m.as_ref(),
        s.as_mut(),
        Some(u.as_mut()),
        par,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|e| crate::Error::invalid(format!("dense Laplacian eigensolver failed: {e:?}")))?;
    // faer returns eigenvalues in nondecreasing order.
    Ok(((0..n).map(|j| s[j]).collect(), u))
}

pub static APPLIES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
/// Shift-invert Lanczos; None when the factorisation or the checks fail (-> dense path).
/// Blocks of 1 first; when the inertia count says an eigenvalue was missed (a repeated
/// eigenvalue, seen only once by a single start vector), blocks of [`lanczos::MAX_BLOCK`].
fn sparse(lap: &Laplacian, k: usize) -> Option<(Vec<f64>, Vec<Vec<f64>>, usize)> {
    let mut op = lanczos::ShiftInvert::new(lap, SHIFT)?;
    let mut rng = SplitMix(0x0005_EED0_F3E7);
    for block in [1, lanczos::MAX_BLOCK] {
        let Some(vecs) = lanczos::largest(&mut op, k, block, &mut || rng.uniform()) else {
            continue;
        };
        let Some((values, vectors)) = checked_pairs(lap, vecs) else {
            continue;
        };
        // No eigenvalue of L below our k-th may be missing: below tau (just under the k-th)
        // L has exactly the null space plus the values we found there. Values within delta of
        // the k-th are interchangeable (a repeated eigenvalue split by the cut at k).
        let top = values[k - 1];
        let tau = top - (1e-6 * top).max(1e-9);
        let found = values.iter().filter(|&&l| l < tau).count();
        if op.count_below(tau) == Some(lap.num_components() + found) {
            return Some((values, vectors, block));
        }
    }
    None
}

/// Rayleigh quotients and residual check of the Krylov vectors; pairs sorted ascending.
fn checked_pairs(lap: &Laplacian, vecs: Vec<Vec<f64>>) -> Option<(Vec<f64>, Vec<Vec<f64>>)> {
    let n = lap.dim();
    let mut lx = vec![0.0; n];
    let mut pairs = Vec::with_capacity(vecs.len());
    for mut x in vecs {
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm.is_nan() || norm <= 0.5 {
            return None;
        }
        x.iter_mut().for_each(|v| *v /= norm);
        lap.apply(&x, &mut lx);
        let lambda: f64 = x.iter().zip(&lx).map(|(a, b)| a * b).sum();
        let residual = x
            .iter()
            .zip(&lx)
            .map(|(a, b)| (b - lambda * a).powi(2))
            .sum::<f64>()
            .sqrt();
        if residual.is_nan() || residual > RESIDUAL_MAX || !lambda.is_finite() {
            return None;
        }
        pairs.push((lambda, x));
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    Some(pairs.into_iter().unzip())
}

/// splitmix64: reproducible pseudo-random start vectors for the Krylov solver.
struct SplitMix(u64);

impl SplitMix {
    /// A number in [-1, 1).
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}
