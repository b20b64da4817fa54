//! `met train` flags that a run keeps: --stop-at ends a run early as an interruption would,
//! --keep-epochs keeps each epoch's model, and --resume continues with the run's own batch
//! size, micro-batch, lr and epoch count unless a flag overrides them, and with its own seed,
//! schedule, augmentation, label smoothing, teacher and groups (a flag asking for others is
//! refused).

use std::path::{Path, PathBuf};
use std::process::Command;

const MET: &str = env!("CARGO_BIN_EXE_met");

fn met(args: &[&str]) {
    let out = Command::new(MET)
        .args(args)
        .env("CANDLE_NUM_THREADS", "1")
        .output()
        .expect("run met");
    assert!(
        out.status.success(),
        "met {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs met, which must exit with status 1 (a refusal); returns its stderr.
fn met_refused(args: &[&str]) -> String {
    let out = Command::new(MET).args(args).output().expect("run met");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "met {args:?}: {err}");
    err
}

fn state(run: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(run.join("last/state.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// `met train` on data `d` into run `r`, 2 epochs of batch 2: the flags the tests add to.
fn two_epoch_run<'a>(d: &'a str, r: &'a str) -> [&'a str; 9] {
    [
        "train",
        "--data",
        d,
        "--out",
        r,
        "--epochs",
        "2",
        "--batch-size",
        "2",
    ]
}

/// fixtures/vases_mini prepared into `dir`/data; returns (data, `dir`/run).
fn prepared_vases_mini(dir: &Path) -> (PathBuf, PathBuf) {
    let fixture = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/vases_mini");
    let data = dir.join("data");
    met(&[
        "prep",
        fixture.to_str().unwrap(),
        "-o",
        data.to_str().unwrap(),
    ]);
    (data, dir.join("run"))
}

#[test]
fn stop_at_then_resume_keeps_the_runs_settings() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, run) = prepared_vases_mini(tmp.path());
    let (d, r) = (data.to_str().unwrap(), run.to_str().unwrap());
    met(&[
        "train",
        "--data",
        d,
        "--out",
        r,
        "--epochs",
        "3",
        "--stop-at",
        "1",
        "--batch-size",
        "2",
        "--micro-batch",
        "1",
        "--lr",
        "1e-3",
        "--weight-decay",
        "0.05",
        "--schedule",
        "cosine",
        "--rotate",
        "axes",
        "--no-translate",
        "--label-smoothing",
        "0.1",
        "--keep-epochs",
    ]);
    let s = state(&run);
    assert_eq!(s["epoch"], 1);
    // 4 training meshes, none held out at this size: 2 steps of 2.
    let steps_per_epoch = s["step"].as_u64().unwrap();
    assert_eq!(s["batch_size"], 2);
    assert_eq!(s["micro_batch"], 1);
    assert_eq!(s["optimizer"]["lr"], 1e-3);
    assert_eq!(s["optimizer"]["weight_decay"], 0.05);
    assert_eq!(s["schedule"], "cosine");
    assert_eq!(s["augment"]["rotate"], "axes");
    assert_eq!(s["augment"]["translate"], 0.0);
    assert_eq!(s["epochs"], 3);
    assert!((s["label_smoothing"].as_f64().unwrap() - 0.1).abs() < 1e-6);

    // Flags asking for another seed, schedule or augmentation are refused, not ignored.
    for (flags, what) in [
        (&["--rotate", "up"][..], "augmentation"),
        (
            &["--rotate", "axes", "--stretch", "0.1"][..],
            "augmentation",
        ),
        (&["--no-augment"][..], "augmentation"),
        (&["--seed", "3"][..], "seed"),
        (&["--label-smoothing", "0"][..], "--label-smoothing"),
    ] {
        let resume = ["train", "--data", d, "--out", r, "--resume"];
        let err = met_refused(&[&resume[..], flags].concat());
        assert!(
            err.trim().lines().count() == 1 && err.contains(&format!("run's own {what}")),
            "{flags:?}: {err}"
        );
    }
    assert_eq!(state(&run)["epoch"], 1, "a refused resume trained");

    // No --epochs: the run's 3, not the default 100 (which would also stretch its schedule).
    met(&[
        "train",
        "--data",
        d,
        "--out",
        r,
        "--resume",
        "--keep-epochs",
    ]);
    let s2 = state(&run);
    assert_eq!(s2["epoch"], 3);
    assert_eq!(s2["epochs"], 3);
    assert_eq!(s2["step"].as_u64().unwrap(), 3 * steps_per_epoch);
    for key in [
        "batch_size",
        "micro_batch",
        "optimizer",
        "schedule",
        "augment",
        "label_smoothing",
    ] {
        assert_eq!(s2[key], s[key], "{key} changed on resume");
    }
    // A run from before state.json held the epoch count needs --epochs to resume.
    let mut old = s2.clone();
    old.as_object_mut().unwrap().remove("epochs");
    let path = run.join("last/state.json");
    std::fs::write(&path, serde_json::to_string(&old).unwrap()).unwrap();
    let err = met_refused(&["train", "--data", d, "--out", r, "--resume"]);
    assert!(
        err.trim().lines().count() == 1
            && err.contains("last/state.json")
            && err.contains("give --epochs"),
        "{err}"
    );
    std::fs::write(&path, serde_json::to_string(&s2).unwrap()).unwrap();
    let lines = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 3);
    // --keep-epochs kept every epoch's model, before and after the resume; the last one is
    // last/'s.
    let kept: Vec<String> = std::fs::read_dir(run.join("epochs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    assert_eq!(kept, ["001", "002", "003"]);
    let weights = |dir: &Path| std::fs::read(dir.join("model.safetensors")).unwrap();
    assert_eq!(weights(&run.join("epochs/003")), weights(&run.join("last")));
    assert_ne!(weights(&run.join("epochs/001")), weights(&run.join("last")));
    assert!(run.join("epochs/002/config.json").exists());
}

/// `--val-split` validates on another split of the manifest (here the test split) instead of
/// a hold-out of the training split; the run keeps it on --resume, and `--warp`, `--tilt`,
/// `--jitter` and `--mirror` are kept too.
#[test]
fn val_split_validates_on_that_split_and_resume_keeps_it() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, run) = prepared_vases_mini(tmp.path());
    let (d, r) = (data.to_str().unwrap(), run.to_str().unwrap());
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("manifest.json")).unwrap())
            .unwrap();
    let test_split = manifest["splits"]["test"].as_array().unwrap().len();
    assert!(test_split > 0);
    let common = two_epoch_run(d, r);
    let mut first = common.to_vec();
    first.extend([
        "--val-split",
        "test",
        "--warp",
        "0.1",
        "--tilt",
        "20",
        "--jitter",
        "0.1",
        "--mirror",
        "--stop-at",
        "1",
    ]);
    met(&first);
    let s = state(&run);
    assert_eq!(s["val_split"], "test");
    let held_out = s["validation"].as_array().unwrap();
    assert_eq!(held_out.len(), test_split, "{held_out:?}");
    assert!(
        held_out
            .iter()
            .all(|v| v.as_str().unwrap().contains("test")),
        "{held_out:?}"
    );
    assert!((s["augment"]["warp"].as_f64().unwrap() - 0.1).abs() < 1e-6);
    assert_eq!(s["augment"]["tilt"].as_f64().unwrap(), 20.0);
    assert!((s["augment"]["jitter"].as_f64().unwrap() - 0.1).abs() < 1e-6);
    assert_eq!(s["augment"]["mirror"], true);
    // The model records its classes' mean shares of the training area (for --up auto).
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("last/config.json")).unwrap())
            .unwrap();
    let shares: Vec<f64> = config["class_area"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(shares.len(), config["classes"].as_array().unwrap().len());
    assert!(
        (shares.iter().sum::<f64>() - 1.0).abs() < 1e-9,
        "{shares:?}"
    );
    let mut resume = common.to_vec();
    resume.push("--resume");
    let mut cosine = resume.clone();
    cosine.extend(["--schedule", "cosine"]);
    let err = met_refused(&cosine);
    assert!(err.contains("run's own --schedule (constant)"), "{err}");
    // Another --jitter than the run's is refused too.
    let mut other_jitter = resume.clone();
    other_jitter.extend([
        "--warp", "0.1", "--tilt", "20", "--jitter", "0.2", "--mirror",
    ]);
    let err = met_refused(&other_jitter);
    assert!(err.contains("jitter"), "{err}");
    // The run's own augmentation flags again are accepted.
    resume.extend([
        "--warp", "0.1", "--tilt", "20", "--jitter", "0.1", "--mirror",
    ]);
    met(&resume);
    let s2 = state(&run);
    assert_eq!(s2["epoch"], 2);
    assert_eq!(s2["validation"], s["validation"]);
    assert_eq!(s2["augment"], s["augment"]);
    let metrics = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    for line in metrics.lines() {
        let m: serde_json::Value = serde_json::from_str(line).unwrap();
        assert!(m["val_accuracy"].as_f64().is_some(), "{line}");
    }
    // The training split itself, or a split the manifest lacks, is refused in one line.
    for (split, says) in [("train", "training split"), ("nope", "nope")] {
        let out = Command::new(MET)
            .args([
                "train",
                "--data",
                d,
                "--out",
                tmp.path().join("r2").to_str().unwrap(),
            ])
            .args(["--epochs", "1", "--val-split", split])
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(says) && err.trim().lines().count() == 1,
            "{err}"
        );
    }
}

