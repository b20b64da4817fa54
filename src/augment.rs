//! Training-time augmentation of a bundle's feature rows (DESIGN.md section 6), from a seeded
//! Rust RNG so that runs and resumes are reproducible (candle's CPU RNG cannot be seeded).
//!
//! Feature row layout: v1 v2 v3 (columns 0..9), unit normal (9..12), E eigenvectors
//! (12..12 + E), then any heat kernel signature columns, which no augmentation changes (they
//! have no sign and do not move with the mesh).
//! A random rotation R ([`Rotation`]: none, about the up axis y, or uniform over SO(3)), an
//! isotropic scale s and a translation t map every vertex v -> s R v + t; the normal of the
//! transformed triangle is R n (scale and translation do not change a unit normal). Each
//! eigenvector column is negated with probability 1/2 (eigenvectors are only defined up to
//! sign). Padding rows are left zero.

use crate::bundle::Bundle;
use crate::orient::TO_Y_UP;
use rand::Rng;

pub mod jitter;
pub mod warp;

/// Which random rotation training applies to each mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Rotation {
    /// No rotation: the meshes keep the heading they were prepared in.
    None,
    /// A uniform angle about the up axis (y): for consistently oriented sets (COSEG), where
    /// the up direction carries meaning but the heading should not.
    #[default]
    Up,
    /// One of the six signed coordinate axes as up, then a uniform heading about it: for sets
    /// whose files mix up conventions (y-up, z-up, x-up scans), as human_seg does.
    Axes,
    /// Uniform over SO(3): for sets whose meshes come in any orientation.
    So3,
}

// Runs written before `Rotation` existed stored `rotate: true|false` (true was uniform SO(3)).
impl<'de> serde::Deserialize<'de> for Rotation {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(untagged)]
        enum Stored {
            Old(bool),
            New(String),
        }
        match Stored::deserialize(d)? {
            Stored::Old(true) => Ok(Rotation::So3),
            Stored::Old(false) => Ok(Rotation::None),
            Stored::New(s) => match s.as_str() {
                "none" => Ok(Rotation::None),
                "up" => Ok(Rotation::Up),
                "so3" => Ok(Rotation::So3),
                "axes" => Ok(Rotation::Axes),
                other => Err(serde::de::Error::custom(format!(
                    "unknown rotation `{other}` (none, up, axes, so3)"
                ))),
            },
        }
    }
}

/// Ranges of the random transform.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AugmentSettings {
    /// Scale drawn uniformly from [min_scale, max_scale].
    pub min_scale: f32,
    pub max_scale: f32,
    /// Each translation coordinate drawn uniformly from [-translate, translate].
    pub translate: f32,
    pub rotate: Rotation,
    pub flip_eigenvectors: bool,
    /// After the rest, each axis scaled by its own factor, uniform in [1 - stretch,
    /// 1 + stretch] (0: none): other body and object proportions than the data set's.
    #[serde(default)]
    pub stretch: f32,
    /// Last, a random smooth bend whose plane waves each strain the mesh by at most this
    /// (0: none; [`warp`]): parts placed otherwise than in the data set (other poses).
    #[serde(default)]
    pub warp: f32,
    /// Then the up axis tilted to a direction drawn uniformly from the cap of
    /// directions within this many degrees of it (0: none): meshes that do not stand exactly
    /// on an axis, and a model that leans less on the exact vertical.
    #[serde(default)]
    pub tilt: f32,
    /// After the bend, every vertex moved by Gaussian noise of this many mean edge lengths
    /// per coordinate (0: none; [`jitter`]): other tessellations and surface noise.
    #[serde(default)]
    pub jitter: f32,
    /// Last of all, each mesh mirrored ([`mirror`], x -> -x) with probability 1/2: the mirror
    /// image of a chair, a vase or a body holds the same parts. For a shape that is nearly its
    /// own mirror image this is nearly another turn about the up axis, so it adds little there
    /// (results/human_seg/mirror_geo_hks_validation.txt).
    #[serde(default)]
    pub mirror: bool,
}

