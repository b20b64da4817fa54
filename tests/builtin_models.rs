//! The built-in models: each labels real meshes of its category (fixtures, in the repository)
//! well; `met predict` works without `--model`; unknown names are refused with the list; the
//! f16 weights label as the f32 weights they were made from.

use std::path::{Path, PathBuf};
use std::process::Command;

const MET: &str = env!("CARGO_BIN_EXE_met");

/// (built-in name, fixture set) for every model that must ship.
const MODELS: [(&str, &str); 4] = [
    ("aliens", "coseg_aliens"),
    ("chairs", "coseg_chairs"),
    ("human", "human_seg"),
    ("vases", "coseg_vases"),
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn met(args: &[&str]) -> std::process::Output {
    Command::new(MET)
        .args(args)
        .env("CANDLE_NUM_THREADS", "1")
        .output()
        .expect("run met")
}

/// Run met, which must fail with one line on stderr that says `says`; returns that stderr.
fn fails_in_one_line(args: &[&str], says: &str) -> String {
    let r = met(args);
    assert!(!r.status.success(), "met {args:?} succeeded");
    let err = String::from_utf8(r.stderr).unwrap();
    assert!(
        err.contains(says) && err.trim().lines().count() == 1,
        "{err}"
    );
    err
}

/// `met eval --model MODEL --data DATA EXTRA...`: its JSON report.
fn eval_json(model: &str, data: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["eval", "--model", model, "--data", data];
    args.extend_from_slice(extra);
    serde_json::from_str(&ok(&args)).unwrap()
}

/// [`eval_json`]'s each mesh's (source, area accuracy).
fn eval_per_mesh(model: &str, data: &str, extra: &[&str]) -> Vec<(String, f64)> {
    per_mesh(&eval_json(model, data, extra))
}

/// [`eval_json`]'s (area accuracy, loss).
fn eval_accuracy_and_loss(model: &str, data: &str, extra: &[&str]) -> (f64, f64) {
    let r = eval_json(model, data, extra);
    (
        r["area_accuracy"].as_f64().unwrap(),
        r["loss"].as_f64().unwrap(),
    )
}

fn ok(args: &[&str]) -> String {
    let out = met(args);
    assert!(
        out.status.success(),
        "met {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The fixture meshes of `set` prepared with the prep settings of its built-in model (the
/// number of eigenvectors and lambda differ between models).
fn prep(set: &str, dir: &Path) -> PathBuf {
    let name = MODELS
        .iter()
        .find(|m| m.1 == set)
        .expect("a built-in set")
        .0;
    let out = dir.join(set);
    prep_for(name, &root().join("fixtures/meshcnn").join(set), &out);
    out
}

/// `met prep SRC -o OUT` with the feature settings of the built-in model `name`.
fn prep_for(name: &str, src: &Path, out: &Path) {
    let info = met::builtin::find(name).unwrap().info().unwrap();
    let (e, h, b, l) = (
        info.prep.eigenvectors.to_string(),
        info.prep.hks.to_string(),
        info.prep.hks_basis.to_string(),
        info.prep.lambda.to_string(),
    );
    let (src, out_s) = (src.to_str().unwrap(), out.to_str().unwrap());
    let flags = [
        "--eigenvectors",
        &e,
        "--hks",
        &h,
        "--hks-basis",
        &b,
        "--lambda",
        &l,
    ];
    ok(&[&["prep", src, "-o", out_s][..], &flags].concat());
}

#[test]
fn met_models_lists_the_four() {
    let text = ok(&["models", "--json"]);
    let cards: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    let names: Vec<&str> = cards.iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names, MODELS.map(|m| m.0));
    let human = &cards[2];
    assert_eq!(human["default"], true);
    assert_eq!(human["classes"][0], "head");
    // human_seg mixes up axes: the human model tries all six unless told (`--up auto`).
    assert_eq!(human["up"], "auto");
    // ... and labels each as the mean over four headings (`--headings 4`).
    assert_eq!(human["headings"], 4);
    // Smoothing chosen on validation: human 8 steps, aliens 64 with crease 0.1, the others none.
    assert_eq!(human["smooth"], 8);
    assert_eq!(cards[0]["smooth"], 64);
    assert_eq!(cards[0]["smooth_crease"], 0.1);
    assert!(cards[1]["smooth"].is_null() && cards[3]["smooth"].is_null());
    // The minimum cut, chosen on validation (sessions 29-30): vases, aliens and human; not chairs.
    assert_eq!(
        (&cards[3]["cut"], &cards[3]["smooth_crease"]),
        (&8.0.into(), &0.1.into())
    );
    assert_eq!(cards[3]["cut_convex"], 0.2);
    assert_eq!(
        (&human["cut"], &human["smooth_crease"]),
        (&0.25.into(), &0.3.into())
    );
    assert_eq!(
        (&cards[0]["cut"], &cards[0]["cut_convex"]),
        (&16.0.into(), &0.0.into())
    );
    assert!(cards[1]["cut"].is_null());
    // The prep each model's data needs: vases lambda 4, the others DESIGN.md's 8.
    assert_eq!(cards[3]["prep"]["lambda"], 4.0);
    assert_eq!(cards[1]["prep"]["lambda"], 8.0);
    let table = ok(&["models"]);
    let vases = &table[table.find("\nvases").unwrap()..];
    assert!(vases.contains("data: met prep --lambda 4\n"), "{table}");
    for (c, (_, set)) in cards.iter().zip(MODELS) {
        // The card quotes the committed `met eval` result of its data set.
        let eval = std::fs::read_to_string(root().join("results").join(set).join("eval.json"));
        let eval: serde_json::Value = serde_json::from_str(&eval.unwrap()).unwrap();
        assert_eq!(c["test_area_accuracy"], eval["area_accuracy"], "{set}");
        assert_eq!(c["data_set"], set);
        // f16 storage was checked against f32 on the whole test split at export, and 8-bit
        // storage likewise where a model has 8-bit members.
        assert!(c["f16_label_agreement"].as_f64().unwrap() >= 0.999, "{c}");
        if let Some(q8) = c.get("q8_label_agreement") {
            assert!(q8.as_f64().unwrap() >= 0.999, "{c}");
        }
    }
}

/// `met eval` of built-in models on the fixture test meshes (fixtures/meshcnn/<set>/test: the
/// first three test meshes of each set, not picked by score): (source, area accuracy) per mesh.
fn fixture_scores(name: &str, set: &str, dir: &Path) -> Vec<(String, f64)> {
    let data = prep(set, dir);
    let report = ok(&["eval", "--model", name, "--data", data.to_str().unwrap()]);
    let report: serde_json::Value = serde_json::from_str(&report).unwrap();
    let per_mesh = per_mesh(&report);
    assert_eq!(per_mesh.len(), 3, "{name}: three test fixtures");
    eprintln!("{name}: {per_mesh:?}");
    per_mesh
}

fn per_mesh(report: &serde_json::Value) -> Vec<(String, f64)> {
    report["per_mesh"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            (
                m["source"].as_str().unwrap().to_string(),
                m["area_accuracy"].as_f64().unwrap(),
            )
        })
        .collect()
}

/// The COSEG models' best fixture mesh reaches 90% area-weighted accuracy.
#[test]
fn coseg_builtins_label_their_fixture_meshes() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, set) in [MODELS[0], MODELS[1], MODELS[3]] {
        let scores = fixture_scores(name, set, tmp.path());
        let best = scores.iter().map(|m| m.1).fold(0.0, f64::max);
        assert!(
            best >= 0.9,
            "{name}: area accuracy per fixture mesh {scores:?}"
        );
    }
}