/// A `--val-split` may list meshes of the training split too (to train on every mesh and keep
/// `last/`): they stay in training, and the run says so instead of calling them held out.
#[test]
fn val_split_inside_the_training_split_trains_on_every_mesh_and_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, run) = prepared_vases_mini(tmp.path());
    let path = data.join("manifest.json");
    let mut manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let train = manifest["splits"]["train"].as_array().unwrap().clone();
    manifest["splits"]["again"] = serde_json::json!([train[0]]);
    std::fs::write(&path, serde_json::to_string(&manifest).unwrap()).unwrap();
    let out = Command::new(MET)
        .args(["train", "--data", data.to_str().unwrap()])
        .args(["--out", run.to_str().unwrap(), "--epochs", "1"])
        .args(["--val-split", "again"])
        .env("CANDLE_NUM_THREADS", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let says = format!(
        "training on {} meshes (1 for validation, 1 of them also trained on)",
        train.len()
    );
    assert!(err.contains(&says), "{err}");
}

fn strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

fn train_loss(run: &Path, epoch: usize) -> f64 {
    let metrics = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    let line = metrics.lines().nth(epoch - 1).unwrap();
    let m: serde_json::Value = serde_json::from_str(line).unwrap();
    m["train_loss"].as_f64().unwrap()
}

