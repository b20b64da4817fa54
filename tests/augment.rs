//! Training augmentation on a real prepared mesh: one rigid motion and one isotropic scale for
//! the whole mesh (a per-face transform fails these), normals that follow the faces, and
//! eigenvector columns kept or negated whole.

mod common;

use met::augment::{augment, AugmentSettings, Rotation};
use met::bundle::Bundle;
use rand::SeedableRng;

/// A COSEG chair of the fixtures as `met prep` prepares it.
fn chair() -> Bundle {
    let root = common::fixture("meshcnn/coseg_chairs");
    let ds = met::dataset::Dataset::open(&root).unwrap();
    let item = ds.items.iter().find(|i| i.stem == "0001").unwrap();
    let settings = met::prep::PrepSettings::default();
    met::prep::prepare_item(&ds, item, &settings)
        .unwrap()
        .bundle
}

/// corners: [F][3] the three corners of every real face (feature columns 0..9).
fn corners(b: &Bundle) -> Vec<[[f32; 3]; 3]> {
    let d = b.feature_dim();
    b.features
        .chunks_exact(d)
        .take(b.num_faces())
        .map(|r| [0, 1, 2].map(|v| [0, 1, 2].map(|k| r[3 * v + k])))
        .collect()
}

fn dist(p: [f32; 3], q: [f32; 3]) -> f64 {
    (0..3)
        .map(|k| (p[k] as f64 - q[k] as f64).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn augmentation_is_one_rigid_motion_and_scale() {
    let orig = chair();
    let (f, k) = (orig.num_faces(), orig.k);
    let before = corners(&orig);
    // Corner pairs of neighbouring faces that are the same vertex.
    let mut shared = Vec::new();
    for i in 0..f {
        for &j in orig.neighbors[i * k..(i + 1) * k]
            .iter()
            .filter(|&&j| j >= 0)
        {
            for a in 0..3 {
                for c in 0..3 {
                    if before[i][a] == before[j as usize][c] {
                        shared.push((i, a, j as usize, c));
                    }
                }
            }
        }
    }
    // Every neighbour shares an edge: two corners per (face, neighbour) pair.
    let pairs = orig.neighbors[..f * k].iter().filter(|&&j| j >= 0).count();
    assert_eq!(shared.len(), 2 * pairs);

    for rotate in [Rotation::None, Rotation::Up, Rotation::Axes, Rotation::So3] {
        let settings = AugmentSettings {
            rotate,
            ..AugmentSettings::default()
        };
        let mut scales = Vec::new();
        for seed in 0..8 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut b = orig.clone();
            augment(&mut b, &settings, &mut rng);
            let after = corners(&b);
            for &(i, a, j, c) in &shared {
                assert_eq!(
                    after[i][a], after[j][c],
                    "{rotate:?}: faces {i} and {j} came apart"
                );
            }
            // Distances from one corner to every corner, and along every face's edges, all
            // scale by the same s.
            let (p0, q0) = (before[0][0], after[0][0]);
            let s = dist(after[f / 2][1], q0) / dist(before[f / 2][1], p0);
            assert!((0.8..=1.2).contains(&s), "{rotate:?}: scale {s}");
            for i in 0..f {
                for v in 0..3 {
                    let (d0, d1) = (dist(before[i][v], p0), dist(after[i][v], q0));
                    let (e0, e1) = (
                        dist(before[i][v], before[i][(v + 1) % 3]),
                        dist(after[i][v], after[i][(v + 1) % 3]),
                    );
                    assert!(
                        (d1 - s * d0).abs() <= 1e-5,
                        "{rotate:?}: face {i}: {d1} vs {s} x {d0}"
                    );
                    assert!((e1 - s * e0).abs() <= 1e-5, "{rotate:?}: face {i} edge {v}");
                }
            }
            let up = |x: &[[[f32; 3]; 3]], i: usize| x[i][0][1] as f64 - x[0][0][1] as f64;
            match rotate {
                // No rotation: v -> s v + t with every |t_k| <= 0.1.
                Rotation::None => {
                    for k in 0..3 {
                        let t = q0[k] as f64 - s * p0[k] as f64;
                        assert!(t.abs() <= 0.1 + 1e-6, "translation {t}");
                    }
                }
                // About the up axis: heights scale by s.
                Rotation::Up => {
                    for i in 0..f {
                        assert!((up(&after, i) - s * up(&before, i)).abs() <= 1e-5);
                    }
                }
                Rotation::Axes | Rotation::So3 => {}
            }
            // Padding rows stay zero.
            let d = b.feature_dim();
            assert!(b.features[f * d..].iter().all(|&x| x == 0.0));
            scales.push(s);
        }
        // The scale is drawn, not fixed.
        let spread = scales.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - scales.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(spread > 0.05, "{rotate:?}: scales {scales:?}");
    }
}

/// (v2 - v1) x (v3 - v1) of a feature row's corners (columns 0..9).
fn corner_cross(r: &[f32]) -> [f32; 3] {
    let u = [0, 1, 2].map(|k| r[3 + k] - r[k]);
    let w = [0, 1, 2].map(|k| r[6 + k] - r[k]);
    [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ]
}

/// Turns one more augmentation flag on.
type AddFlag = fn(&mut AugmentSettings);

/// Feature normals follow (v2 - v1) x (v3 - v1) before and after augmentation and stay unit,
/// and every eigenvector column keeps or flips its sign as a whole.
#[test]
fn augmentation_keeps_normals_and_eigenvector_columns() {
    let orig = chair();
    let d = orig.feature_dim();
    let check = |b: &Bundle| {
        for r in b.features.chunks_exact(d).take(b.num_faces()) {
            let c = corner_cross(r);
            let len = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            let n = &r[9..12];
            let nl = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((nl - 1.0).abs() < 1e-3, "normal length {nl}");
            if len > 1e-6 {
                let cos = (0..3).map(|k| n[k] * c[k] / len).sum::<f32>();
                assert!(cos > 0.999, "normal off the face by cos {cos}");
            }
        }
    };
    check(&orig);
    let mut flipped = 0;
    for seed in 0..4 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut b = orig.clone();
        let settings = AugmentSettings {
            rotate: Rotation::So3,
            ..AugmentSettings::default()
        };
        augment(&mut b, &settings, &mut rng);
        check(&b);
        // With --stretch, --warp, --tilt and --jitter added one by one, the normals still
        // follow the (sheared, bent, tilted, moved) faces, and each addition changes the mesh.
        let mut how = settings;
        let mut before = b.clone();
        let steps: [(&str, AddFlag); 4] = [
            ("--stretch", |a| a.stretch = 0.3),
            ("--warp", |a| a.warp = 0.3),
            ("--tilt", |a| a.tilt = 30.0),
            ("--jitter", |a| a.jitter = 0.2),
        ];
        for (flag, add) in steps {
            add(&mut how);
            let mut after = orig.clone();
            augment(
                &mut after,
                &how,
                &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed),
            );
            check(&after);
            assert_ne!(after.features, before.features, "{flag} moved nothing");
            before = after;
        }
        for e in 12..d {
            let col = |x: &Bundle| -> Vec<f32> {
                x.features
                    .chunks_exact(d)
                    .take(x.num_faces())
                    .map(|r| r[e])
                    .collect()
            };
            let (a, z) = (col(&orig), col(&b));
            assert_eq!(a.len(), z.len());
            let negated = a.iter().zip(&z).all(|(p, q)| *p == -*q);
            assert!(
                a == z || negated,
                "eigenvector column {e} not kept or flipped as a whole"
            );
            flipped += (a != z) as usize;
        }
    }
    // 4 x 16 fair coin flips: some columns flipped, some kept.
    assert!(
        (1..64).contains(&flipped),
        "{flipped} of 64 columns flipped"
    );
}

