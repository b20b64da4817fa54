//! Compact attention against the dense reference (DESIGN.md section 5, "Compact attention"):
//! eval-mode logits on real meshes of every MeshCNN set at both presets' widths, with seeded and
//! with trained weights; gradients with dropout off; padding, isolated faces, one-face clusters,
//! many clusters and batches of meshes with different face and cluster counts.

mod common;

use candle_core::Tensor;
use common::*;
use met::bundle::Bundle;
use met::model::{Attention, MeT};

/// Tolerances, relative to the scale of the dense values (the README quotes them): logits
/// (measured up to 8.6e-7 in f32) and gradients (measured up to 7.9e-6).
const LOGIT_TOL: f64 = 2e-6;
const GRAD_TOL: f64 = 2e-5;

/// Eval-mode logits of both paths on `bundles`: (dense, compact) real-face values.
fn both(model: &MeT, bundles: &[&Bundle]) -> (Vec<f32>, Vec<f32>) {
    let b = batch(bundles);
    let n = bundles[0].n;
    let mut out = Vec::new();
    for attention in [Attention::Dense, Attention::Compact] {
        let logits = model.forward(&b, attention, false).unwrap();
        assert_eq!(logits.dims3().unwrap().1, n);
        assert!(all_finite(&logits), "{attention:?}: non-finite logits");
        out.push(real_rows(&logits, bundles));
    }
    let compact = out.pop().unwrap();
    (out.pop().unwrap(), compact)
}

fn assert_agree(model: &MeT, bundles: &[&Bundle], what: &str) {
    let (dense, compact) = both(model, bundles);
    let d = rel_diff(&dense, &compact);
    eprintln!("{what}: compact vs dense {d:.2e}");
    assert!(
        d < LOGIT_TOL,
        "{what}: compact differs from dense by {d:.2e}"
    );
}

#[test]
fn compact_equals_dense_on_every_set_small_preset() {
    for (i, name) in EVERY_SET.iter().enumerate() {
        let mesh = reference_bundle(name, 7);
        let cfg = config("small", &[&mesh], 2);
        let (varmap, model) = seeded_model(&cfg, 10 + i as u64);
        assert_agree(&model, &[&mesh], &format!("{name} small seeded"));
        // Trained: a few AdamW steps (with dropout) on another mesh of the same set.
        let other = name.replace("0001", "0002").replace("__1", "__100");
        let other = if other == *name {
            "human_seg__scape__mesh000".to_string()
        } else {
            other
        };
        let train_mesh = reference_bundle(&other, 3);
        train_steps(&varmap, &model, &[&train_mesh], 4, 1e-3);
        assert_agree(&model, &[&mesh], &format!("{name} small trained"));
    }
}

/// The paper preset on two sets of different class counts (chairs 3, human 8): its widths
/// and 8 heads are what this adds to the small-preset test above, which covers the mesh
/// structure of every set (the four sets here took 71 s of the suite's time, the most of any test).
#[test]
fn compact_equals_dense_paper_preset() {
    for (i, name) in [CHAIRS, HUMAN].iter().enumerate() {
        let mesh = reference_bundle(name, 3);
        let cfg = config("paper", &[&mesh], 2);
        let (varmap, model) = seeded_model(&cfg, 20 + i as u64);
        assert_agree(&model, &[&mesh], &format!("{name} paper seeded"));
        train_steps(&varmap, &model, &[&mesh], 2, 1e-4);
        assert_agree(&model, &[&mesh], &format!("{name} paper trained"));
    }
}

#[test]
fn compact_equals_dense_on_a_mixed_batch_at_full_size() {
    // N = 2412 (the prep default), meshes of different face and cluster counts in one batch.
    let a = reference_bundle(CHAIRS, 2412 - 1000);
    let b = reference_bundle(HUMAN, 2412 - 1500);
    assert_ne!(a.meta.num_clusters, b.meta.num_clusters);
    let bundles = [&a, &b];
    let cfg = config("small", &bundles, 2);
    let (_, model) = seeded_model(&cfg, 30);
    let logits = model
        .forward(&batch(&bundles), Attention::Compact, false)
        .unwrap();
    assert_eq!(logits.dims(), &[2, 2412, cfg.num_classes]);
    let dense = model
        .forward(&batch(&bundles), Attention::Dense, false)
        .unwrap();
    let (together, dense) = (real_rows(&logits, &bundles), real_rows(&dense, &bundles));
    let d = rel_diff(&dense, &together);
    eprintln!("chairs + human at N = 2412: compact vs dense {d:.2e}");
    assert!(
        d < LOGIT_TOL,
        "chairs + human at N = 2412: compact differs from dense by {d:.2e}"
    );
    // A mesh alone gives the same logits as inside the batch.
    let alone = model
        .forward(&batch(&[&b]), Attention::Compact, false)
        .unwrap();
    let alone = real_rows(&alone, &[&b]);
    let d = rel_diff(&alone, &together[a.meta.num_faces * cfg.num_classes..]);
    assert!(d < LOGIT_TOL, "batching changed a mesh's logits by {d:.2e}");
}