/// Every built-in model (the f16 weights compiled into the binary) scores each fixture test
/// mesh as the committed `results/<set>/eval.json` (the f32 run's `met eval` on the whole test
/// split) says, within half a point: what the README's table claims is what the binary does.
/// (The human model is below the paper on the SHREC test split, 88.1%; on these three 91-94%.)
#[test]
fn builtins_reproduce_the_committed_per_mesh_scores() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, set) in MODELS {
        let eval = std::fs::read_to_string(root().join("results").join(set).join("eval.json"));
        let committed = per_mesh(&serde_json::from_str(&eval.unwrap()).unwrap());
        for (source, got) in fixture_scores(name, set, tmp.path()) {
            let want = committed.iter().find(|m| m.0 == source);
            let want = want
                .unwrap_or_else(|| panic!("{set}: {source} not in eval.json"))
                .1;
            assert!(
                (got - want).abs() <= 0.005,
                "{name} {source}: {got} vs committed {want}"
            );
        }
    }
}

/// The human model labels meshes of its training distribution (two fixture training meshes)
/// at 90% or more, as its validation accuracy (91-92%) says; the SHREC test meshes, other people
/// in other poses, are its weakness (88.1% on the test split).
#[test]
fn human_builtin_labels_its_training_fixture_meshes() {
    let tmp = tempfile::tempdir().unwrap();
    let data = prep("human_seg", tmp.path());
    let report = ok(&[
        "eval",
        "--model",
        "human",
        "--split",
        "train",
        "--data",
        data.to_str().unwrap(),
    ]);
    let scores = per_mesh(&serde_json::from_str(&report).unwrap());
    assert_eq!(scores.len(), 2, "{scores:?}");
    for (source, acc) in &scores {
        assert!(*acc >= 0.9, "human {source}: {acc} (all: {scores:?})");
    }
}

