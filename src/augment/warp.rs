//! `met train --warp W`: a random smooth bend of the whole mesh, for shapes whose parts sit
//! elsewhere than in the training set (people in other poses, chairs with other proportions).
//!
//! v -> v + sum_c a_c sin(w_c . v + phi_c) over [`COMPONENTS`] plane waves, each with a random
//! direction and wave number |w_c| in [`MIN_WAVE`, `MAX_WAVE`] (coordinates are standardised
//! to [-1, 1], so these are bends over the whole height down to a limb's length), a random
//! unit displacement direction and amplitude |a_c| = W / |w_c|: each wave strains the mesh by
//! at most W, so a small W keeps the map one-to-one. The normal of each warped face is that of
//! its warped triangle, on the side the original normal was. The Laplacian eigenvectors (of
//! the mesh's connectivity and shape, not its pose) are left as they are.

use crate::bundle::Bundle;
use rand::Rng;

/// Plane waves per warp.
pub const COMPONENTS: usize = 3;
/// Wave numbers, radians per standardised unit: a wavelength of 4 (twice the mesh's extent)
/// down to 1 (half of it).
pub const MIN_WAVE: f32 = std::f32::consts::FRAC_PI_2;
pub const MAX_WAVE: f32 = 2.0 * std::f32::consts::PI;

/// One plane wave of the displacement field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wave {
    /// Wave vector (radians per unit).
    pub k: [f32; 3],
    pub phase: f32,
    /// Displacement at the crest.
    pub amplitude: [f32; 3],
}

impl Wave {
    /// A random wave whose strain is at most `strain`.
    pub fn random(strain: f32, rng: &mut impl Rng) -> Self {
        let wave_number = rng.random_range(MIN_WAVE..=MAX_WAVE);
        let k = unit(rng).map(|x| x * wave_number);
        let phase = rng.random_range(0.0..std::f32::consts::TAU);
        let amplitude = unit(rng).map(|x| x * strain / wave_number);
        Self {
            k,
            phase,
            amplitude,
        }
    }

    fn displacement(&self, v: [f32; 3]) -> [f32; 3] {
        let s = (self.k[0] * v[0] + self.k[1] * v[1] + self.k[2] * v[2] + self.phase).sin();
        self.amplitude.map(|a| a * s)
    }
}

/// A uniform random unit vector: a uniform point of the unit ball, normalised.
fn unit(rng: &mut impl Rng) -> [f32; 3] {
    loop {
        let v: [f32; 3] = [0; 3].map(|_| rng.random_range(-1.0f32..=1.0));
        let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        if (1e-4..=1.0).contains(&len2) {
            return v.map(|x| x / len2.sqrt());
        }
    }
}

/// [`COMPONENTS`] random waves of strain at most `strain` each, applied to `bundle`.
pub fn random_warp(bundle: &mut Bundle, strain: f32, rng: &mut impl Rng) {
    let waves: Vec<Wave> = (0..COMPONENTS).map(|_| Wave::random(strain, rng)).collect();
    warp(bundle, &waves);
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn face_normal(p: &[[f32; 3]; 3]) -> [f32; 3] {
    let e = |i: usize| [0, 1, 2].map(|k| p[i][k] - p[0][k]);
    cross(e(1), e(2))
}

/// Displace every vertex of the real rows by the sum of `waves`; each face's normal becomes
/// its warped triangle's (kept where the warped triangle is degenerate).
pub fn warp(bundle: &mut Bundle, waves: &[Wave]) {
    if waves.is_empty() {
        return;
    }
    let (d, f) = (bundle.feature_dim(), bundle.meta.num_faces.min(bundle.n));
    move_corners(&mut bundle.features, d, f, |_, _, p| {
        waves.iter().fold(p, |q, w| {
            let dp = w.displacement(p);
            [q[0] + dp[0], q[1] + dp[1], q[2] + dp[2]]
        })
    });
}

/// Move every corner of the first `faces` feature rows (`dim` columns each) to
/// `moved(face, corner, position)`; each row's normal (columns 9..12) becomes its moved
/// triangle's unit normal, on the side the stored normal was (kept where the moved triangle is
/// degenerate). Shared by [`warp`] and [`super::jitter`].
pub(super) fn move_corners(
    features: &mut [f32],
    dim: usize,
    faces: usize,
    mut moved: impl FnMut(usize, usize, [f32; 3]) -> [f32; 3],
) {
    for (i, row) in features.chunks_exact_mut(dim).take(faces).enumerate() {
        let before: [[f32; 3]; 3] = [0, 1, 2].map(|v| [0, 1, 2].map(|k| row[3 * v + k]));
        let after = [0, 1, 2].map(|c| moved(i, c, before[c]));
        for (v, p) in after.iter().enumerate() {
            row[3 * v..3 * v + 3].copy_from_slice(p);
        }
        let n = face_normal(&after);
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len > 0.0 {
            // The side of the stored normal: the rows' vertex order need not be the normal's.
            let side = face_normal(&before);
            let old = &row[9..12];
            let agrees = side[0] * old[0] + side[1] * old[1] + side[2] * old[2] >= 0.0;
            let s = if agrees { 1.0 } else { -1.0 } / len;
            row[9..12].copy_from_slice(&n.map(|x| x * s));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_wave_strains_at_most_its_bound() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let w = Wave::random(0.2, &mut rng);
            let kn = (w.k.iter().map(|x| x * x).sum::<f32>()).sqrt();
            let an = (w.amplitude.iter().map(|x| x * x).sum::<f32>()).sqrt();
            assert!((MIN_WAVE - 1e-4..=MAX_WAVE + 1e-4).contains(&kn), "{kn}");
            // |d(displacement)/dv| <= |a| |k| = strain
            assert!((an * kn - 0.2).abs() < 1e-5, "{}", an * kn);
        }
    }

    #[test]
    fn no_wave_changes_nothing_and_a_uniform_shift_keeps_normals() {
        let mut b = crate::bundle::tests::strip_bundle();
        // Normals of the rows' own triangles (the strip's rows hold arbitrary numbers).
        let d = b.feature_dim();
        for row in b.features.chunks_exact_mut(d).take(2) {
            let p: [[f32; 3]; 3] = [0, 1, 2].map(|v| [0, 1, 2].map(|k| row[3 * v + k]));
            let n = face_normal(&p);
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            row[9..12].copy_from_slice(&n.map(|x| -x / len));
        }
        let orig = b.clone();
        warp(&mut b, &[]);
        assert_eq!(b.features, orig.features);
        // k = 0: every vertex moves by amplitude * sin(phase), the faces do not turn.
        let shift = Wave {
            k: [0.0; 3],
            phase: std::f32::consts::FRAC_PI_2,
            amplitude: [0.1, -0.2, 0.3],
        };
        warp(&mut b, &[shift]);
        for (r, o) in b.features.chunks(d).zip(orig.features.chunks(d)).take(2) {
            for v in 0..3 {
                for k in 0..3 {
                    let want = o[3 * v + k] + shift.amplitude[k];
                    assert!((r[3 * v + k] - want).abs() < 1e-6);
                }
            }
            for k in 9..12 {
                assert!(
                    (r[k] - o[k]).abs() < 1e-5,
                    "normal {k}: {} vs {}",
                    r[k],
                    o[k]
                );
            }
        }
    }
}