/// `--stretch` scales each axis by its own factor: the bounding box's proportions change.
#[test]
fn stretch_changes_proportions_within_its_range() {
    let orig = chair();
    let extent = |b: &Bundle| -> [f64; 3] {
        let c = corners(b);
        [0, 1, 2].map(|k| {
            let vals = c.iter().flat_map(|f| f.iter().map(move |p| p[k] as f64));
            let (lo, hi) = vals.fold((f64::MAX, f64::MIN), |(l, h), x| (l.min(x), h.max(x)));
            hi - lo
        })
    };
    let e0 = extent(&orig);
    let settings = AugmentSettings {
        rotate: Rotation::None,
        min_scale: 1.0,
        max_scale: 1.0,
        translate: 0.0,
        flip_eigenvectors: false,
        stretch: 0.2,
        warp: 0.0,
        tilt: 0.0,
        jitter: 0.0,
        mirror: false,
    };
    let mut spread = 0.0f64;
    for seed in 0..6 {
        let mut b = orig.clone();
        augment(
            &mut b,
            &settings,
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed),
        );
        let e = extent(&b);
        let f = [0, 1, 2].map(|k| e[k] / e0[k]);
        for x in f {
            assert!((0.8 - 1e-4..=1.2 + 1e-4).contains(&x), "factor {x}");
        }
        spread = spread
            .max(f.iter().cloned().fold(0.0, f64::max) - f.iter().cloned().fold(9.0, f64::min));
    }
    assert!(spread > 0.05, "axes scaled alike: {spread}");
}