impl Default for AugmentSettings {
    fn default() -> Self {
        Self {
            min_scale: 0.8,
            max_scale: 1.2,
            translate: 0.1,
            rotate: Rotation::default(),
            flip_eigenvectors: true,
            stretch: 0.0,
            warp: 0.0,
            tilt: 0.0,
            jitter: 0.0,
            mirror: false,
        }
    }
}

impl AugmentSettings {
    /// Nothing changes a mesh.
    pub fn is_identity(&self) -> bool {
        self.rotate == Rotation::None
            && self.min_scale == 1.0
            && self.max_scale == 1.0
            && self.translate == 0.0
            && !self.flip_eigenvectors
            && self.stretch == 0.0
            && self.warp == 0.0
            && self.tilt == 0.0
            && self.jitter == 0.0
            && !self.mirror
    }
}

fn matmul(a: &[[f32; 3]; 3], b: &[[f32; 3]; 3]) -> [[f32; 3]; 3] {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

/// Rotation by `angle` radians about the y axis (row-major).
pub fn rotation_about_y(angle: f64) -> [[f32; 3]; 3] {
    let (s, c) = angle.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]].map(|r| r.map(|v| v as f32))
}

/// A uniformly distributed rotation matrix (row-major), from a uniform unit quaternion
/// (Shoemake, "Uniform random rotations", Graphics Gems III).
pub fn random_rotation(rng: &mut impl Rng) -> [[f32; 3]; 3] {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let (w, x, y, z) = (
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    );
    let m = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    m.map(|r| r.map(|v| v as f32))
}

/// m v for a row-major 3 x 3 matrix.
pub fn apply(m: &[[f32; 3]; 3], v: &[f32]) -> [f32; 3] {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

/// Augment the real feature rows of `bundle` in place.
pub fn augment(bundle: &mut Bundle, settings: &AugmentSettings, rng: &mut impl Rng) {
    let e = bundle.meta.eigenvectors;
    let rot = match settings.rotate {
        Rotation::So3 => random_rotation(rng),
        Rotation::Up => rotation_about_y(rng.random_range(0.0..std::f64::consts::TAU)),
        Rotation::Axes => {
            let heading = rotation_about_y(rng.random_range(0.0..std::f64::consts::TAU));
            matmul(&TO_Y_UP[rng.random_range(0..6)], &heading)
        }
        Rotation::None => rotation_about_y(0.0),
    };
    let scale = if settings.max_scale > settings.min_scale {
        rng.random_range(settings.min_scale..=settings.max_scale)
    } else {
        settings.min_scale
    };
    let t = settings.translate.abs();
    let shift: [f32; 3] = if t > 0.0 {
        [0; 3].map(|_| rng.random_range(-t..=t))
    } else {
        [0.0; 3]
    };
    let signs: Vec<f32> = (0..e)
        .map(|_| {
            if settings.flip_eigenvectors && rng.random_bool(0.5) {
                -1.0
            } else {
                1.0
            }
        })
        .collect();
    transform(bundle, &rot, scale, shift, &signs);
    // Drawn last, and only when asked for, so that runs without it keep their random stream.
    if settings.stretch > 0.0 {
        let s = settings.stretch;
        stretch(bundle, [0; 3].map(|_| rng.random_range(1.0 - s..=1.0 + s)));
    }
    if settings.warp > 0.0 {
        warp::random_warp(bundle, settings.warp, rng);
    }
    if settings.jitter > 0.0 {
        jitter::random_jitter(bundle, settings.jitter, rng);
    }
    if settings.tilt > 0.0 {
        rotate(bundle, &random_tilt(settings.tilt, rng));
    }
    if settings.mirror && rng.random_bool(0.5) {
        mirror(bundle);
    }
}

/// A rotation that takes the up axis (y) to a direction drawn uniformly (by solid angle) from
/// the cap within `max_degrees` of it: cos of the tilt uniform in [cos max, 1], the tilt's
/// azimuth uniform.
pub fn random_tilt(max_degrees: f32, rng: &mut impl Rng) -> [[f32; 3]; 3] {
    let cos_max = (max_degrees as f64).to_radians().cos();
    let cos_a = rng.random_range(cos_max..=1.0);
    let azimuth = rng.random_range(0.0..std::f64::consts::TAU);
    rotation_about_horizontal(azimuth, cos_a.acos())
}

/// Rotation by `angle` radians about the horizontal unit axis (cos azimuth, 0, sin azimuth)
/// (Rodrigues' formula, row-major).
pub fn rotation_about_horizontal(azimuth: f64, angle: f64) -> [[f32; 3]; 3] {
    let (ux, uz) = (azimuth.cos(), azimuth.sin());
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [c + ux * ux * t, -uz * s, ux * uz * t],
        [uz * s, c, -ux * s],
        [ux * uz * t, ux * s, c + uz * uz * t],
    ]
    .map(|r| r.map(|v| v as f32))
}

