//! MeT model tests (DESIGN.md section 5): gradients reach every variable, the masks hold, bad
//! batches are refused, and a small model overfits real meshes. Both attention paths are
//! exercised; tests/model_compact.rs compares them with each other.

mod common;

use candle_core::Device;
use common::*;
use met::model::{Attention, Batch, MeT};

const PATHS: [Attention; 2] = [Attention::Dense, Attention::Compact];

#[test]
fn one_backward_pass_reaches_every_variable() {
    let mesh = reference_bundle(VASES, 5);
    let bundles = [&mesh];
    // skip_columns 12: the embedding reads a narrowed copy of the features.
    for (attention, skip) in [0, 12].into_iter().flat_map(|s| PATHS.map(|a| (a, s))) {
        let mut cfg = config("small", &bundles, 2);
        cfg.skip_columns = skip;
        let (varmap, model) = seeded_model(&cfg, 1);
        let b = batch(&bundles);
        let logits = model.forward(&b, attention, true).unwrap();
        let grads = loss(&logits, &bundles).unwrap().backward().unwrap();
        let data = varmap.data().lock().unwrap();
        assert!(data.len() > 50, "{} variables", data.len());
        for (name, var) in data.iter() {
            let g = grads
                .get(var.as_tensor())
                .unwrap_or_else(|| panic!("{attention:?}: no gradient for {name}"));
            let max = g
                .abs()
                .unwrap()
                .max_all()
                .unwrap()
                .to_scalar::<f32>()
                .unwrap();
            assert!(max.is_finite(), "{attention:?}: {name} gradient not finite");
            if name.ends_with(".k.bias") {
                // Softmax is shift invariant and a key bias shifts every logit of a query by
                // the same amount: its gradient is exactly 0 in exact arithmetic.
                let w = grads
                    .get(data[&name.replace("bias", "weight")].as_tensor())
                    .unwrap();
                let wmax = w
                    .abs()
                    .unwrap()
                    .max_all()
                    .unwrap()
                    .to_scalar::<f32>()
                    .unwrap();
                assert!(
                    max <= 1e-3 * wmax,
                    "{attention:?}: {name} {max} vs weight {wmax}"
                );
            } else {
                assert!(max > 0.0, "{attention:?}: {name} has an all-zero gradient");
            }
        }
    }
}

#[test]
fn sa_t_sees_only_neighbours() {
    let mesh = reference_bundle(CHAIRS, 6);
    let d = mesh.feature_dim();
    let cfg = config("small", &[&mesh], 1);
    let (_, model) = seeded_model(&cfg, 2);
    let face = 10;
    let nbrs: Vec<usize> = mesh.neighbors[face * mesh.k..(face + 1) * mesh.k]
        .iter()
        .filter(|&&j| j >= 0)
        .map(|&j| j as usize)
        .collect();
    assert_eq!(nbrs.len(), 3);
    let far = (0..mesh.meta.num_faces)
        .find(|j| *j != face && !nbrs.contains(j) && mesh.cluster[*j] != mesh.cluster[face])
        .unwrap();
    let perturb = |j: usize| {
        let mut m = mesh.clone();
        for x in &mut m.features[j * d..(j + 1) * d] {
            *x = -*x * 3.0 + 0.5;
        }
        m
    };
    let row = |m: &met::bundle::Bundle, a: Attention| -> Vec<f32> {
        let y = model.first_sa_t(&batch(&[m]), a).unwrap();
        y.get(0).unwrap().get(face).unwrap().to_vec1().unwrap()
    };
    for attention in PATHS {
        let base = row(&mesh, attention);
        let far_row = row(&perturb(far), attention);
        assert!(
            rel_diff(&base, &far_row) < 1e-6,
            "{attention:?}: a non-neighbour changed face {face}'s SA_t output"
        );
        let near_row = row(&perturb(nbrs[0]), attention);
        assert!(
            rel_diff(&base, &near_row) > 1e-3,
            "{attention:?}: a neighbour did not change face {face}'s SA_t output"
        );
    }
}

#[test]
fn padding_rows_do_not_reach_real_faces() {
    let mesh = reference_bundle(ALIENS, 12);
    let f = mesh.meta.num_faces;
    let d = mesh.feature_dim();
    let cfg = config("small", &[&mesh], 2);
    let (_, model) = seeded_model(&cfg, 3);
    let mut noisy = mesh.clone();
    for (i, x) in noisy.features[f * d..].iter_mut().enumerate() {
        *x = ((i * 7919) % 97) as f32 / 9.0 - 5.0;
    }
    for attention in PATHS {
        let a = model.forward(&batch(&[&mesh]), attention, false).unwrap();
        let b = model.forward(&batch(&[&noisy]), attention, false).unwrap();
        assert!(all_finite(&a) && all_finite(&b), "{attention:?}: NaN");
        let (ra, rb) = (real_rows(&a, &[&mesh]), real_rows(&b, &[&noisy]));
        assert!(
            rel_diff(&ra, &rb) < 1e-6,
            "{attention:?}: padding rows changed real logits by {}",
            rel_diff(&ra, &rb)
        );
        // Padding rows carry no logits.
        let pad = a.narrow(1, f, 12).unwrap().abs().unwrap();
        assert_eq!(pad.max_all().unwrap().to_scalar::<f32>().unwrap(), 0.0);
    }
}

