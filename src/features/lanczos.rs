//! Block Lanczos on the shift-invert operator `P (L - sigma I)^-1 P` (see [`super::eigen`]),
//! and a Sylvester-inertia check that no eigenvalue was missed.
//!
//! Why hand-written: faer 0.24's Krylov-Schur (`matrix_free::eigen`) converges on these graphs,
//! but took about 40 ms for a 1000-face mesh (its one-vector reorthogonalisation dominates).
//! Here the Krylov space grows without restarts (at F <= 2412 it stays below ~100 vectors);
//! each new block is orthogonalised against its two predecessors, then once against the whole
//! basis (classical Gram-Schmidt as two matrix products), and a second time only when the
//! first pass cancelled much of it ("twice is enough"). Blocks of one vector converge in the
//! fewest vectors; a single start vector cannot see a repeated eigenvalue's second copy (a
//! symmetric mesh), which [`ShiftInvert::count_below`] detects, and the caller then reruns with
//! blocks of [`MAX_BLOCK`] vectors.

use super::laplacian::Laplacian;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::linalg::matmul::matmul;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::{Accum, Conj, Mat, MatMut, Par, Side};

/// Largest block size (the multiplicity of a repeated eigenvalue it can resolve).
pub const MAX_BLOCK: usize = 4;
/// Convergence: Ritz residual of the operator below this times the Ritz value.
const TOLERANCE: f64 = 1e-10;

/// (L - sigma I)^-1 by a sparse Cholesky factor (AMD ordering), with the null space of L
/// projected out before and after.
pub struct ShiftInvert<'a, 'g> {
    lap: &'a Laplacian<'g>,
    symbolic: SymbolicCholesky<usize>,
    factor: Vec<f64>,
    stack: MemBuffer,
}

impl<'a, 'g> ShiftInvert<'a, 'g> {
    /// None when L - sigma I has no Cholesky factor (sigma must lie below the spectrum).
    pub fn new(lap: &'a Laplacian<'g>, sigma: f64) -> Option<Self> {
        let par = Par::Seq;
        let shifted = lap.shifted_lower(sigma).ok()?;
        // Simplicial: at these sizes supernodes buy nothing, and count_below reads D from the
        // simplicial layout (diagonal first in each column).
        let symbolic = factorize_symbolic_cholesky(
            shifted.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
                ..Default::default()
            },
        )
        .ok()?;
        let mut factor = vec![0.0; symbolic.len_val()];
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
        let stack = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(MAX_BLOCK, par));
        Some(Self {
            lap,
            symbolic,
            factor,
            stack,
        })
    }

    /// block <- P (L - sigma I)^-1 block, in place, for a block already orthogonal to the
    /// null space (the Krylov vectors are); the projection after the solve removes what
    /// rounding amplified there. block: [F, b]
    fn apply(&mut self, mut block: MatMut<'_, f64>, dots: &mut Vec<f64>) {
        LltRef::new(&self.symbolic, &self.factor).solve_in_place_with_conj(
            Conj::No,
            block.rb_mut(),
            Par::Seq,
            MemStack::new(&mut self.stack),
        );
        for j in 0..block.ncols() {
            self.lap.project_out_null(col_mut(block.rb_mut(), j), dots);
        }
    }

    /// The number of eigenvalues of L below tau (Sylvester's law of inertia: the negative
    /// pivots of L - tau I = L D L^T). None when the factorisation breaks down.
    pub fn count_below(&self, tau: f64) -> Option<usize> {
        let par = Par::Seq;
        let shifted = self.lap.shifted_lower(tau).ok()?;
        let mut values = vec![0.0; self.symbolic.len_val()];
        let mut buf = MemBuffer::new(
            self.symbolic
                .factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
        );
        self.symbolic
            .factorize_numeric_ldlt(
                &mut values,
                shifted.as_ref(),
                Side::Lower,
                LdltRegularization::default(),
                par,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .ok()?;
        let SymbolicCholeskyRaw::Simplicial(s) = self.symbolic.raw() else {
            return None;
        };
        let (col_ptr, row_idx) = (s.col_ptr(), s.row_idx());
        let mut negative = 0;
        for (j, &at) in col_ptr.iter().take(self.lap.dim()).enumerate() {
            if row_idx.get(at) != Some(&j) {
                return None; // not the layout we rely on
            }
            let d = values[at];
            if !(d.is_finite() && d != 0.0) {
                return None;
            }
            negative += (d < 0.0) as usize;
        }
        Some(negative)
    }
}