/// v -> (f0 vx, f1 vy, f2 vz) for every vertex of the real rows; the normal of the stretched
/// triangle is (nx / f0, ny / f1, nz / f2), normalised.
pub fn stretch(bundle: &mut Bundle, factors: [f32; 3]) {
    let d = bundle.feature_dim();
    let f = bundle.meta.num_faces.min(bundle.n);
    for row in bundle.features.chunks_exact_mut(d).take(f) {
        for v in 0..3 {
            for k in 0..3 {
                row[3 * v + k] *= factors[k];
            }
        }
        let n = [0, 1, 2].map(|k| row[9 + k] / factors[k]);
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len > 0.0 {
            row[9..12].copy_from_slice(&n.map(|x| x / len));
        }
    }
}

/// Turn the real feature rows of `bundle` by `angle` radians about the up axis (y): the check
/// that a model ignores heading (`met eval --turn`).
pub fn turn_about_up(bundle: &mut Bundle, angle: f64) {
    rotate(bundle, &rotation_about_y(angle));
}

/// Turn the real feature rows of `bundle` by `rot` (row-major, a proper rotation).
pub fn rotate(bundle: &mut Bundle, rot: &[[f32; 3]; 3]) {
    let e = bundle.meta.eigenvectors;
    transform(bundle, rot, 1.0, [0.0; 3], &vec![1.0; e]);
}

/// Multiply eigenvector column j of the real feature rows of `bundle` by `signs[j]` (`signs`:
/// [E]; the columns after them, a heat kernel signature, have no sign to flip).
pub fn flip_eigenvectors(bundle: &mut Bundle, signs: &[f32]) {
    transform(bundle, &rotation_about_y(0.0), 1.0, [0.0; 3], signs);
}

/// Mirror the real feature rows of `bundle` in the plane x = 0 (x -> -x for every vertex and
/// normal), listing each face's vertices in the other order so that they still wind counter-
/// clockwise about the mirrored normal: the mesh's mirror image, as a file of it would be
/// prepared. The Laplacian eigenvectors and the signature, intrinsic, are left as they are.
pub fn mirror(bundle: &mut Bundle) {
    let e = bundle.meta.eigenvectors;
    let reflection = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    transform(bundle, &reflection, 1.0, [0.0; 3], &vec![1.0; e]);
    let d = bundle.feature_dim();
    let f = bundle.meta.num_faces.min(bundle.n);
    for row in bundle.features.chunks_exact_mut(d).take(f) {
        // (v0, v1, v2) -> (v0, v2, v1)
        let (v1, v2) = row[3..9].split_at_mut(3);
        v1.swap_with_slice(v2);
    }
}

/// A copy of `bundle` turned by `rot`.
pub fn turned(bundle: &Bundle, rot: &[[f32; 3]; 3]) -> Bundle {
    let mut b = bundle.clone();
    rotate(&mut b, rot);
    b
}

