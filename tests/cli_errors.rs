//! Bad input gives one clear line on stderr naming the problem, and a failing exit code.

mod common;
use common::*;

#[test]
fn missing_or_empty_prepared_data() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let missing = dir.path().join("no-such-data");
    let o = met(&[
        "train",
        "--data",
        s(&missing),
        "--out",
        s(&out),
        "--epochs",
        "1",
    ]);
    assert_fails_with(&o, &["no-such-data", "not found"]);

    // A folder without manifest.json.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = met(&[
        "train",
        "--data",
        s(&empty),
        "--out",
        s(&out),
        "--epochs",
        "1",
    ]);
    assert_fails_with(&o, &["manifest.json", "not a prepared data folder"]);

    // A manifest whose train split is empty.
    let mut splits = std::collections::BTreeMap::new();
    splits.insert("train".to_string(), Vec::new());
    write_manifest(&empty, splits);
    let o = met(&[
        "train",
        "--data",
        s(&empty),
        "--out",
        s(&out),
        "--epochs",
        "1",
    ]);
    assert_fails_with(&o, &["manifest.json", "split `train` holds no meshes"]);

    // A corrupt manifest.
    std::fs::write(empty.join("manifest.json"), "[1, 2").unwrap();
    let o = met(&["eval", "--data", s(&empty), "--model", s(&out)]);
    assert_fails_with(&o, &["not found"]); // the model is checked first
    let o = met(&[
        "train",
        "--data",
        s(&empty),
        "--out",
        s(&out),
        "--epochs",
        "1",
    ]);
    assert_fails_with(&o, &["manifest.json", "not a valid met manifest"]);

    // Meshes without a single labelled face.
    let data = synthetic_data(dir.path(), 2, 1);
    for i in 0..2 {
        let p = data.join(format!("train/train{i:03}.safetensors"));
        let mut b = met::bundle::Bundle::load(&p).unwrap();
        b.labels.iter_mut().for_each(|l| *l = -1);
        b.save(&p).unwrap();
    }
    let o = met(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&out),
        "--epochs",
        "1",
    ]);
    assert_fails_with(&o, &["manifest.json", "no labelled faces"]);

    // A bundle listed in the manifest that is not a bundle.
    std::fs::write(data.join("train/train001.safetensors"), "junk").unwrap();
    let o = met(&[
        "train",
        "--data",
        s(&data),
        "--out",
        s(&out),
        "--epochs",
        "1",
    ]);
    assert_fails_with(&o, &["train001.safetensors", "not a valid met bundle"]);
    assert!(!out.exists(), "a failed start must not leave a run folder");
}

#[test]
fn bad_flags() {
    let dir = tempfile::tempdir().unwrap();
    let data = synthetic_data(dir.path(), 2, 1);
    let out = dir.path().join("run");
    let train = |flags: &[&str]| {
        let mut args = vec!["train", "--data", s(&data), "--out", s(&out)];
        args.extend(flags);
        met(&args)
    };
    let o = train(&["--batch-size", "2", "--micro-batch", "3"]);
    assert_fails_with(&o, &["--micro-batch 3 is larger than --batch-size 2"]);
    let o = train(&["--resume"]);
    assert_fails_with(&o, &["last", "no checkpoint to resume from"]);
    let cfg = dir.path().join("bad.json");
    std::fs::write(&cfg, r#"{"layers": 1, "depth": 3}"#).unwrap();
    let o = train(&["--config", s(&cfg)]);
    assert_fails_with(&o, &["bad.json", "unknown model config field `depth`"]);
    std::fs::write(&cfg, r#"{"in_dim": 28}"#).unwrap();
    let o = train(&["--config", s(&cfg)]);
    assert_fails_with(&o, &["train000.safetensors", "in_dim 28"]);
    let o = train(&["--tilt", "120"]);
    assert_fails_with(&o, &["--tilt", "give 0 (none) to 90 degrees"]);
    assert_eq!(o.status.code(), Some(2), "clap's usage status");
    let o = train(&["--jitter", "0.8"]);
    assert_fails_with(&o, &["--jitter", "give 0 (none) to 0.5 mean edge lengths"]);
    // clap's other refusals are folded onto one line too.
    let o = met(&["predict"]);
    assert_fails_with(
        &o,
        &[
            "required arguments",
            "--output <OUTPUT>",
            "Usage: met predict",
        ],
    );
    let o = met(&["train", "--data", s(&data), "--rotate", "sideways"]);
    assert_fails_with(&o, &["'sideways'", "possible values: none, up, axes, so3"]);
    let o = met(&["eval", "--bogus"]);
    assert_fails_with(&o, &["unexpected argument '--bogus'"]);
    #[cfg(not(feature = "cuda"))]
    {
        let o = met(&[
            "train",
            "--data",
            s(&data),
            "--out",
            s(&out),
            "--device",
            "cuda",
        ]);
        assert_fails_with(&o, &["--device cuda", "without CUDA"]);
    }
}

#[test]
fn missing_or_corrupt_model_directory() {
    let dir = tempfile::tempdir().unwrap();
    let data = synthetic_data(dir.path(), 2, 1);
    let mesh = dir.path().join("m.obj");
    std::fs::write(&mesh, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let labels = dir.path().join("labels.json");
    let nope = dir.path().join("no-model");
    let o = met(&["eval", "--data", s(&data), "--model", s(&nope)]);
    assert_fails_with(&o, &["no-model", "model directory not found"]);
    let o = met(&["predict", s(&mesh), "--model", s(&nope), "-o", s(&labels)]);
    assert_fails_with(&o, &["no-model", "model directory not found"]);

    let model = dir.path().join("model");
    std::fs::create_dir(&model).unwrap();
    let o = met(&["eval", "--data", s(&data), "--model", s(&model)]);
    assert_fails_with(&o, &["model", "not a model directory"]);
    std::fs::write(model.join("config.json"), "{\"format\": 3").unwrap();
    let o = met(&["predict", s(&mesh), "--model", s(&model), "-o", s(&labels)]);
    assert_fails_with(&o, &["config.json", "not a valid met model config"]);
    assert!(!labels.exists());
}