/// A dense scan of a body is not tessellated as MeshCNN's files are: prep's edge collapse (as
/// predict's) gives it a tessellation of its own. The human model's small members were trained
/// on such copies of the training bodies too (results/human_seg/tessellation_validation.txt);
/// the five fixture bodies, Loop-subdivided twice (24,000 faces, each labelled as its parent)
/// and prepared at the model's limits, are labelled right on 85% of their area or more each and
/// 89% on average (the built-in now: 88.3-93.5%, mean 91.0%; the one before, trained on the
/// files alone, failed it: 82.7-91.9%, mean 86.8%).
#[test]
fn human_builtin_labels_dense_re_tessellated_bodies() {
    let tmp = tempfile::tempdir().unwrap();
    let data = prep("human_seg", tmp.path());
    let dense = tmp.path().join("dense");
    std::fs::create_dir_all(dense.join("val")).unwrap();
    std::fs::write(dense.join("classes.txt"), "1\n2\n3\n4\n5\n6\n7\n8\n").unwrap();
    let mut count = 0;
    for split in ["train", "test"] {
        for entry in std::fs::read_dir(data.join(split)).unwrap() {
            let path = entry.unwrap().path();
            let b = met::bundle::Bundle::load(&path).unwrap();
            let f = b.num_faces();
            let mut mesh = met::mesh::Mesh {
                vertices: b
                    .vertices
                    .chunks(3)
                    .map(|p| [0, 1, 2].map(|k| f64::from(p[k])))
                    .collect(),
                faces: b
                    .faces
                    .chunks(3)
                    .map(|t| [0, 1, 2].map(|k| t[k] as u32))
                    .collect(),
            };
            let mut labels = b.labels[..f].to_vec();
            for _ in 0..2 {
                mesh = met::mesh::subdivide::loop_subdivide(&mesh);
                labels = labels.iter().flat_map(|&l| [l; 4]).collect();
            }
            let stem = path.file_stem().unwrap().to_str().unwrap();
            let mut obj = String::new();
            for p in &mesh.vertices {
                obj += &format!("v {} {} {}\n", p[0], p[1], p[2]);
            }
            for t in &mesh.faces {
                obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
            }
            std::fs::write(dense.join("val").join(format!("{stem}.obj")), obj).unwrap();
            let txt: String = labels.iter().map(|l| format!("{l}\n")).collect();
            std::fs::write(dense.join("val").join(format!("{stem}.txt")), txt).unwrap();
            count += 1;
        }
    }
    assert_eq!(count, 5, "two training and three test fixture bodies");
    let out = tmp.path().join("dense_prep");
    prep_for("human", &dense, &out);
    let report = ok(&[
        "eval",
        "--model",
        "human",
        "--split",
        "val",
        "--data",
        out.to_str().unwrap(),
    ]);
    let scores = per_mesh(&serde_json::from_str(&report).unwrap());
    eprintln!("human, dense bodies: {scores:?}");
    assert_eq!(scores.len(), 5);
    for (source, acc) in &scores {
        assert!(*acc >= 0.85, "human {source}: {acc} (all: {scores:?})");
    }
    let mean = scores.iter().map(|m| m.1).sum::<f64>() / scores.len() as f64;
    assert!(
        mean >= 0.89,
        "human, dense bodies: mean {mean} ({scores:?})"
    );
}

/// Every built-in labels a large mesh (an original COSEG chair, simplified on the way), the
/// vases model too: its lambda 4 would give a 1200-vertex mesh 300 clusters for the 256 rows
/// of its cluster embedding, so predict simplifies to 1024 vertices instead of refusing.
#[test]
fn every_builtin_labels_a_large_mesh() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = root().join("fixtures/coseg_original_sample/chairs/shapes/2.off");
    let input = met::mesh::load(&mesh).unwrap();
    let counts = [input.vertices.len(), input.faces.len()];
    assert!(counts[0] > 1200, "a mesh over the vertex limit: {counts:?}");
    for (name, _) in MODELS {
        let out = tmp.path().join(format!("{name}.json"));
        ok(&[
            "predict",
            mesh.to_str().unwrap(),
            "--model",
            name,
            "-o",
            out.to_str().unwrap(),
        ]);
        let labels: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        assert_eq!(
            labels["labels"].as_array().unwrap().len(),
            counts[1],
            "{name}"
        );
    }
}

#[test]
fn predict_without_model_uses_the_human_model() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = root().join("fixtures/meshcnn/human_seg/test/shrec__1.obj");
    let out = tmp.path().join("labels.json");
    ok(&[
        "predict",
        mesh.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let labels: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let faces = std::fs::read_to_string(&mesh)
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("f "))
        .count();
    assert_eq!(labels["labels"].as_array().unwrap().len(), faces);
    assert_eq!(labels["classes"][4], "torso");
    // Several parts, not one label everywhere.
    let mut seen = std::collections::BTreeSet::new();
    for l in labels["labels"].as_array().unwrap() {
        seen.insert(l.as_u64().unwrap());
    }
    assert!(seen.len() >= 6, "classes used: {seen:?}");
}

#[test]
fn z_up_file_turned_by_up_z_gets_the_y_up_labels() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = root().join("fixtures/meshcnn/coseg_chairs/test/0014.obj");
    // The same chair written Z-up: (x, y, z) -> (x, -z, y).
    let text = std::fs::read_to_string(&mesh).unwrap();
    let z_up: String = text
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(rest) => {
                let v: Vec<f64> = rest
                    .split_whitespace()
                    .map(|x| x.parse().unwrap())
                    .collect();
                format!("v {} {} {}\n", v[0], -v[2], v[1])
            }
            None => format!("{l}\n"),
        })
        .collect();
    let z_mesh = tmp.path().join("chair_z.obj");
    std::fs::write(&z_mesh, z_up).unwrap();
    let labels = |m: &Path, extra: &[&str]| -> Vec<u64> {
        let out = tmp.path().join("l.json");
        let mut args = vec!["predict", m.to_str().unwrap(), "--model", "chairs", "-o"];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(extra);
        ok(&args);
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        v["labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .collect()
    };
    let y = labels(&mesh, &[]);
    let z = labels(&z_mesh, &["--up", "z"]);
    let same = y.iter().zip(&z).filter(|(a, b)| a == b).count();
    assert_eq!(y.len(), z.len());
    assert!(
        same as f64 >= 0.999 * y.len() as f64,
        "{same} of {}",
        y.len()
    );
}