fn col_mut(m: MatMut<'_, f64>, j: usize) -> &mut [f64] {
    m.col_mut(j)
        .try_as_col_major_mut()
        .expect("faer Mat columns are contiguous")
        .as_slice_mut()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Largest Krylov dimension for n faces and c components when k pairs are wanted.
pub fn max_dim(n: usize, c: usize, k: usize, b: usize) -> usize {
    let room = n.saturating_sub(c).saturating_sub(2 * MAX_BLOCK);
    (8 * k).max(160).min(room) / b * b
}

/// The k largest eigenpairs of the operator (Ritz vectors, unit: [F] each, by decreasing
/// Ritz value), from a Krylov space built in blocks of b vectors. None when they do not
/// converge within [`max_dim`] vectors (the caller falls back).
pub fn largest(
    op: &mut ShiftInvert,
    k: usize,
    b: usize,
    start: &mut impl FnMut() -> f64,
) -> Option<Vec<Vec<f64>>> {
    let n = op.lap.dim();
    let m_max = max_dim(n, op.lap.num_components(), k, b);
    if b == 0 || b > MAX_BLOCK || m_max < k + 2 * MAX_BLOCK {
        return None;
    }
    let mut v = Mat::<f64>::zeros(n, m_max + b);
    // h: [m_max + b, m_max], the projection V^T Op V (block tridiagonal up to rounding)
    let mut h = Mat::<f64>::zeros(m_max + b, m_max);
    let mut coeff = Mat::<f64>::zeros(m_max + b, b);
    let mut dots = Vec::new();

    for j in 0..b {
        let c = col_mut(v.as_mut(), j);
        c.iter_mut().for_each(|x| *x = start());
        op.lap.project_out_null(c, &mut dots);
    }
    let mut orth = Orthogonaliser {
        b,
        coeff: &mut coeff,
        lap: op.lap,
        dots: Vec::new(),
    };
    orth.block(&mut v, 0, &mut h, None, start);

    // Check convergence from k + 32 vectors on, every 8 (each check is a dense m x m solve);
    // the reference meshes converge at 56 to 64 vectors for k = 16.
    let first_check = k + 32;
    let mut m = b; // columns of V that form the current orthonormal basis
    while m <= m_max {
        {
            let (left, mut right) = v.as_mut().split_at_col_mut(m);
            let mut w = right.rb_mut().get_mut(.., ..b);
            w.copy_from(left.rb().get(.., m - b..m));
            op.apply(w, &mut dots);
        }
        let mut orth = Orthogonaliser {
            b,
            coeff: &mut coeff,
            lap: op.lap,
            dots: Vec::new(),
        };
        orth.block(&mut v, m, &mut h, Some(m - b), start);
        let due = m >= first_check && (m - first_check) % 8 < b;
        if due || m + b > m_max {
            if let Some(x) = ritz(b, &v, &h, m, k) {
                return Some(x);
            }
        }
        m += b;
    }
    None
}

struct Orthogonaliser<'c, 'a, 'g> {
    b: usize,
    coeff: &'c mut Mat<f64>,
    lap: &'a Laplacian<'g>,
    dots: Vec<f64>,
}

