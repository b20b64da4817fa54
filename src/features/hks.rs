//! Heat kernel signature (Sun, Ovsjanikov and Guibas 2009) of every face, from the Laplacian
//! eigenpairs prep computes anyway: HKS_t(i) = sum_k exp(-lambda_k t) phi_k(i)^2.
//!
//! Unlike the eigenvectors it needs no sign (each enters squared) and, like them, it does not
//! change when the surface bends without stretching: a body sitting has the HKS of the same
//! body standing, while its coordinates differ. Written here because it is ten lines over the
//! spectrum we already hold; no crate offers it over our face-graph Laplacian.

/// Time scales of the signature: `count` times spaced evenly in log between
/// 4 ln 10 / lambda_max and 4 ln 10 / lambda_min (the paper's choice: from the scale at which
/// the highest kept frequency has decayed by 10^4 to the one at which the lowest has). One
/// time is their geometric mean. No eigenvalues: no times.
pub fn times(eigenvalues: &[f64], count: usize) -> Vec<f64> {
    let lo = eigenvalues.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = eigenvalues.iter().copied().fold(0.0f64, f64::max);
    if count == 0 || !(lo > 0.0 && lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let c = 4.0 * std::f64::consts::LN_10;
    let (t_min, t_max) = (c / hi, c / lo);
    if count == 1 {
        return vec![(t_min * t_max).sqrt()];
    }
    let ratio = (t_max / t_min).ln();
    (0..count)
        .map(|j| t_min * (ratio * j as f64 / (count - 1) as f64).exp())
        .collect()
}

/// hks: [F, count], each column divided by its mean over the faces, so that its values do not
/// depend on the face count (a face-graph eigenvector's entries scale as 1 / sqrt(F)). Like
/// the face-graph Laplacian it comes from, it depends on the connectivity alone: any
/// deformation that keeps the faces' neighbours keeps it. `vectors`: [F, E] row-major unit
/// columns with `eigenvalues.len()` <= E of them real. Every entry is 1 when the mesh has no
/// eigenpair (a mesh of very few faces) or a column sums to zero.
pub fn heat_kernel_signature(
    vectors: &[f64],
    eigenvalues: &[f64],
    faces: usize,
    count: usize,
) -> Vec<f64> {
    let f = faces;
    let e = vectors.len().checked_div(f).unwrap_or(0);
    let ts = times(eigenvalues, count);
    let mut hks = vec![1.0f64; f * count];
    if ts.len() != count {
        return hks;
    }
    for (j, &t) in ts.iter().enumerate() {
        let decay: Vec<f64> = eigenvalues.iter().map(|&l| (-l * t).exp()).collect();
        let column: Vec<f64> = (0..f)
            .map(|i| {
                let row = &vectors[i * e..(i + 1) * e];
                decay.iter().zip(row).map(|(d, x)| d * x * x).sum()
            })
            .collect();
        let mean = column.iter().sum::<f64>() / f as f64;
        if mean > 0.0 && mean.is_finite() {
            for (i, h) in column.iter().enumerate() {
                hks[i * count + j] = h / mean;
            }
        }
    }
    hks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_span_the_spectrum_in_log_steps() {
        let c = 4.0 * std::f64::consts::LN_10;
        let t = times(&[0.01, 0.1, 1.0], 3);
        assert_eq!(t.len(), 3);
        let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-12;
        assert!(
            close(t[0], c) && close(t[1], 10.0 * c) && close(t[2], 100.0 * c),
            "{t:?}"
        );
        assert_eq!(times(&[], 4), Vec::<f64>::new());
        assert_eq!(times(&[0.5], 0), Vec::<f64>::new());
        assert!(close(times(&[0.01, 1.0], 1)[0], 10.0 * c));
    }

    /// Two faces, one eigenpair: the signature is the squared entries (normalised to mean 1)
    /// whatever the sign of the eigenvector.
    #[test]
    fn squared_entries_normalised_and_sign_free() {
        let (v, l) = ([0.6, 0.8], [0.5]);
        let h = heat_kernel_signature(&v, &l, 2, 2);
        let minus = heat_kernel_signature(&[-0.6, -0.8], &l, 2, 2);
        assert_eq!(h, minus);
        // 0.36 and 0.64 over their mean 0.5, at every time (one eigenpair: the decay cancels).
        for j in 0..2 {
            assert!(
                (h[j] - 0.72).abs() < 1e-12 && (h[2 + j] - 1.28).abs() < 1e-12,
                "{h:?}"
            );
        }
        // Two eigenpairs: the higher frequency fades first, so the early time weighs it more.
        let two = heat_kernel_signature(&[0.6, 0.8, 0.8, -0.6], &[0.1, 1.0], 2, 2);
        let (early, late) = (two[0] / two[2], two[1] / two[3]);
        assert!(early > late, "{two:?}");
        // No eigenpair: ones.
        assert_eq!(heat_kernel_signature(&[0.0, 0.0], &[], 2, 2), vec![1.0; 4]);
    }
}