/// `met eval --turn axes` (each mesh to a random signed axis as up) with `--up auto` gives
/// the vases model back its unturned scores, and names the axis it took per mesh.
#[test]
fn eval_up_auto_undoes_turn_axes() {
    let tmp = tempfile::tempdir().unwrap();
    let data = prep("coseg_vases", tmp.path());
    let d = data.to_str().unwrap();
    let eval = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["eval", "--model", "vases", "--data", d];
        args.extend_from_slice(extra);
        serde_json::from_str(&ok(&args)).unwrap()
    };
    let plain = eval(&[]);
    let turned = eval(&["--turn", "axes", "--turn-seed", "0"]);
    let auto = eval(&["--turn", "axes", "--turn-seed", "0", "--up", "auto"]);
    let acc = |r: &serde_json::Value| r["area_accuracy"].as_f64().unwrap();
    assert!(
        acc(&turned) < acc(&plain) - 0.1,
        "turned {} plain {}",
        acc(&turned),
        acc(&plain)
    );
    assert!(
        (acc(&auto) - acc(&plain)).abs() < 0.01,
        "auto {} plain {}",
        acc(&auto),
        acc(&plain)
    );
    for m in auto["per_mesh"].as_array().unwrap() {
        assert!(m["up"].as_str().is_some_and(|u| u.len() == 2), "{m}");
    }
}

/// `met eval --turn any` (each mesh turned by a uniform random rotation, so stood on no file
/// axis) with `--up auto`, which also tries the surface's principal axes, gives the human model
/// back its unturned score on its two fixture training bodies (within a point), which the
/// bodies turned and labelled the files' way up (`--up y`) lose; auto names a direction, not an
/// axis. One heading (not the model's four): the up choice is what is tested, and four headings
/// made this the slowest test of the suite (112 s). Measured at 05f126e (release): plain 95.73,
/// the six axes alone (`--up axes`) 93.53, auto 95.30 with one heading. Since the small members
/// train on re-tessellated copies (session 37) the six axes lose little on these two (plain
/// 94.49, axes 94.34, auto 94.24; turned and labelled y-up 91.92), so the test holds auto's
/// recovery, the loss without it and auto's direction.
#[test]
fn eval_up_auto_undoes_turn_any_with_principal_axes() {
    let tmp = tempfile::tempdir().unwrap();
    let data = prep("human_seg", tmp.path());
    let d = data.to_str().unwrap();
    let eval = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "eval",
            "--model",
            "human",
            "--split",
            "train",
            "--data",
            d,
            "--headings",
            "1",
        ];
        args.extend_from_slice(extra);
        serde_json::from_str(&ok(&args)).unwrap()
    };
    let acc = |r: &serde_json::Value| r["area_accuracy"].as_f64().unwrap();
    let plain = acc(&eval(&["--up", "y"]));
    let any = ["--turn", "any", "--turn-seed", "0"];
    let files_way = acc(&eval(&[&any[..], &["--up", "y"]].concat()));
    let auto = eval(&[&any[..], &["--up", "auto"]].concat());
    assert!(
        (acc(&auto) - plain).abs() < 0.01 && files_way < plain - 0.015,
        "auto {} turned, labelled y-up {files_way}, plain {plain}",
        acc(&auto)
    );
    for m in auto["per_mesh"].as_array().unwrap() {
        assert!(m["up"].as_str().is_some_and(|u| u.starts_with('[')), "{m}");
    }
}

/// `met eval --headings K` averages the class probabilities over K headings: a model trained
/// for any heading scores about as well; 0 headings is refused in one line.
#[test]
fn eval_headings_averages_turned_passes() {
    let tmp = tempfile::tempdir().unwrap();
    let data = prep("coseg_vases", tmp.path());
    let d = data.to_str().unwrap();
    let acc = |extra: &[&str]| -> f64 {
        let mut args = vec!["eval", "--model", "vases", "--data", d];
        args.extend_from_slice(extra);
        let r: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
        r["area_accuracy"].as_f64().unwrap()
    };
    let (one, four) = (acc(&[]), acc(&["--headings", "4"]));
    assert!(
        (one - four).abs() < 0.02,
        "1 heading {one}, 4 headings {four}"
    );
    let args = ["eval", "--model", "vases", "--data", d, "--headings", "0"];
    fails_in_one_line(&args, "--headings 0");
}