/// v -> scale * rot v + shift for every vertex, n -> rot n (`rot` a rotation, or a reflection for
/// [`mirror`]), eigenvector column j times signs[j]
/// (`signs`: [E]; the columns after them are left as they are).
fn transform(bundle: &mut Bundle, rot: &[[f32; 3]; 3], scale: f32, shift: [f32; 3], signs: &[f32]) {
    let d = bundle.feature_dim();
    let f = bundle.meta.num_faces.min(bundle.n);
    for row in bundle.features.chunks_exact_mut(d).take(f) {
        for v in 0..3 {
            let p = apply(rot, &row[3 * v..3 * v + 3]);
            for k in 0..3 {
                row[3 * v + k] = scale * p[k] + shift[k];
            }
        }
        let n = apply(rot, &row[9..12]);
        row[9..12].copy_from_slice(&n);
        for (x, s) in row[12..].iter_mut().zip(signs) {
            *x *= s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }

    fn unit_normal(r: &[f32]) -> [f32; 3] {
        let sub = |i: usize, j: usize| [0, 1, 2].map(|k| r[3 * i + k] - r[3 * j + k]);
        let n = cross(sub(1, 0), sub(2, 0));
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        n.map(|x| x / l)
    }

    /// A bundle of random triangles with consistent normals and random eigenvector columns.
    fn random_bundle(rng: &mut impl Rng) -> Bundle {
        let mut b = crate::bundle::tests::strip_bundle();
        let d = b.feature_dim();
        for row in b.features.chunks_exact_mut(d).take(2) {
            for x in row[..9].iter_mut() {
                *x = rng.random_range(-1.0..1.0);
            }
            let n = unit_normal(row);
            row[9..12].copy_from_slice(&n);
            for x in row[12..].iter_mut() {
                *x = rng.random_range(0.1..1.0);
            }
        }
        b
    }

    #[test]
    fn rotation_is_orthonormal_with_det_one() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for _ in 0..100 {
            let m = random_rotation(&mut rng);
            for i in 0..3 {
                for j in 0..3 {
                    let dot: f32 = (0..3).map(|k| m[i][k] * m[j][k]).sum();
                    assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-5);
                }
            }
            let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
            assert!((det - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn normals_stay_unit_and_consistent_and_eigen_signs_flip() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut flipped = [false, false];
        let mut kept = [false, false];
        for _ in 0..50 {
            let orig = random_bundle(&mut rng);
            let mut b = orig.clone();
            augment(&mut b, &AugmentSettings::default(), &mut rng);
            let d = b.feature_dim();
            for (row, old) in b
                .features
                .chunks_exact(d)
                .zip(orig.features.chunks_exact(d))
                .take(2)
            {
                let n = &row[9..12];
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                assert!((len - 1.0).abs() < 1e-4, "normal length {len}");
                let want = unit_normal(row);
                for k in 0..3 {
                    assert!((n[k] - want[k]).abs() < 1e-3, "{n:?} vs {want:?}");
                }
                for j in 0..2 {
                    assert_eq!(row[12 + j].abs(), old[12 + j].abs());
                    flipped[j] |= row[12 + j] == -old[12 + j];
                    kept[j] |= row[12 + j] == old[12 + j];
                }
                assert_ne!(&row[..9], &old[..9]);
            }
            // Padding rows stay zero.
            assert!(b.features[2 * d..].iter().all(|&x| x == 0.0));
        }
        assert_eq!(flipped, [true, true]);
        assert_eq!(kept, [true, true]);
    }

    #[test]
    fn up_rotation_keeps_the_up_axis() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let orig = random_bundle(&mut rng);
        let settings = AugmentSettings {
            rotate: Rotation::Up,
            min_scale: 1.0,
            max_scale: 1.0,
            translate: 0.0,
            flip_eigenvectors: false,
            stretch: 0.0,
            warp: 0.0,
            tilt: 0.0,
            jitter: 0.0,
            mirror: false,
        };
        let mut turned = 0;
        for _ in 0..20 {
            let mut b = orig.clone();
            augment(&mut b, &settings, &mut rng);
            let d = b.feature_dim();
            for (row, old) in b
                .features
                .chunks_exact(d)
                .zip(orig.features.chunks_exact(d))
                .take(2)
            {
                for v in 0..4 {
                    // y (and the normal's y) unchanged; the horizontal length unchanged.
                    assert!((row[3 * v + 1] - old[3 * v + 1]).abs() < 1e-6);
                    let h = |r: &[f32]| (r[3 * v].powi(2) + r[3 * v + 2].powi(2)).sqrt();
                    assert!((h(row) - h(old)).abs() < 1e-5);
                }
                turned += (row[0] - old[0]).abs().gt(&1e-3) as usize;
            }
        }
        assert!(turned > 30, "only {turned} of 40 rows turned");
    }

    #[test]
    fn axis_rotations_are_proper_and_reach_every_axis() {
        for (i, m) in TO_Y_UP.iter().enumerate() {
            let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
            assert_eq!(det, 1.0, "matrix {i}");
        }
        let ups: Vec<[f32; 3]> = TO_Y_UP.iter().map(|m| apply(m, &[0.0, 1.0, 0.0])).collect();
        let want = [
            [0., 1., 0.],
            [0., -1., 0.],
            [1., 0., 0.],
            [-1., 0., 0.],
            [0., 0., 1.],
            [0., 0., -1.],
        ];
        assert_eq!(ups, want);
    }

    #[test]
    fn tilts_are_proper_rotations_within_the_cap() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut widest = 0.0f64;
        for _ in 0..500 {
            let m = random_tilt(30.0, &mut rng);
            let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
            assert!((det - 1.0).abs() < 1e-5);
            let up = apply(&m, &[0.0, 1.0, 0.0]);
            assert!((up.iter().map(|x| x * x).sum::<f32>() - 1.0).abs() < 1e-5);
            let degrees = (up[1] as f64).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(degrees <= 30.0 + 1e-3, "tilted {degrees} degrees");
            widest = widest.max(degrees);
        }
        assert!(widest > 25.0, "never tilted past {widest} degrees");
        // A quarter turn about +x takes y to +z.
        let m = rotation_about_horizontal(0.0, std::f64::consts::FRAC_PI_2);
        let up = apply(&m, &[0.0, 1.0, 0.0]);
        assert!((up[2] - 1.0).abs() < 1e-6 && up[0].abs() < 1e-6, "{up:?}");
    }

    #[test]
    fn old_runs_read_rotate_bool() {
        let r: Rotation = serde_json::from_str("true").unwrap();
        assert_eq!(r, Rotation::So3);
        let r: Rotation = serde_json::from_str("false").unwrap();
        assert_eq!(r, Rotation::None);
        let r: Rotation = serde_json::from_str("\"up\"").unwrap();
        assert_eq!(r, Rotation::Up);
        assert_eq!(serde_json::to_string(&Rotation::So3).unwrap(), "\"so3\"");
    }

    /// Heat kernel signature columns (after the eigenvectors) keep their values: they have no
    /// sign and do not move with the mesh.
    #[test]
    fn signature_columns_are_left_alone() {
        let mut b0 = crate::bundle::tests::strip_bundle();
        b0.meta.hks = 2;
        let d = b0.feature_dim();
        b0.features = (0..b0.n * d)
            .map(|i| {
                if i < 2 * d {
                    (i as f32 * 0.37).sin()
                } else {
                    0.0
                }
            })
            .collect();
        let settings = AugmentSettings {
            rotate: Rotation::So3,
            stretch: 0.2,
            tilt: 20.0,
            ..AugmentSettings::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut flipped = false;
        for _ in 0..10 {
            let mut b = b0.clone();
            augment(&mut b, &settings, &mut rng);
            for (row, old) in b.features.chunks_exact(d).zip(b0.features.chunks_exact(d)) {
                assert_eq!(row[14..], old[14..]);
                flipped |= row[12] == -old[12] && old[12] != 0.0;
            }
        }
        assert!(flipped, "no eigenvector column was flipped");
    }

    #[test]
    fn same_seed_same_augmentation() {
        let b0 = crate::bundle::tests::strip_bundle();
        let run = |seed| {
            let mut b = b0.clone();
            augment(
                &mut b,
                &AugmentSettings::default(),
                &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed),
            );
            b.features
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }
}
