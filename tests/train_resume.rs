//! `met train` on a synthetic prepared set: outputs, --resume after a stop, a NaN stop that
//! keeps the last good checkpoint, and `met eval` on the result.

mod common;
use common::*;

fn lines(p: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn state(run: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(run.join("last/state.json")).unwrap()).unwrap()
}

#[test]
fn train_resume_nan_and_eval() {
    let dir = tempfile::tempdir().unwrap();
    let data = synthetic_data(dir.path(), 8, 2);
    let cfg = tiny_config(dir.path());
    let run = dir.path().join("run");
    let common = |epochs: &'static str| {
        vec![
            "train".to_string(),
            "--data".into(),
            s(&data).into(),
            "--out".into(),
            s(&run).into(),
            "--epochs".into(),
            epochs.into(),
            "--batch-size".into(),
            "3".into(),
            "--micro-batch".into(),
            "2".into(),
            "--lr".into(),
            "3e-3".into(),
            "--seed".into(),
            "5".into(),
        ]
    };
    let mut first = common("1");
    first.extend(["--config".into(), s(&cfg).into()]);
    let first: Vec<&str> = first.iter().map(|x| x.as_str()).collect();
    let o = met(&first);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "config.json",
        "model.safetensors",
        "optimizer.safetensors",
        "state.json",
    ] {
        assert!(run.join("last").join(f).exists(), "last/{f}");
    }
    assert!(run.join("best/model.safetensors").exists());
    let m = lines(&run.join("metrics.jsonl"));
    assert_eq!(m.len(), 1);
    for k in [
        "train_loss",
        "train_accuracy",
        "val_loss",
        "val_accuracy",
        "seconds",
        "meshes_per_second",
    ] {
        assert!(
            m[0][k].as_f64().is_some_and(f64::is_finite),
            "{k}: {}",
            m[0]
        );
    }
    let st = state(&run);
    assert_eq!(st["epoch"], 1);
    // 8 meshes, 1 held out (6% rounded, at least one) -> 7 train meshes, batch 3 -> 3 steps.
    assert_eq!(st["validation"].as_array().unwrap().len(), 1);
    assert_eq!(st["step"], 3);

    // Starting again in the same folder without --resume is refused.
    let o = met(&first);
    assert_fails_with(&o, &["already holds a training run"]);

    // Resume to epoch 3; the model config comes from the checkpoint.
    let args = common("3");
    let args: Vec<&str> = args.iter().map(|x| x.as_str()).collect();
    let resume: Vec<&str> = args.iter().copied().chain(["--resume"]).collect();
    let o = met(&resume);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = lines(&run.join("metrics.jsonl"));
    assert_eq!(
        m.iter()
            .map(|l| l["epoch"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        [1, 2, 3]
    );
    assert_eq!(state(&run)["step"], 9);
    let loss = |i: usize| m[i]["train_loss"].as_f64().unwrap();
    assert!(loss(2) < loss(0), "training did not reduce the loss: {m:?}");

    // Simulated kill during epoch 4: its metrics line was written, and `last/` was parked
    // between the two renames of the directory swap. Resume must pick up at epoch 4 again.
    let mut text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    text.push_str(
        &serde_json::to_string(&serde_json::json!({
        "epoch": 4, "step": 12, "train_loss": 9.0, "train_accuracy": 0.0, "val_loss": null,
        "val_accuracy": null, "seconds": 1.0, "meshes_per_second": 1.0}))
        .unwrap(),
    );
    text.push('\n');
    std::fs::write(run.join("metrics.jsonl"), text).unwrap();
    std::fs::rename(run.join("last"), run.join(".last.old")).unwrap();
    let args4 = common("4");
    let resume4: Vec<&str> = args4
        .iter()
        .map(|x| x.as_str())
        .chain(["--resume"])
        .collect();
    let o = met(&resume4);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = lines(&run.join("metrics.jsonl"));
    assert_eq!(
        m.iter()
            .map(|l| l["epoch"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        [1, 2, 3, 4]
    );
    assert_ne!(m[3]["train_loss"].as_f64(), Some(9.0));
    assert_eq!(state(&run)["epoch"], 4);
    assert_eq!(state(&run)["step"], 12);

    // A non-finite loss stops training and leaves the last checkpoint as it was.
    let before = std::fs::read(run.join("last/model.safetensors")).unwrap();
    // A learning rate of 1e38 blows the weights up after the first step of epoch 5.
    let mut args5 = common("5");
    let lr = args5.iter().position(|a| a == "--lr").unwrap();
    args5[lr + 1] = "1e38".into();
    let resume5: Vec<&str> = args5
        .iter()
        .map(|x| x.as_str())
        .chain(["--resume"])
        .collect();
    let o = met(&resume5);
    assert_stopped_with(&o, &["became", "at epoch 5", "last good checkpoint"]);
    assert_eq!(
        std::fs::read(run.join("last/model.safetensors")).unwrap(),
        before
    );
    assert_eq!(state(&run)["epoch"], 4);
    assert_eq!(lines(&run.join("metrics.jsonl")).len(), 4);

    // Eval of the run's best model on the test split: JSON on stdout, table on stderr.
    let o = met(&[
        "eval",
        "--data",
        s(&data),
        "--model",
        s(&run),
        "--split",
        "test",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["meshes"], 2);
    for k in ["area_accuracy", "face_accuracy", "mean_iou"] {
        let v = r[k].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&v), "{k} = {v}");
    }
    assert_eq!(r["confusion"].as_array().unwrap().len(), 2);
    assert_eq!(r["per_mesh"].as_array().unwrap().len(), 2);
    assert!(r["soft_edge_accuracy"].is_null());
    assert!(stderr(&o).contains("area-weighted face accuracy"));
}

/// The variables of a model or optimiser file, by name.
fn tensors(p: &std::path::Path) -> std::collections::BTreeMap<String, Vec<f32>> {
    candle_core::safetensors::load(p, &candle_core::Device::Cpu)
        .unwrap()
        .into_iter()
        .map(|(k, t)| (k, t.flatten_all().unwrap().to_vec1::<f32>().unwrap()))
        .collect()
}

/// Largest |a - b| over every variable; both files must hold the same variables and shapes.
fn max_diff(a: &std::path::Path, b: &std::path::Path) -> f32 {
    let (a, b) = (tensors(a), tensors(b));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    let mut worst = 0f32;
    for (k, x) in &a {
        assert_eq!(x.len(), b[k].len(), "{k}");
        for (p, q) in x.iter().zip(&b[k]) {
            worst = worst.max((p - q).abs());
        }
    }
    worst
}

#[test]
fn resume_equals_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let data = synthetic_data(dir.path(), 8, 2);
    let cfg = tiny_config(dir.path());
    let train = |run: &std::path::Path, epochs: &str, resume: bool| {
        let mut args = vec![
            "train",
            "--data",
            s(&data),
            "--out",
            s(run),
            "--epochs",
            epochs,
            "--batch-size",
            "3",
            "--micro-batch",
            "2",
            "--lr",
            "3e-3",
            "--seed",
            "7",
        ];
        if resume {
            args.push("--resume");
        } else {
            args.extend(["--config", s(&cfg)]);
        }
        let o = met(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let (whole, split) = (dir.path().join("whole"), dir.path().join("split"));
    train(&whole, "3", false);
    train(&split, "1", false);
    let epoch1 = dir.path().join("epoch1.safetensors");
    std::fs::copy(split.join("last/model.safetensors"), &epoch1).unwrap();
    train(&split, "3", true);
    // Weights and AdamW moments: per-epoch seeds make the two runs the same computation.
    for f in ["model.safetensors", "optimizer.safetensors"] {
        let d = max_diff(&whole.join("last").join(f), &split.join("last").join(f));
        assert!(d <= 1e-6, "last/{f}: resumed run differs by {d:e}");
    }
    let (mw, ms) = (
        lines(&whole.join("metrics.jsonl")),
        lines(&split.join("metrics.jsonl")),
    );
    assert_eq!(mw.len(), 3);
    assert_eq!(ms.len(), 3);
    for (a, b) in mw.iter().zip(&ms) {
        for k in ["train_loss", "val_loss", "val_accuracy"] {
            let (x, y) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-6,
                "epoch {}: {k} {x} vs {y}",
                a["epoch"]
            );
        }
    }
    // best/ is the first epoch with the highest validation accuracy, and holds its weights.
    let acc: Vec<f64> = mw
        .iter()
        .map(|l| l["val_accuracy"].as_f64().unwrap())
        .collect();
    let best = (0..3).fold(0, |b, i| if acc[i] > acc[b] { i } else { b }) + 1;
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(split.join("best/state.json")).unwrap())
            .unwrap();
    assert_eq!(st["epoch"], best as u64, "val accuracies {acc:?}");
    assert_eq!(st["val_accuracy"].as_f64(), Some(acc[best - 1]));
    let at_best = match best {
        1 => epoch1,
        3 => whole.join("last/model.safetensors"),
        _ => {
            let two = dir.path().join("two");
            train(&two, "2", false);
            two.join("last/model.safetensors")
        }
    };
    let d = max_diff(&split.join("best/model.safetensors"), &at_best);
    assert!(
        d <= 1e-6,
        "best/ differs from epoch {best}'s weights by {d:e}"
    );
}