/// `--jitter` moves each vertex of a real chair once: faces that shared a corner share it
/// after, and the noise is the asked share of an edge.
#[test]
fn jitter_keeps_the_mesh_closed() {
    let orig = chair();
    let mut b = orig.clone();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    met::augment::jitter::random_jitter(&mut b, 0.1, &mut rng);
    let d = b.feature_dim();
    let mut seen: std::collections::HashMap<i64, [f32; 3]> = Default::default();
    let mut sq = 0.0f64;
    for (i, (r, o)) in b
        .features
        .chunks_exact(d)
        .zip(orig.features.chunks_exact(d))
        .take(b.num_faces())
        .enumerate()
    {
        for c in 0..3 {
            let p = [r[3 * c], r[3 * c + 1], r[3 * c + 2]];
            assert_eq!(
                *seen.entry(b.faces[3 * i + c]).or_insert(p),
                p,
                "face {i} corner {c}"
            );
            sq += (0..3)
                .map(|k| ((p[k] - o[3 * c + k]) as f64).powi(2))
                .sum::<f64>();
        }
    }
    // Root mean square per coordinate against 0.1 mean edge lengths.
    let rms = (sq / (9 * b.num_faces()) as f64).sqrt();
    let want = 0.1 * met::augment::jitter::mean_edge_length(&orig) as f64;
    assert!((rms / want - 1.0).abs() < 0.1, "rms {rms} against {want}");
}

/// `--mirror` mirrors about half the meshes, each as `met::augment::mirror` would, after the
/// same draws as a run without it (so turning it on leaves the rest of a run's stream alone),
/// and a mirrored face still winds counter-clockwise about its normal.
#[test]
fn mirror_flips_half_the_meshes_after_the_same_draws() {
    let orig = chair();
    let d = orig.feature_dim();
    let plain = AugmentSettings {
        stretch: 0.15,
        ..AugmentSettings::default()
    };
    let mirrored = AugmentSettings {
        mirror: true,
        ..plain
    };
    let mut flipped = 0;
    for seed in 0..16 {
        let draw = |how: &AugmentSettings| {
            let mut b = orig.clone();
            augment(
                &mut b,
                how,
                &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed),
            );
            b
        };
        let (without, with) = (draw(&plain), draw(&mirrored));
        if with.features != without.features {
            let mut want = without.clone();
            met::augment::mirror(&mut want);
            assert_eq!(with.features, want.features, "seed {seed}");
            flipped += 1;
        }
        for r in with.features.chunks_exact(d).take(with.num_faces()) {
            let c = corner_cross(r);
            let dot: f32 = (0..3).map(|k| c[k] * r[9 + k]).sum();
            assert!(dot >= 0.0, "seed {seed}: a face winds against its normal");
        }
    }
    // 16 fair coin flips.
    assert!((2..15).contains(&flipped), "{flipped} of 16 mirrored");
}
