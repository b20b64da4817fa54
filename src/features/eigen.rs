//! The E smallest non-trivial eigenpairs of the normalised dual-graph Laplacian.
//!
//! Sparse path (the normal one): shift-invert Krylov-Schur. The operator is
//! `P (L - sigma I)^-1 P`, with sigma slightly below 0 so L - sigma I is positive definite and
//! has a sparse Cholesky factor (faer, AMD ordering), and P the projector that removes the
//! known null space of L (one vector D^1/2 1_C per component C). The wanted eigenvalues of L
//! (the smallest above 0) become the largest of the operator, which is what faer's partial
//! eigensolver (`matrix_free::eigen::partial_self_adjoint_eigen`) finds, and the null space,
//! projected out, cannot take any of the E slots. Eigenvalues are then recomputed as Rayleigh
//! quotients x^T L x on L itself, and every pair is checked by its residual ||L x - lambda x||:
//! a pair that fails the check sends the mesh to the dense path instead of returning a wrong
//! answer.
//!
//! Dense path: small graphs (where Krylov subspaces would be as large as the graph) and the
//! fallback. Eigen-decomposition of L + 3 sum_c u_c u_c^T, whose null space is moved above the
//! spectrum of L (at most 2).

use super::laplacian::Laplacian;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::matrix_free::eigen::{
    partial_self_adjoint_eigen, partial_self_adjoint_eigen_scratch, PartialEigenParams,
};
use faer::matrix_free::LinOp;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::{Conj, Mat, MatMut, MatRef, Par, Side};

/// Graphs with at most this many faces use the dense solver (a few ms there, and Krylov
/// subspaces of 64 vectors would cover a sizeable part of the space anyway).
pub const DENSE_MAX_FACES: usize = 256;
/// sigma of the shift-invert operator: just below the spectrum [0, 2] of L.
const SHIFT: f64 = -1e-3;
/// Accept an eigenpair only if ||L x - lambda x|| is below this (the Krylov tolerance below
/// gives about 1e-11; this leaves room while still catching a pair that did not converge).
const RESIDUAL_MAX: f64 = 1e-7;
const KRYLOV_TOLERANCE: f64 = 1e-10;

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
    Sparse,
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
            Some((v, c)) => (v, c, Solver::Sparse),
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
    let m = lap.dense_deflated(3.0);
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
    let values = (0..k).map(|j| s[j]).collect();
    let columns = (0..k)
        .map(|j| (0..n).map(|i| u[(i, j)]).collect())
        .collect();
    Ok((values, columns))
}

/// P (L - sigma I)^-1 P as a faer linear operator.
#[derive(Debug)]
struct ShiftInvert<'a, 'g> {
    lap: &'a Laplacian<'g>,
    symbolic: SymbolicCholesky<usize>,
    factor: Vec<f64>,
}

impl LinOp<f64> for ShiftInvert<'_, '_> {
    fn apply_scratch(&self, rhs_ncols: usize, par: Par) -> StackReq {
        self.symbolic.solve_in_place_scratch::<f64>(rhs_ncols, par)
    }
    fn nrows(&self) -> usize {
        self.lap.dim()
    }
    fn ncols(&self) -> usize {
        self.lap.dim()
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        let mut out = out;
        let n = self.lap.dim();
        let mut col = vec![0.0; n];
        let mut dots = Vec::new();
        for j in 0..rhs.ncols() {
            for (i, c) in col.iter_mut().enumerate() {
                *c = rhs[(i, j)];
            }
            self.lap.project_out_null(&mut col, &mut dots);
            for (i, &c) in col.iter().enumerate() {
                out[(i, j)] = c;
            }
        }
        LltRef::new(&self.symbolic, &self.factor).solve_in_place_with_conj(
            Conj::No,
            out.rb_mut(),
            par,
            stack,
        );
        for j in 0..rhs.ncols() {
            for (i, c) in col.iter_mut().enumerate() {
                *c = out[(i, j)];
            }
            self.lap.project_out_null(&mut col, &mut dots);
            for (i, &c) in col.iter().enumerate() {
                out[(i, j)] = c;
            }
        }
    }
    fn conj_apply(
        &self,
        out: MatMut<'_, f64>,
        rhs: MatRef<'_, f64>,
        par: Par,
        stack: &mut MemStack,
    ) {
        // real symmetric: the conjugate is the operator itself
        self.apply(out, rhs, par, stack)
    }
}

use faer::reborrow::ReborrowMut;

/// Shift-invert Krylov-Schur; None when the factorisation or the convergence check fails.
fn sparse(lap: &Laplacian, k: usize) -> Option<(Vec<f64>, Vec<Vec<f64>>)> {
    let n = lap.dim();
    let par = Par::Seq;
    let shifted = lap.shifted_lower(SHIFT).ok()?;
    let symbolic = factorize_symbolic_cholesky(
        shifted.symbolic(),
        Side::Lower,
        SymmetricOrdering::Amd,
        Default::default(),
    )
    .ok()?;
    let mut factor = vec![0.0; symbolic.len_val()];
    {
        let mut buf =
            MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()));
        symbolic
            .factorize_numeric_llt(
                &mut factor,
                shifted.as_ref(),
                Side::Lower,
                LltRegularization::default(),
                par,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .ok()?;
    }
    let op = ShiftInvert {
        lap,
        symbolic,
        factor,
    };

    // Deterministic start vector (a fixed pseudo-random sequence), null space removed.
    let mut v0 = start_vector(n);
    lap.project_out_null(&mut v0, &mut Vec::new());
    let v0 = faer::Col::<f64>::from_fn(n, |i| v0[i]);

    for params in [
        PartialEigenParams {
            min_dim: (k + 16).max(32),
            max_dim: (2 * k + 32).max(64),
            max_restarts: 100,
            ..Default::default()
        },
        PartialEigenParams {
            min_dim: (2 * k + 16).max(48),
            max_dim: (4 * k + 64).max(128),
            max_restarts: 1000,
            ..Default::default()
        },
    ] {
        if params.max_dim >= n {
            return None;
        }
        let mut vecs = Mat::<f64>::zeros(n, k);
        let mut vals = vec![0.0; k];
        let mut buf = MemBuffer::new(partial_self_adjoint_eigen_scratch(&op, k, par, params));
        let info = partial_self_adjoint_eigen(
            vecs.as_mut(),
            &mut vals,
            &op,
            v0.as_ref(),
            KRYLOV_TOLERANCE,
            par,
            MemStack::new(&mut buf),
            params,
        );
        if info.n_converged_eigen < k {
            continue;
        }
        if let Some(pairs) = checked_pairs(lap, &vecs, k) {
            return Some(pairs);
        }
    }
    None
}

/// Rayleigh quotients and residual check of the Krylov vectors; pairs sorted ascending.
fn checked_pairs(lap: &Laplacian, vecs: &Mat<f64>, k: usize) -> Option<(Vec<f64>, Vec<Vec<f64>>)> {
    let n = lap.dim();
    let mut lx = vec![0.0; n];
    let mut pairs = Vec::with_capacity(k);
    for j in 0..k {
        let mut x: Vec<f64> = (0..n).map(|i| vecs[(i, j)]).collect();
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(norm > 0.5) {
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
        if !(residual <= RESIDUAL_MAX) || !lambda.is_finite() {
            return None;
        }
        pairs.push((lambda, x));
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    Some(pairs.into_iter().unzip())
}

/// n numbers in (-1, 1) from splitmix64: a reproducible start vector for the Krylov solver.
fn start_vector(n: usize) -> Vec<f64> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    (0..n)
        .map(|_| {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
        .collect()
}