/// `--teacher` mixes a trained model's probabilities into the loss; the run keeps the teacher
/// and its weight and temperature on --resume, and refuses others, a teacher of other classes,
/// and --distill without a teacher, each in one line.
#[test]
fn teacher_targets_enter_the_loss_and_resume_keeps_them() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, run) = prepared_vases_mini(tmp.path());
    let d = data.to_str().unwrap();
    let common = ["train", "--data", d, "--batch-size", "2", "--epochs", "2"];
    let with = |out: &Path, flags: &[&str]| -> Vec<String> {
        let mut args: Vec<String> = common.iter().map(|a| a.to_string()).collect();
        args.extend(["--out".into(), out.to_str().unwrap().into()]);
        args.extend(flags.iter().map(|a| a.to_string()));
        args
    };
    let (teacher, plain) = (tmp.path().join("teacher"), tmp.path().join("plain"));
    met(&strs(&with(&teacher, &["--seed", "5", "--stop-at", "1"])));
    met(&strs(&with(&plain, &["--stop-at", "1"])));
    let t = teacher.join("best");
    let t = t.to_str().unwrap();
    let taught = [
        "--teacher",
        t,
        "--distill",
        "0.7",
        "--distill-temperature",
        "3",
    ];
    met(&strs(&with(
        &run,
        &[&taught[..], &["--stop-at", "1"]].concat(),
    )));
    let s = state(&run);
    assert_eq!(s["distill"]["teacher"], t);
    assert_eq!(s["distill"]["weight"], 0.7);
    assert_eq!(s["distill"]["temperature"], 3.0);
    assert!(state(&plain).get("distill").is_none());
    // Same seed, same meshes and draws: only the teacher's term tells the losses apart.
    let (a, b) = (train_loss(&run, 1), train_loss(&plain, 1));
    assert!((a - b).abs() > 1e-3, "taught {a}, plain {b}");

    for flags in [
        &["--distill", "0.5"][..],
        &["--distill-temperature", "1"][..],
        &["--teacher", "vases"][..],
    ] {
        let err = met_refused(&strs(&with(&run, &[&["--resume"][..], flags].concat())));
        assert!(
            err.trim().lines().count() == 1 && err.contains("run's own distillation"),
            "{flags:?}: {err}"
        );
    }
    // A run without a teacher refuses one on resume.
    let err = met_refused(&strs(&with(&plain, &["--resume", "--teacher", t])));
    assert!(err.contains("run's own distillation (none)"), "{err}");
    // The run's own settings again are accepted, and the resumed run keeps them.
    met(&strs(&with(&run, &[&taught[..], &["--resume"]].concat())));
    let s2 = state(&run);
    assert_eq!(s2["epoch"], 2);
    assert_eq!(s2["distill"], s["distill"]);

    let fresh = tmp.path().join("fresh");
    let err = met_refused(&strs(&with(&fresh, &["--distill", "0.5"])));
    assert!(
        err.trim().lines().count() == 1 && err.contains("give --teacher"),
        "{err}"
    );
    // The built-in chairs model has 3 classes, the vases 4.
    let err = met_refused(&strs(&with(&fresh, &["--teacher", "chairs"])));
    assert!(
        err.trim().lines().count() == 1 && err.contains("chairs") && err.contains("classes"),
        "{err}"
    );
    // Out of range: clap's usage error (status 2).
    let out = Command::new(MET)
        .args(strs(&with(&fresh, &["--teacher", "t", "--distill", "0"])))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--distill"), "{err}");
}

