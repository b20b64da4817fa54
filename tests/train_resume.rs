//! `met train` on a synthetic prepared set: outputs, --resume after a stop, a NaN stop that
//! keeps the last good checkpoint, and `met eval` on the result.

mod train_common;
use train_common::*;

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
