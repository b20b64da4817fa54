//! Training augmentation time per mesh on one thread (src/augment.rs), on a prepared fixture
//! vase: the shipped COSEG recipe (`--rotate up --stretch 0.15`), and the same with `--warp
//! 0.1` and with `--jitter 0.1`. Run: `cargo bench --bench augment`.
//!
//! Augmentation runs once per mesh and epoch beside a forward and backward pass of 0.1-0.3 s
//! (BENCHMARKS.md), so it only has to stay far below that.
//!
//! Measured here (release, 2 cores shared with three training runs), per 1,000-face vase:
//! median (min) 127 (119) us for the shipped recipe, 344 (291) us with --warp 0.1, 222 (200) us
//! with --jitter 0.1.

use met::augment::{augment, AugmentSettings};
use rand::SeedableRng;
use std::path::Path;
use std::time::Instant;

fn main() {
    let file = "coseg_vases/test/0014.obj";
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/meshcnn")
        .join(file);
    let input = met::mesh::load(&path).unwrap();
    let settings = met::prep::PrepSettings::default();
    let prepared = met::prep::prepare_mesh(input, None, &settings, &path, file, "bench").unwrap();
    let bundle = &prepared.bundle;
    let shipped = AugmentSettings {
        stretch: 0.15,
        ..AugmentSettings::default()
    };
    let cases = [
        ("--rotate up --stretch 0.15", shipped),
        (
            "  + --warp 0.1",
            AugmentSettings {
                warp: 0.1,
                ..shipped
            },
        ),
        (
            "  + --jitter 0.1",
            AugmentSettings {
                jitter: 0.1,
                ..shipped
            },
        ),
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    for (name, how) in cases {
        let mut us = Vec::new();
        for _ in 0..200 {
            let mut b = bundle.clone();
            let t = Instant::now();
            augment(&mut b, &how, &mut rng);
            us.push(t.elapsed().as_secs_f64() * 1e6);
        }
        us.sort_by(f64::total_cmp);
        println!(
            "{file} ({} faces) {name}: median {:.0} us, min {:.0} us",
            bundle.num_faces(),
            us[us.len() / 2],
            us[0]
        );
    }
}