/// `--groups` draws the training meshes by group: the run keeps the grouping and its cap on
/// --resume and refuses another cap; a file naming no training mesh is refused in one line
/// naming the file.
#[test]
fn groups_are_kept_on_resume_and_a_file_of_no_training_mesh_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, run) = prepared_vases_mini(tmp.path());
    let (d, r) = (data.to_str().unwrap(), run.to_str().unwrap());
    let fixture = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/vases_mini/train");
    let mut groups = serde_json::Map::new();
    for entry in std::fs::read_dir(fixture).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        // Every training vase in one group but 0001, which stands alone.
        let group = if name.starts_with("0001") { "a" } else { "b" };
        groups.insert(format!("train/{name}"), group.into());
    }
    let file = tmp.path().join("groups.json");
    std::fs::write(&file, serde_json::Value::Object(groups).to_string()).unwrap();
    let f = file.to_str().unwrap();
    let common = two_epoch_run(d, r);
    let mut first = common.to_vec();
    first.extend(["--groups", f, "--group-cap", "2", "--stop-at", "1"]);
    met(&first);
    let s = state(&run);
    assert_eq!(s["balance"]["cap"], 2);
    assert_eq!(s["balance"]["groups"]["train/0001.obj"], "a");
    let mut resume = common.to_vec();
    resume.push("--resume");
    let mut other_cap = resume.clone();
    other_cap.extend(["--groups", f, "--group-cap", "3"]);
    let err = met_refused(&other_cap);
    assert!(err.contains("--group-cap"), "{err}");
    let mut same = resume.clone();
    same.extend(["--groups", f]);
    met(&same);
    let s2 = state(&run);
    assert_eq!(
        (s2["epoch"].as_u64(), &s2["balance"]),
        (Some(2), &s["balance"])
    );
    std::fs::write(&file, r#"{"train/nope.obj": "a"}"#).unwrap();
    let out = tmp.path().join("r2");
    let err = met_refused(&[
        "train",
        "--data",
        d,
        "--out",
        out.to_str().unwrap(),
        "--groups",
        f,
    ]);
    assert!(
        err.contains("groups.json")
            && err.contains("names none")
            && err.trim().lines().count() == 1,
        "{err}"
    );
}