impl Orthogonaliser<'_, '_, '_> {
    /// Orthonormalises V[:, at..at+b] against V[:, ..at] and within itself.
    /// When `column` is Some(c), the coefficients go to h[.., c..c+b] (rows ..at: projection,
    /// rows at..at+b: R). A column that vanishes (the Krylov space became invariant) is
    /// replaced by a fresh start vector orthogonal to everything, with coefficient 0.
    fn block(
        &mut self,
        v: &mut Mat<f64>,
        at: usize,
        h: &mut Mat<f64>,
        column: Option<usize>,
        start: &mut impl FnMut() -> f64,
    ) {
        let b = self.b;
        // plain sqrt(x.x): the vectors are well scaled, and faer's overflow-safe norm_l2
        // cost a fifth of the whole solve
        let norm = |v: &Mat<f64>, j: usize| {
            let c = v.col(at + j).try_as_col_major().unwrap().as_slice();
            dot(c, c).sqrt()
        };
        let norms0: Vec<f64> = (0..b).map(|j| norm(v, j)).collect();
        if at > 0 {
            // the big components lie on the last two blocks (three-term recurrence)
            let local = at.saturating_sub(2 * b);
            self.project(v, local, at, h, column);
            let before: Vec<f64> = (0..b).map(|j| norm(v, j)).collect();
            self.project(v, 0, at, h, column);
            let again = (0..b).any(|j| norm(v, j) < 0.7 * before[j]);
            if again {
                self.project(v, 0, at, h, column);
            }
        }
        for j in 0..b {
            let mut fresh = false;
            loop {
                let (done, mut rest) = v.as_mut().split_at_col_mut(at + j);
                let wj = col_mut(rest.rb_mut(), 0);
                for _ in 0..2 {
                    for p in 0..j {
                        let wp = done.rb().col(at + p).try_as_col_major().unwrap().as_slice();
                        let r = dot(wp, wj);
                        wj.iter_mut().zip(wp).for_each(|(x, y)| *x -= r * y);
                        if let (Some(col), false) = (column, fresh) {
                            h[(at + p, col + j)] += r;
                        }
                    }
                }
                let nrm = dot(wj, wj).sqrt();
                let reference = if fresh { 1.0 } else { norms0[j] };
                if nrm > 1e-10 * reference && nrm > 0.0 {
                    wj.iter_mut().for_each(|x| *x /= nrm);
                    if let (Some(col), false) = (column, fresh) {
                        h[(at + j, col + j)] = nrm;
                    }
                    break;
                }
                // breakdown: restart this column from a new random vector, orthogonal to the
                // basis and the null space; its coefficient in h stays 0
                fresh = true;
                wj.iter_mut().for_each(|x| *x = start());
                self.lap.project_out_null(wj, &mut self.dots);
                for _ in 0..2 {
                    for p in 0..at {
                        let vp = done.rb().col(p).try_as_col_major().unwrap().as_slice();
                        let r = dot(vp, wj);
                        wj.iter_mut().zip(vp).for_each(|(x, y)| *x -= r * y);
                    }
                }
            }
        }
    }

    /// W -= V[:, from..to] (V[:, from..to]^T W) for W = V[:, to..to+b]; coefficients into h.
    fn project(
        &mut self,
        v: &mut Mat<f64>,
        from: usize,
        to: usize,
        h: &mut Mat<f64>,
        column: Option<usize>,
    ) {
        let b = self.b;
        let (left, mut right) = v.as_mut().split_at_col_mut(to);
        let basis = left.rb().get(.., from..);
        let mut w = right.rb_mut().get_mut(.., ..b);
        let mut c = self.coeff.as_mut().get_mut(..to - from, ..);
        matmul(
            c.rb_mut(),
            Accum::Replace,
            basis.transpose(),
            w.rb(),
            1.0,
            Par::Seq,
        );
        matmul(w.rb_mut(), Accum::Add, basis, c.rb(), -1.0, Par::Seq);
        if let Some(col) = column {
            for i in 0..to - from {
                for j in 0..b {
                    h[(from + i, col + j)] += c[(i, j)];
                }
            }
        }
    }
}

/// Ritz pairs of the m-dimensional Krylov basis; Some(k vectors) when all k converged.
fn ritz(b: usize, v: &Mat<f64>, h: &Mat<f64>, m: usize, k: usize) -> Option<Vec<Vec<f64>>> {
    let hm = Mat::<f64>::from_fn(m, m, |i, j| 0.5 * (h[(i, j)] + h[(j, i)]));
    let mut s = faer::diag::Diag::<f64>::zeros(m);
    let mut u = Mat::<f64>::zeros(m, m);
    let mut buf = MemBuffer::new(faer::linalg::evd::self_adjoint_evd_scratch::<f64>(
        m,
        faer::linalg::evd::ComputeEigenvectors::Yes,
        Par::Seq,
        Default::default(),
    ));
    faer::linalg::evd::self_adjoint_evd(
        hm.as_ref(),
        s.as_mut(),
        Some(u.as_mut()),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .ok()?;
    // residual of Ritz pair i: || R_next u[m-b..m, i] ||, R_next = h[m..m+b, m-b..m]
    let wanted: Vec<usize> = (m - k..m).rev().collect();
    for &i in &wanted {
        let theta = s[i];
        let mut res = 0.0;
        for r in 0..b {
            let mut acc = 0.0;
            for c in 0..b {
                acc += h[(m + r, m - b + c)] * u[(m - b + c, i)];
            }
            res += acc * acc;
        }
        if !(theta > 0.0 && res.sqrt() <= TOLERANCE * theta) {
            return None;
        }
    }
    let mut sel = Mat::<f64>::zeros(m, k);
    for (c, &i) in wanted.iter().enumerate() {
        for r in 0..m {
            sel[(r, c)] = u[(r, i)];
        }
    }
    let mut x = Mat::<f64>::zeros(v.nrows(), k);
    matmul(
        x.as_mut(),
        Accum::Replace,
        v.as_ref().get(.., ..m),
        sel.as_ref(),
        1.0,
        Par::Seq,
    );
    Some((0..k).map(|c| x.col_as_slice(c).to_vec()).collect())
}