/// `met eval --sign-flips K` averages over K sign patterns of the eigenvectors: a model trained
/// with random signs scores about as well, though not with the same probabilities (the flag
/// takes effect); 0 and 65 are refused in one line.
#[test]
fn eval_sign_flips_average_flipped_passes() {
    let tmp = tempfile::tempdir().unwrap();
    let data = prep("coseg_vases", tmp.path());
    let d = data.to_str().unwrap();
    let eval = |extra: &[&str]| eval_accuracy_and_loss("vases", d, extra);
    let ((one, loss_one), (four, loss_four)) = (eval(&[]), eval(&["--sign-flips", "4"]));
    assert!(
        (one - four).abs() < 0.02,
        "1 pattern {one}, 4 patterns {four}"
    );
    assert_ne!(loss_one, loss_four, "--sign-flips 4 changed nothing");
    for bad in ["0", "65"] {
        let args = ["eval", "--model", "vases", "--data", d, "--sign-flips", bad];
        fails_in_one_line(&args, &format!("--sign-flips {bad}"));
    }
}

/// `met eval --mirror` averages each mesh with its mirror image: the vases model, trained on
/// unmirrored vases, scores about as well (a mirrored vase is a vase), though not with the same
/// probabilities (the flag takes effect); `--mirror=false` is the mesh as given; `met predict
/// --mirror MESH` reads MESH as the mesh.
#[test]
fn eval_mirror_averages_the_mirror_image() {
    let tmp = tempfile::tempdir().unwrap();
    let data = prep("coseg_vases", tmp.path());
    let d = data.to_str().unwrap();
    let eval = |extra: &[&str]| eval_accuracy_and_loss("vases", d, extra);
    let (plain, mirrored) = (eval(&[]), eval(&["--mirror"]));
    assert!(
        (plain.0 - mirrored.0).abs() < 0.02,
        "as given {plain:?}, mirrored {mirrored:?}"
    );
    assert_ne!(plain.1, mirrored.1, "--mirror changed nothing");
    assert_eq!(eval(&["--mirror=false"]), plain);
    // A bare --mirror takes no value: the mesh after it is the mesh.
    let mesh = root().join("fixtures/meshcnn/coseg_vases/test/0014.obj");
    let out = tmp.path().join("labels.json");
    let (mesh, out) = (mesh.to_str().unwrap(), out.to_str().unwrap());
    ok(&["predict", "--mirror", mesh, "-o", out, "--model", "vases"]);
}

/// `met eval --smooth`: the aliens model's default (64 steps, crease 0.1) labels the fixture
/// meshes otherwise than `--smooth 0`, each within a few points; bad values are refused in one
/// line.
#[test]
fn eval_smooth_flags_change_the_labels() {
    let tmp = tempfile::tempdir().unwrap();
    let data = prep("coseg_aliens", tmp.path());
    let d = data.to_str().unwrap();
    let scores = |extra: &[&str]| eval_per_mesh("aliens", d, extra);
    let (smoothed, raw) = (scores(&[]), scores(&["--smooth", "0"]));
    assert_ne!(smoothed, raw);
    for (a, b) in smoothed.iter().zip(&raw) {
        assert!((a.1 - b.1).abs() < 0.05, "{a:?} {b:?}");
    }
    let args = ["eval", "--model", "aliens", "--data", d, "--smooth", "5000"];
    fails_in_one_line(&args, "--smooth 5000");
    let args = [
        "eval",
        "--model",
        "aliens",
        "--data",
        d,
        "--smooth-crease",
        "-0.1",
    ];
    fails_in_one_line(&args, "--smooth-crease -0.1");
    let mesh = root().join("fixtures/meshcnn/coseg_aliens/test/10.obj");
    let out = tmp.path().join("labels.json");
    let (mesh, out) = (mesh.to_str().unwrap(), out.to_str().unwrap());
    let args = [
        "predict",
        mesh,
        "-o",
        out,
        "--model",
        "aliens",
        "--smooth-crease",
        "nan",
    ];
    fails_in_one_line(&args, "--smooth-crease NaN");
}

/// `mesh` with every vertex v written as `turn(v)`.
fn write_turned(mesh: &Path, out: &Path, turn: impl Fn([f64; 3]) -> [f64; 3]) {
    let text = std::fs::read_to_string(mesh).unwrap();
    let turned: String = text
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(rest) => {
                let v: Vec<f64> = rest
                    .split_whitespace()
                    .map(|x| x.parse().unwrap())
                    .collect();
                let w = turn([v[0], v[1], v[2]]);
                format!("v {} {} {}\n", w[0], w[1], w[2])
            }
            None => format!("{l}\n"),
        })
        .collect();
    std::fs::write(out, turned).unwrap();
}

/// `mesh` (y up) written with its up direction along file axis `up` ("+x", "-z", ...): the
/// inverse of met's rotation to y up, so `--up auto` must name `up`.
fn write_with_up(mesh: &Path, up: &str, out: &Path) {
    write_turned(mesh, out, |[x, y, z]| match up {
        "+y" => [x, y, z],
        "-y" => [x, -y, -z],
        "+x" => [y, -x, z],
        "-x" => [-y, x, z],
        "+z" => [x, -z, y],
        "-z" => [x, z, -y],
        _ => unreachable!(),
    });
}