#[test]
fn refuses_batches_the_model_cannot_read() {
    let mesh = reference_bundle(VASES, 2);
    let b = batch(&[&mesh]);
    let mut cfg = config("small", &[&mesh], 1);
    cfg.max_clusters = mesh.meta.num_clusters - 1;
    let (_, model) = seeded_model(&cfg, 4);
    for attention in PATHS {
        let err = model.forward(&b, attention, false).unwrap_err().to_string();
        assert!(err.contains("max_clusters"), "{err}");
    }
    let mut cfg = config("small", &[&mesh], 1);
    cfg.in_dim += 1;
    let (_, model) = seeded_model(&cfg, 4);
    let err = model
        .forward(&b, Attention::Dense, false)
        .unwrap_err()
        .to_string();
    assert!(err.contains("in_dim"), "{err}");
    // Bad tables are refused when the batch is built, naming the bundle.
    let mut bad = mesh.clone();
    bad.neighbors[0] = mesh.meta.num_faces as i64 + 3;
    let err = Batch::from_bundles(&[&bad], &Device::Cpu)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("coseg_vases__0001") && err.contains("out of range"),
        "{err}"
    );
    assert!(Batch::from_bundles(&[], &Device::Cpu).is_err());
    let mut cfg = config("small", &[&mesh], 1);
    cfg.heads = 3;
    let vb = candle_nn::VarBuilder::zeros(candle_core::DType::F32, &Device::Cpu);
    assert!(MeT::new(&cfg, vb).is_err());
}

/// A model with skip_columns 12 does not read the coordinates and the normal: changing them
/// leaves its logits as they were, bit for bit, on both paths; changing a later column does not.
#[test]
fn skip_columns_hides_the_leading_columns() {
    let mesh = reference_bundle(VASES, 3);
    let d = mesh.feature_dim();
    let mut cfg = config("small", &[&mesh], 2);
    cfg.skip_columns = 12;
    let (_, model) = seeded_model(&cfg, 6);
    let mut moved = mesh.clone();
    let mut later = mesh.clone();
    for i in 0..mesh.meta.num_faces {
        for c in 0..12 {
            moved.features[i * d + c] = 3.0 * moved.features[i * d + c] + 0.5;
        }
        later.features[i * d + 12] += 0.5;
    }
    for attention in PATHS {
        let logits = |x: &met::bundle::Bundle| {
            let l = model.forward(&batch(&[x]), attention, false).unwrap();
            l.flatten_all().unwrap().to_vec1::<f32>().unwrap()
        };
        let base = logits(&mesh);
        assert_eq!(
            base,
            logits(&moved),
            "{attention:?}: columns 0..12 were read"
        );
        assert_ne!(
            base,
            logits(&later),
            "{attention:?}: column 12 was not read"
        );
    }
    cfg.skip_columns = d;
    let vb = candle_nn::VarBuilder::zeros(candle_core::DType::F32, &Device::Cpu);
    let err = MeT::new(&cfg, vb).err().unwrap().to_string();
    assert!(err.contains("skip_columns"), "{err}");
}

#[test]
fn small_model_overfits_real_meshes() {
    // Three human_seg meshes of three sources, 8 classes, 1500 faces each.
    let meshes = [
        reference_bundle(HUMAN, 4),
        reference_bundle("human_seg__scape__mesh000", 4),
        reference_bundle(
            "human_seg__MIT_animation__meshes_bouncing__meshes__mesh_0000",
            4,
        ),
    ];
    let bundles: Vec<_> = meshes.iter().collect();
    let mut cfg = config("small", &bundles, 2);
    cfg.dropout = 0.0;
    let (varmap, model) = seeded_model(&cfg, 5);
    use candle_nn::Optimizer;
    let params = candle_nn::ParamsAdamW {
        lr: 2e-3,
        weight_decay: 0.01,
        ..Default::default()
    };
    let mut opt = candle_nn::AdamW::new(varmap.all_vars(), params).unwrap();
    let b = batch(&bundles);
    let start = accuracy(
        &model.forward(&b, Attention::Compact, false).unwrap(),
        &bundles,
    );
    let mut acc = 0.0;
    let mut step = 0;
    while step < 300 {
        let logits = model.forward(&b, Attention::Compact, true).unwrap();
        acc = accuracy(&logits, &bundles);
        if acc >= 0.95 {
            break;
        }
        let l = loss(&logits, &bundles).unwrap();
        assert!(l.to_scalar::<f32>().unwrap().is_finite());
        opt.backward_step(&l).unwrap();
        step += 1;
    }
    eprintln!("training accuracy {start:.4} at start, {acc:.4} after {step} steps");
    assert!(acc >= 0.95, "accuracy {acc} after {step} steps");
    // The dense path gives the trained model the same predictions.
    let dense = model.forward(&b, Attention::Dense, false).unwrap();
    assert!(accuracy(&dense, &bundles) >= 0.95);
}
