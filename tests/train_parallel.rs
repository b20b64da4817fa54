//! Mesh-parallel training (src/train/step.rs, src/parallel.rs): the same maths whatever the
//! number of workers and micro-batches, and a `met train` run reproducible from --seed
//! whatever --jobs is.

mod common;

use candle_core::{DType, Device};
use candle_nn::VarBuilder;
use common::*;
use met::bundle::Bundle;
use met::model::{Attention, MeT, Ops};
use met::parallel::Workers;
use met::train::optim::{AdamW, AdamWParams};
use met::train::step::Step;

/// A reference mesh padded to N rows.
fn padded(name: &str, n: usize) -> Bundle {
    let probe = reference_bundle(name, 0);
    reference_bundle(name, n - probe.meta.num_faces)
}

/// Losses of `steps` optimiser steps on `bundles` from the same seeded weights.
fn losses(bundles: &[&Bundle], dropout: f64, jobs: usize, micro: usize, steps: usize) -> Vec<f64> {
    losses_with(Ops::default(), bundles, dropout, jobs, micro, steps)
}

/// [`losses`] with the model's kernels or composed ops.
fn losses_with(
    ops: Ops,
    bundles: &[&Bundle],
    dropout: f64,
    jobs: usize,
    micro: usize,
    steps: usize,
) -> Vec<f64> {
    let mut cfg = config("small", bundles, 2);
    cfg.dropout = dropout;
    let (varmap, _) = seeded_model(&cfg, 3);
    let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
    let model = MeT::with_ops(&cfg, vb, ops).unwrap();
    // A learning rate that trains fast without letting AdamW's per-element normalisation
    // blow rounding differences up (at 1e-3 they grew to 1e-4 in 20 steps).
    let params = AdamWParams {
        lr: 3e-4,
        ..Default::default()
    };
    let mut opt = AdamW::new(&varmap, params).unwrap();
    let workers = Workers::new(Some(jobs), &Device::Cpu).unwrap();
    let ids: Vec<usize> = (0..bundles.len()).collect();
    let augment = met::augment::AugmentSettings::default();
    (0..steps)
        .map(|_| {
            let step = Step {
                model: &model,
                vars: opt.vars(),
                attention: Attention::Compact,
                device: &Device::Cpu,
                workers: &workers,
                micro,
                augment: (dropout > 0.0).then_some(&augment),
                seed: 11,
                epoch: 1,
                label_smoothing: 0.0,
                teacher: None,
            };
            let out = step.gradients(bundles, &ids, opt.step + 1).unwrap();
            assert!(out.bad_loss.is_none());
            assert_eq!(out.predicted.len(), bundles.len());
            opt.apply(&out.grads.grads).unwrap();
            out.loss_sum / out.loss_meshes as f64
        })
        .collect()
}

fn every_set() -> Vec<Bundle> {
    EVERY_SET.iter().map(|name| padded(name, 1600)).collect()
}

/// Dropout off: one forward pass over the whole batch on one thread, one mesh per pass on
/// several workers, and the composed ops instead of the fused kernels give the same 20 losses.
#[test]
fn twenty_steps_give_the_same_losses_single_threaded_mesh_parallel_and_composed() {
    let meshes = every_set();
    let bundles: Vec<&Bundle> = meshes.iter().collect();
    let single = losses(&bundles, 0.0, 1, bundles.len(), 20);
    let parallel = losses(&bundles, 0.0, 3, 1, 20);
    let composed = losses_with(Ops::Composed, &bundles, 0.0, 3, 1, 20);
    eprintln!("single {single:?}\nparallel {parallel:?}\ncomposed {composed:?}");
    assert!(
        single[19] < 0.8 * single[0],
        "training did not reduce the loss: {single:?}"
    );
    for other in [&parallel, &composed] {
        for (a, b) in single.iter().zip(other) {
            assert!((a - b).abs() <= 1e-4 * a.abs(), "{single:?} vs {other:?}");
        }
    }
}

/// Dropout and augmentation on: every mesh's draws follow from the seed, so the losses are
/// bit for bit the same for any number of workers.
#[test]
fn dropout_and_augmentation_do_not_depend_on_the_workers() {
    let meshes = every_set();
    let bundles: Vec<&Bundle> = meshes.iter().collect();
    let one = losses(&bundles, 0.1, 1, 1, 3);
    let three = losses(&bundles, 0.1, 3, 1, 3);
    assert_eq!(one, three);
    // The draws do change with the seed's stream of each step (the masks are not all equal).
    assert_ne!(one[0], losses(&bundles, 0.0, 1, 1, 1)[0]);
}

/// `met train` with -j 1 and -j 3: the same metrics and the same weights, byte for byte.
#[test]
fn met_train_is_reproducible_whatever_the_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let data = synthetic_data(dir.path(), 12, 2);
    let cfg = tiny_config(dir.path());
    let run = |jobs: &str| {
        let out = dir.path().join(format!("run{jobs}"));
        let o = met(&[
            "train",
            "--data",
            s(&data),
            "--out",
            s(&out),
            "--config",
            s(&cfg),
            "--epochs",
            "2",
            "--batch-size",
            "4",
            "--lr",
            "3e-3",
            "--seed",
            "9",
            "-j",
            jobs,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let metrics = std::fs::read_to_string(out.join("metrics.jsonl")).unwrap();
        let losses: Vec<(f64, Option<f64>)> = metrics
            .lines()
            .map(|l| {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                (v["train_loss"].as_f64().unwrap(), v["val_loss"].as_f64())
            })
            .collect();
        let weights = std::fs::read(out.join("last/model.safetensors")).unwrap();
        (losses, weights)
    };
    let (l1, w1) = run("1");
    let (l3, w3) = run("3");
    assert_eq!(l1, l3);
    assert!(w1 == w3, "weights differ between -j 1 and -j 3");
}

/// Scoring (`met eval` and validation): the same predictions and losses whatever the workers
/// and the meshes per pass.
#[test]
fn scores_do_not_depend_on_the_workers() {
    let meshes = every_set();
    let bundles: Vec<&Bundle> = meshes.iter().collect();
    let cfg = config("small", &bundles, 2);
    let (_, model) = seeded_model(&cfg, 5);
    let score = |jobs: usize, micro: usize| {
        let workers = Workers::new(Some(jobs), &Device::Cpu).unwrap();
        let s = met::eval::score(
            &model,
            &bundles,
            micro,
            Attention::Compact,
            &Device::Cpu,
            &workers,
        )
        .unwrap();
        let rows: Vec<(usize, Vec<u32>, Option<f64>)> = s
            .per_mesh
            .into_iter()
            .map(|m| (m.index, m.predicted, m.loss))
            .collect();
        (rows, s.loss)
    };
    let (one, loss) = score(1, 1);
    assert_eq!(one.len(), bundles.len());
    assert!(loss.is_some_and(f64::is_finite));
    assert_eq!(score(3, 1), (one.clone(), loss));
    // Two meshes per pass (padded together): the same argmax rows, the same losses to 1e-5.
    let (two, loss2) = score(3, 2);
    for (a, b) in one.iter().zip(&two) {
        assert_eq!((a.0, &a.1), (b.0, &b.1));
        let (x, y) = (a.2.unwrap(), b.2.unwrap());
        assert!((x - y).abs() <= 1e-5 * x.abs(), "{x} vs {y}");
    }
    assert!((loss.unwrap() - loss2.unwrap()).abs() <= 1e-5 * loss.unwrap());
}