/// `met predict --headings 4` averages over 0, 90, 180 and 270 degrees about y, so a mesh
/// turned a quarter about y gets the same labels (the same four passes in another order);
/// with one heading it need not. 0 headings is refused in one line.
#[test]
fn predict_headings_make_labels_independent_of_a_quarter_turn() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = root().join("fixtures/meshcnn/coseg_aliens/test/23.obj");
    let quarter = tmp.path().join("quarter.obj");
    write_turned(&mesh, &quarter, |[x, y, z]| [z, y, -x]);
    let labels = |m: &Path, k: &str| -> Vec<u64> {
        let out = tmp.path().join("l.json");
        let m = m.to_str().unwrap();
        ok(&[
            "predict",
            m,
            "--model",
            "aliens",
            "--headings",
            k,
            "-o",
            out.to_str().unwrap(),
        ]);
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        v["labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| l.as_u64().unwrap())
            .collect()
    };
    let same = |a: &[u64], b: &[u64]| {
        a.iter().zip(b).filter(|(x, y)| x == y).count() as f64 / a.len() as f64
    };
    let (one, one_turned) = (labels(&mesh, "1"), labels(&quarter, "1"));
    let (four, four_turned) = (labels(&mesh, "4"), labels(&quarter, "4"));
    let (agree_one, agree_four) = (same(&one, &one_turned), same(&four, &four_turned));
    assert!(
        agree_four >= 0.999,
        "4 headings: {agree_four} (1 heading: {agree_one})"
    );
    let args = [
        "predict",
        mesh.to_str().unwrap(),
        "--headings",
        "0",
        "-o",
        "x.json",
    ];
    fails_in_one_line(&args, "--headings 0");
}

#[test]
fn up_auto_finds_the_up_axis_of_a_vase_and_an_alien() {
    let tmp = tempfile::tempdir().unwrap();
    for (model, set) in [("vases", "coseg_vases"), ("aliens", "coseg_aliens")] {
        let dir = root().join("fixtures/meshcnn").join(set).join("test");
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        let mesh = &files[0];
        let predict = |m: &Path, up: &str| -> serde_json::Value {
            let out = tmp.path().join("l.json");
            ok(&[
                "predict",
                m.to_str().unwrap(),
                "--model",
                model,
                "--up",
                up,
                "-o",
                out.to_str().unwrap(),
            ]);
            serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap()
        };
        let upright = predict(mesh, "y");
        assert!(upright.get("up").is_none(), "only --up auto names the axis");
        for up in ["+y", "-y", "+x", "-x", "+z", "-z"] {
            let turned = tmp.path().join(format!("turned{up}.obj"));
            write_with_up(mesh, up, &turned);
            let found = predict(&turned, "auto");
            assert_eq!(found["up"], up, "{model} {}", mesh.display());
            let (same, faces) = same_labels(&upright, &found);
            assert!(
                same as f64 >= 0.99 * faces as f64,
                "{model} {up}: {same} of {faces}"
            );
        }
    }
}

/// The vases model reads its labels off a minimum cut by default (`--smooth-crease 0.1 --cut 8
/// --cut-convex 0.2`, chosen on validation): `--cut 0` turns it off and changes the fixture
/// meshes' scores (measured: 99.34 / 100 / 85.52 with it, 98.34 / 98.96 / 85.06 without) but not
/// the loss, which is the probabilities' (the cut picks labels, it makes no probabilities);
/// `met models` lists the default; a bad weight or convex factor is refused in one line.
#[test]
fn vases_cut_default_can_be_turned_off_and_bad_weights_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let data = prep("coseg_vases", tmp.path());
    let d = data.to_str().unwrap();
    let scores = |extra: &[&str]| eval_per_mesh("vases", d, extra);
    let (cut, uncut) = (scores(&[]), scores(&["--cut", "0"]));
    assert_eq!(cut.len(), 3, "{cut:?}");
    let mean = |s: &[(String, f64)]| s.iter().map(|m| m.1).sum::<f64>() / s.len() as f64;
    assert!(mean(&cut) > mean(&uncut), "cut {cut:?}, none {uncut:?}");
    let loss = |extra: &[&str]| eval_accuracy_and_loss("vases", d, extra).1;
    assert_eq!(loss(&[]), loss(&["--cut", "0"]));
    assert!(ok(&["models"]).contains("--smooth-crease 0.1 --cut 8 --cut-convex 0.2"));
    for w in ["-1", "inf", "1e9"] {
        let args = ["eval", "--model", "vases", "--data", d, "--cut", w];
        fails_in_one_line(&args, "--cut");
    }
    for f in ["-0.5", "1.5"] {
        let args = ["eval", "--model", "vases", "--data", d, "--cut-convex", f];
        fails_in_one_line(&args, "--cut-convex");
    }
    let mesh = root().join("fixtures/meshcnn/coseg_vases/test/0014.obj");
    let out = tmp.path().join("labels.json");
    let (mesh, out) = (mesh.to_str().unwrap(), out.to_str().unwrap());
    let args = [
        "predict", mesh, "-o", out, "--model", "vases", "--cut", "nan",
    ];
    fails_in_one_line(&args, "--cut NaN");
}

