//! `--smooth` and `--cut` time per mesh on one thread, on prepared fixture meshes: human's
//! 8 steps (area weights), aliens' 64 steps (crease 0.1), and the minimum cut (src/graphcut.rs):
//! the vases default (W 8, convex folds at 0.2) on a vase (4 classes), the aliens default (W 16
//! after its 64 steps, convex folds at 0) on an alien, W 4 on a body (8 classes). Run: `cargo
//! bench --bench smooth`.
//!
//! Measured here (release, 2 cores shared with two training runs): median (min) 0.40 (0.37) ms
//! for human's 8 steps, 2.66 (2.31) ms for aliens' 64 steps, per 1500-face mesh; `met predict`
//! with the built-in human model takes 1.4-1.7 s a mesh (48 forward passes, BENCHMARKS.md).

use met::smooth::{smooth, Smoothing};
use std::path::Path;
use std::time::Instant;

fn main() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/meshcnn");
    let cases = [
        (
            "human_seg/test/shrec__2.obj",
            8,
            Smoothing {
                steps: 8,
                crease: None,
                cut: None,
                cut_convex: None,
            },
        ),
        (
            "coseg_aliens/test/10.obj",
            4,
            Smoothing {
                steps: 64,
                crease: Some(0.1),
                cut: None,
                cut_convex: None,
            },
        ),
        (
            "coseg_aliens/test/10.obj",
            4,
            Smoothing {
                steps: 64,
                crease: Some(0.1),
                cut: Some(16.0),
                cut_convex: Some(0.0),
            },
        ),
        (
            "coseg_vases/test/0022.obj",
            4,
            Smoothing {
                steps: 0,
                crease: Some(0.1),
                cut: Some(8.0),
                cut_convex: Some(0.2),
            },
        ),
        (
            "human_seg/test/shrec__2.obj",
            8,
            Smoothing {
                steps: 8,
                crease: None,
                cut: Some(4.0),
                cut_convex: None,
            },
        ),
    ];
    for (file, classes, how) in cases {
        let path = fixtures.join(file);
        let input = met::mesh::load(&path).unwrap();
        let settings = met::prep::PrepSettings::default();
        let prepared =
            met::prep::prepare_mesh(input, None, &settings, &path, file, "bench").unwrap();
        let b = &prepared.bundle;
        // Probabilities that vary from face to face (the values do not change the work).
        let probs: Vec<Vec<f32>> = (0..b.n)
            .map(|i| {
                (0..classes)
                    .map(|c| ((i * 7 + c * 3) % 11) as f32 + 1.0)
                    .collect()
            })
            .map(|row: Vec<f32>| {
                let total: f32 = row.iter().sum();
                row.iter().map(|x| x / total).collect()
            })
            .collect();
        let mut ms = Vec::new();
        for _ in 0..50 {
            let mut p = probs.clone();
            let t = Instant::now();
            smooth(&mut p, b, &how);
            ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        ms.sort_by(f64::total_cmp);
        println!(
            "{file} ({} faces, {classes} classes, {} steps, crease {:?}, cut {:?}, convex {:?}): median {:.2} ms, min {:.2} ms",
            b.num_faces(),
            how.steps,
            how.crease,
            how.cut,
            how.cut_convex,
            ms[ms.len() / 2],
            ms[0]
        );
    }
}