/// Largest relative difference between the gradients of every variable on both paths.
#[test]
fn gradients_agree_between_paths() {
    let meshes = [
        reference_bundle(VASES, 5),
        reference_bundle(ALIENS, 500 + 5),
    ];
    let bundles: Vec<&Bundle> = meshes.iter().collect();
    let (a, b) = (&meshes[0], &meshes[1]);
    // Same N for the batch: pad the vase to the alien's size.
    let a = pad_to(a, b.n);
    let bundles = [&a, bundles[1]];
    let mut cfg = config("small", &bundles, 2);
    cfg.dropout = 0.0;
    let (varmap, model) = seeded_model(&cfg, 40);
    let batch = batch(&bundles);
    let grads: Vec<_> = [Attention::Dense, Attention::Compact]
        .iter()
        .map(|&att| {
            let logits = model.forward(&batch, att, true).unwrap();
            loss(&logits, &bundles).unwrap().backward().unwrap()
        })
        .collect();
    let data = varmap.data().lock().unwrap();
    let flat = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let mut worst = (0.0, String::new());
    for (name, var) in data.iter() {
        let gd = flat(grads[0].get(var.as_tensor()).unwrap());
        let gc = flat(grads[1].get(var.as_tensor()).unwrap());
        assert_eq!(gd.len(), gc.len(), "{name}");
        // A key bias has an exactly-zero gradient in exact arithmetic (softmax shift
        // invariance): compare its rounding noise to the scale of the key weights instead.
        let scale_of = if name.ends_with(".k.bias") {
            flat(
                grads[0]
                    .get(data[&name.replace("bias", "weight")].as_tensor())
                    .unwrap(),
            )
        } else {
            gd.clone()
        };
        let scale = scale_of.iter().fold(0f32, |s, x| s.max(x.abs())) as f64;
        let diff = gd
            .iter()
            .zip(&gc)
            .fold(0f32, |s, (x, y)| s.max((x - y).abs())) as f64;
        let d = diff / scale.max(1e-30);
        if d > worst.0 {
            worst = (d, name.clone());
        }
        assert!(
            d < GRAD_TOL,
            "{name}: gradients differ by {d:.2e} of their scale"
        );
    }
    eprintln!("worst gradient difference {:.2e} ({})", worst.0, worst.1);
}

/// `x` padded with extra padding rows to N = `n`.
fn pad_to(x: &Bundle, n: usize) -> Bundle {
    let mut y = x.clone();
    let (d, k) = (x.feature_dim(), x.k);
    y.n = n;
    y.features.resize(n * d, 0.0);
    y.neighbors.resize(n * k, -1);
    y.cluster.resize(n, -1);
    y.valid.resize(n, 0);
    y.area.resize(n, 0.0);
    y.labels.resize(n, -1);
    y
}

#[test]
fn edge_cases_give_no_nan_and_the_same_answer() {
    let mesh = reference_bundle(VASES, 9);
    let (f, k) = (mesh.meta.num_faces, mesh.k);
    let mut odd = mesh.clone();
    // Isolated faces: drop every edge of faces 0, 17 and 400 from the dual graph.
    for &i in &[0usize, 17, 400] {
        for s in 0..k {
            let j = odd.neighbors[i * k + s];
            if j >= 0 {
                for t in 0..k {
                    if odd.neighbors[j as usize * k + t] == i as i64 {
                        odd.neighbors[j as usize * k + t] = -1;
                    }
                }
            }
            odd.neighbors[i * k + s] = -1;
        }
    }
    // One-face clusters: faces 0 and 500 get clusters of their own.
    let m = mesh.meta.num_clusters as i64;
    odd.cluster[0] = m;
    odd.cluster[500] = m + 1;
    odd.meta.num_clusters += 2;
    // Many clusters: clusters of 4 consecutive faces, 250 of them (max_clusters is 256).
    let mut many = mesh.clone();
    for i in 0..f {
        many.cluster[i] = (i / 4) as i64;
    }
    many.meta.num_clusters = f.div_ceil(4);
    for (what, x) in [
        ("isolated faces, one-face clusters", &odd),
        ("250 clusters", &many),
    ] {
        let cfg = config("small", &[x], 2);
        let (_, model) = seeded_model(&cfg, 50);
        assert_agree(&model, &[x], what);
    }
}