/// A body tilted 45 degrees (about z, so up is (-0.707, 0.707, 0) in the file) is stood up by
/// `met predict --up auto` along its principal axis: labels.json names that direction (within
/// 10 degrees) and the labels are the upright file's (95% of faces).
#[test]
fn up_auto_stands_up_a_tilted_body() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = root().join(
        "fixtures/meshcnn/human_seg/train/MIT_animation__meshes_bouncing__meshes__mesh_0000.obj",
    );
    let tilted = tmp.path().join("tilted.obj");
    let c = 0.5f64.sqrt();
    write_turned(&mesh, &tilted, |[x, y, z]| {
        [c * x - c * y, c * x + c * y, z]
    });
    let predict = |m: &Path| -> serde_json::Value {
        let out = tmp.path().join("l.json");
        ok(&["predict", m.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap()
    };
    let (upright, found) = (predict(&mesh), predict(&tilted));
    assert_eq!(upright["up"], "+y");
    let up: Vec<f64> = found["up"]
        .as_str()
        .unwrap()
        .trim_matches(['[', ']'])
        .split(',')
        .map(|t| t.trim().parse().unwrap())
        .collect();
    let cos = -c * up[0] + c * up[1];
    assert!(cos > 10f64.to_radians().cos(), "up {up:?}");
    let (same, faces) = same_labels(&upright, &found);
    assert!(same as f64 >= 0.95 * faces as f64, "{same} of {faces}");
}

/// How many faces two labels.json give the same label, and of how many.
fn same_labels(a: &serde_json::Value, b: &serde_json::Value) -> (usize, usize) {
    let (a, b) = (
        a["labels"].as_array().unwrap(),
        b["labels"].as_array().unwrap(),
    );
    (a.iter().zip(b).filter(|(x, y)| x == y).count(), a.len())
}

#[test]
fn eval_refuses_data_of_another_signature_basis() {
    // The aliens built-in's signature sums over its 16 eigenpairs; bundles do not record the
    // basis, so only the manifest can tell data summed over 32 from it.
    let tmp = tempfile::tempdir().unwrap();
    let src = root().join("fixtures/meshcnn/coseg_aliens");
    let out = tmp.path().join("aliens_b32");
    let (src, out) = (src.to_str().unwrap(), out.to_str().unwrap());
    ok(&["prep", src, "-o", out, "--hks", "16", "--hks-basis", "32"]);
    let err = fails_in_one_line(
        &[
            "eval", "--data", out, "--model", "aliens", "--split", "test",
        ],
        "signature over 32 eigenpairs but the model with 16",
    );
    assert!(err.contains("manifest.json"), "{err}");
}

/// `met prep --sdf` writes one shape-diameter column after the eigenvectors (bundle metadata
/// `sdf`); a model that does not read it refuses the data, naming both layouts.
#[test]
fn prep_sdf_appends_the_shape_diameter_and_eval_names_the_layout() {
    let tmp = tempfile::tempdir().unwrap();
    let src = root().join("fixtures/meshcnn/coseg_chairs");
    let out = tmp.path().join("chairs_sdf");
    let (src, out) = (src.to_str().unwrap(), out.to_str().unwrap());
    ok(&["prep", src, "-o", out, "--sdf"]);
    let b = met::bundle::Bundle::load(&Path::new(out).join("test/0014.safetensors")).unwrap();
    let d = b.feature_dim();
    assert_eq!((b.meta.sdf, d), (1, 12 + 16 + 1));
    let vertices: Vec<[f64; 3]> = b
        .vertices
        .chunks_exact(3)
        .map(|v| [0, 1, 2].map(|a| f64::from(v[a])))
        .collect();
    let faces: Vec<[u32; 3]> = b
        .faces
        .chunks_exact(3)
        .map(|f| [0, 1, 2].map(|a| f[a] as u32))
        .collect();
    let (area, normal) = met::features::dual_graph::face_geometry(&vertices, &faces);
    let want = met::features::sdf::shape_diameter(&vertices, &faces, &normal, &area);
    let column: Vec<f32> = (0..faces.len())
        .map(|i| b.features[i * d + d - 1])
        .collect();
    let off = column
        .iter()
        .zip(&want)
        .filter(|(c, w)| (**c as f64 - **w).abs() > 1e-3)
        .count();
    // The bundle's vertices are the f64 ones rounded to f32: a ray grazing an edge may land
    // on the other side of it, so allow a few faces.
    assert!(
        off * 100 <= faces.len(),
        "{off} of {} faces differ",
        faces.len()
    );
    fails_in_one_line(
        &["eval", "--data", out, "--model", "chairs", "--split", "test"],
        "bundle has 12 + 16 + 0 + 1 feature columns (eigenvectors, signature, shape diameter) but the model reads 12 + 16 + 0 + 0",
    );
}

#[test]
fn unknown_model_name_lists_the_builtins() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = root().join("fixtures/meshcnn/coseg_chairs/test/0014.obj");
    let out = tmp.path().join("l.json");
    let (m, o) = (mesh.to_str().unwrap(), out.to_str().unwrap());
    let err = fails_in_one_line(&["predict", m, "--model", "tables", "-o", o], "tables");
    assert!(err.contains("aliens, chairs, human, vases"), "{err}");
    assert!(!out.exists());
}

/// Bytes of the `.safetensors` files under `dir`, recursively.
fn weight_bytes(dir: &Path) -> u64 {
    let mut total = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            total += weight_bytes(&path);
        } else if path.extension().is_some_and(|e| e == "safetensors") {
            total += std::fs::metadata(&path).unwrap().len();
        }
    }
    total
}

/// The repository's model weights (the built-ins, f16 but for one f32 member, and any weights
/// under results/) stay under 40 MB in all.
#[test]
fn model_weights_fit_the_40_mb_budget() {
    let bytes = weight_bytes(&root().join("models")) + weight_bytes(&root().join("results"));
    assert!(bytes < 40_000_000, "{bytes} bytes of model weights");
}

/// Every built-in is stored in f16 or 8 bits but member 1 of `vases`, kept in f32: the 40 MB
/// budget for model weights holds one small model in f32 beside the others. Converted to f16
/// the way `met::builtin::export` converts other models, it must give the same labels on at
/// least 99.9% of the faces of the vases fixtures. (Each model's stored copy was also compared
/// with its f32 run on the test split at export: `f16_label_agreement` or
/// `q8_label_agreement` in its card.json.)
#[test]
fn f16_labels_equal_f32_labels() {
    let (agreement, _) = stored_labels_agree(met::builtin::Storage::F16);
    assert!(agreement >= 0.999, "{agreement}");
}

/// The same for 8-bit storage (ggml's Q8_0 where the shape allows, f16 elsewhere), at about
/// a quarter of f32's size.
#[test]
fn q8_labels_equal_f32_labels() {
    let (agreement, bytes) = stored_labels_agree(met::builtin::Storage::Q8);
    assert!(agreement >= 0.999, "{agreement}");
    let f32_bytes = weight_bytes(&root().join("models/vases/1"));
    assert!(
        bytes * 100 < f32_bytes * 28,
        "{bytes} bytes against {f32_bytes} in f32"
    );
}

/// Label agreement of models/vases/1 (f32) with its copy exported as `storage`, on the vases
/// fixtures, and the copy's weight bytes.
fn stored_labels_agree(storage: met::builtin::Storage) -> (f64, u64) {
    let f32_dir = root().join("models/vases/1");
    assert!(
        stored_as(&f32_dir, &[safetensors::Dtype::F32]),
        "models/vases/1 is the f32 reference"
    );
    let tmp = tempfile::tempdir().unwrap();
    let data = prep("coseg_vases", tmp.path());
    let card = met::builtin::find("vases").unwrap().card().unwrap();
    let copy = tmp.path().join("copy");
    met::builtin::export(&f32_dir, None, &card, storage, &copy).unwrap();
    use safetensors::Dtype::{F16, I8};
    match storage {
        met::builtin::Storage::F16 => assert!(stored_as(&copy, &[F16])),
        met::builtin::Storage::Q8 => {
            assert!(stored_as(&copy, &[F16, I8]) && !stored_as(&copy, &[F16]))
        }
    }
    let device = candle_core::Device::Cpu;
    let a = met::ensemble::load(&f32_dir, &device).unwrap();
    let b = met::ensemble::load(&copy, &device).unwrap();
    assert_eq!((a.members.len(), b.members.len()), (1, 1));
    let prepared = met::data::PreparedData::open(&data).unwrap();
    let mut samples = prepared.load_split("test").unwrap();
    samples.extend(prepared.load_split("train").unwrap());
    let bundles: Vec<&met::bundle::Bundle> = samples.iter().map(|s| &s.bundle).collect();
    let agreement = met::builtin::label_agreement(&a, &b, &bundles, &device).unwrap();
    (agreement, weight_bytes(&copy))
}

/// Whether every tensor of the model directory `dir`'s weights is stored as one of `dtypes`.
fn stored_as(dir: &Path, dtypes: &[safetensors::Dtype]) -> bool {
    let bytes = std::fs::read(dir.join("model.safetensors")).unwrap();
    let stored = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    stored
        .tensors()
        .iter()
        .all(|(_, t)| dtypes.contains(&t.dtype()))
}

/// `--up-score shares` needs the class shares of the training area in the model's
/// config.json (`met train` writes them; models trained before it lack them): without them it
/// is refused in one line that says how to add them. The chairs built-in with its shares taken
/// out stands for such a model.
#[test]
fn up_score_shares_needs_the_models_class_area() {
    let mesh = root().join("fixtures/meshcnn/coseg_chairs/test");
    let first = std::fs::read_dir(&mesh)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let m = first.to_str().unwrap();
    // Into a temporary folder: were the refusal to go, the labels must not land in the tree.
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("old_chairs");
    std::fs::create_dir(&model).unwrap();
    for f in ["model.safetensors", "card.json"] {
        std::fs::copy(root().join("models/chairs").join(f), model.join(f)).unwrap();
    }
    let config = std::fs::read_to_string(root().join("models/chairs/config.json")).unwrap();
    let mut config: serde_json::Value = serde_json::from_str(&config).unwrap();
    assert!(config
        .as_object_mut()
        .unwrap()
        .remove("class_area")
        .is_some());
    std::fs::write(model.join("config.json"), config.to_string()).unwrap();
    let out = tmp.path().join("x.json");
    let args = [
        "predict",
        m,
        "--model",
        model.to_str().unwrap(),
        "--up",
        "auto",
        "--up-score",
        "shares",
        "-o",
        out.to_str().unwrap(),
    ];
    fails_in_one_line(&args, "class_area");
}
