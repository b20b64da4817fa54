//! End to end on real data: `met prep` the COSEG vases fixture (6 MeshCNN meshes), `met train`
//! a one-layer small model for two epochs, `met eval` it (with MeshCNN soft-edge accuracy),
//! `met predict` a test vase (labels and probabilities equal to the model run on its prepared
//! bundle) and the same vase subdivided 1-to-4 three times (64 000 faces, simplified by prep),
//! and check labels.json and the coloured PLY face by face; and the carry-back map of predict on
//! that subdivided vase, without a model.

mod common;
use common::*;
use met::mesh::subdivide::subdivide;
use met::mesh::Mesh;
use std::path::{Path, PathBuf};

fn fixture() -> PathBuf {
    common::fixture("vases_mini")
}

fn write_obj(p: &Path, v: &[[f64; 3]], f: &[[u32; 3]]) {
    use std::fmt::Write;
    let mut s = String::new();
    for x in v {
        let _ = writeln!(s, "v {} {} {}", x[0], x[1], x[2]);
    }
    for t in f {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(p, s).unwrap();
}

#[test]
fn prep_train_eval_predict_on_vases() {
    let dir = tempfile::tempdir().unwrap();
    let prepared = dir.path().join("prepared");
    let o = met(&["prep", s(&fixture()), "-o", s(&prepared)]);
    assert!(o.status.success(), "prep: {}", stderr(&o));

    let cfg = dir.path().join("one_layer.json");
    std::fs::write(&cfg, r#"{"layers": 1}"#).unwrap();
    let run = dir.path().join("run");
    let o = met(&[
        "train",
        "--data",
        s(&prepared),
        "--out",
        s(&run),
        "--preset",
        "small",
        "--config",
        s(&cfg),
        "--epochs",
        "2",
        "--batch-size",
        "2",
        "--micro-batch",
        "1",
        "--lr",
        "1e-3",
        "--attention",
        "compact",
        "--seed",
        "1",
    ]);
    assert!(o.status.success(), "train: {}", stderr(&o));
    let metrics = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    assert_eq!(metrics.lines().count(), 2, "{metrics}");

    let o = met(&[
        "eval",
        "--data",
        s(&prepared),
        "--model",
        s(&run),
        "--split",
        "test",
    ]);
    assert!(o.status.success(), "eval: {}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["meshes"], 2);
    assert_eq!(r["faces"], 2000);
    assert_eq!(r["classes"].as_array().unwrap().len(), 4);
    assert_eq!(r["soft_edge_meshes"], 2, "{}", r["soft_edge_skipped"]);
    for k in [
        "area_accuracy",
        "face_accuracy",
        "mean_iou",
        "soft_edge_accuracy",
    ] {
        let v = r[k].as_f64().unwrap_or(-1.0);
        assert!((0.0..=1.0).contains(&v), "{k} = {v}");
    }
    // Soft labels only add right answers to the hard ones (ties at boundaries).
    assert!(r["soft_edge_accuracy"].as_f64() >= r["area_accuracy"].as_f64().map(|a| a - 0.1));

    // The test vase as it is: labels.json equals the model run on the prepared bundle of the
    // same mesh, face for face, probabilities too (no simplification: input face i is bundle
    // face i).
    let original = fixture().join("test/0014.obj");
    let labels = dir.path().join("labels.json");
    let o = met(&[
        "predict",
        s(&original),
        "--model",
        s(&run),
        "-o",
        s(&labels),
        "--probabilities",
    ]);
    assert!(o.status.success(), "predict: {}", stderr(&o));
    let l = read_labels(&labels);
    let bundle = met::bundle::Bundle::load(&prepared.join("test/0014.safetensors")).unwrap();
    let want = bundle_probabilities(&run, &bundle);
    assert_eq!(l.labels.len(), 1000);
    let probs = l.probabilities.unwrap();
    assert_eq!(probs.len(), 1000);
    for (i, (p, q)) in probs.iter().zip(&want).enumerate() {
        assert_eq!(p.len(), 4);
        let d = p.iter().zip(q).fold(0f32, |m, (a, b)| m.max((a - b).abs()));
        assert!(d <= 1e-6, "face {i}: probabilities differ by {d}");
        assert_eq!(l.labels[i] as usize, argmax(q), "face {i}");
    }

    // The same vase subdivided three times: 64 000 faces, far over the model's 2412, so prep
    // simplifies it and predict carries the labels back to every face (the map itself is
    // checked by `carry_back_map_returns_the_labels`).
    let input = met::mesh::load(&original).unwrap();
    let mut m = Mesh {
        vertices: input.vertices.clone(),
        faces: input.faces.iter().map(|f| [f[0], f[1], f[2]]).collect(),
    };
    for _ in 0..3 {
        m = subdivide(&m);
    }
    assert_eq!(m.faces.len(), 64_000);
    let big = dir.path().join("big_vase.obj");
    write_obj(&big, &m.vertices, &m.faces);
    let ply = dir.path().join("colored.ply");
    let o = met(&[
        "predict",
        s(&big),
        "--model",
        s(&run),
        "-o",
        s(&labels),
        "--ply",
        s(&ply),
        "--probabilities",
    ]);
    assert!(o.status.success(), "predict: {}", stderr(&o));
    let l = read_labels(&labels);
    let children = l.labels;
    assert_eq!(children.len(), 64_000);
    assert!(children.iter().all(|&c| c < 4));
    assert_eq!(l.classes, ["1", "2", "3", "4"]);
    let probs = l.probabilities.unwrap();
    assert_eq!(probs.len(), 64_000);
    for (p, &c) in probs.iter().zip(&children).step_by(997) {
        assert_eq!(p.len(), 4);
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-4);
        assert_eq!(argmax(p), c as usize);
    }

    let mut file = std::fs::File::open(&ply).unwrap();
    let parsed = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new()
        .read_ply(&mut file)
        .unwrap();
    assert_eq!(parsed.payload["vertex"].len(), m.vertices.len());
    let faces = &parsed.payload["face"];
    assert_eq!(faces.len(), 64_000);
    let uchar = |p: &ply_rs_bw::ply::Property| match p {
        ply_rs_bw::ply::Property::UChar(x) => *x,
        other => panic!("colour is not uchar: {other:?}"),
    };
    for (face, &c) in faces.iter().zip(&children).step_by(101) {
        let rgb = [
            uchar(&face["red"]),
            uchar(&face["green"]),
            uchar(&face["blue"]),
        ];
        assert_eq!(rgb, met::output::PALETTE[c as usize]);
    }

    // A mesh that fails to load: one line naming the file.
    let broken = dir.path().join("broken.obj");
    std::fs::write(&broken, "v 0 0 0\nf 1 2 3\n").unwrap();
    let o = met(&["predict", s(&broken), "--model", s(&run), "-o", s(&labels)]);
    assert_fails_with(&o, &["broken.obj"]);
}

/// A labels.json.
fn read_labels(p: &Path) -> met::predict::Labels {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn argmax(p: &[f32]) -> usize {
    (0..p.len()).fold(0, |b, i| if p[i] > p[b] { i } else { b })
}

/// The run's best model on one prepared bundle, through the library: softmax per real face.
/// probabilities: [F][C]
fn bundle_probabilities(run: &Path, b: &met::bundle::Bundle) -> Vec<Vec<f32>> {
    let dev = candle_core::Device::Cpu;
    let loaded = met::checkpoint::load(run, &dev).unwrap();
    let batch = met::model::Batch::from_bundles(&[b], &dev).unwrap();
    let logits = loaded.members[0]
        .forward(&batch, loaded.info.attention, false)
        .unwrap();
    let p = candle_nn::ops::softmax_last_dim(&logits.squeeze(0).unwrap()).unwrap();
    let mut rows: Vec<Vec<f32>> = p.to_vec2().unwrap();
    rows.truncate(b.num_faces());
    rows
}

/// The map predict carries labels back through, without a model: the 64x subdivided test vase
/// with its children labelled as their parents, prepared (simplified to the limits, labels
/// transferred), and every input face given the label of the bundle face it maps to. The
/// children must get their parent's label back on >= 99.5% of the area (README, `met prep`).
#[test]
fn carry_back_map_returns_the_labels() {
    let root = fixture();
    let ds = met::dataset::Dataset::open(&root).unwrap();
    let item = ds.items.iter().find(|i| i.stem == "0014").unwrap();
    let input = met::mesh::load(&item.mesh).unwrap();
    let labels = ds.read_labels(item, &input).unwrap();
    let mut m = Mesh {
        vertices: input.vertices.clone(),
        faces: input.faces.iter().map(|f| [f[0], f[1], f[2]]).collect(),
    };
    for _ in 0..3 {
        m = subdivide(&m);
    }
    let children: Vec<i64> = (0..m.faces.len()).map(|i| labels[i / 64]).collect();
    let big = met::mesh::InputMesh {
        vertices: m.vertices.clone(),
        faces: m.faces.iter().map(|f| f.to_vec()).collect(),
    };
    let settings = met::prep::PrepSettings::default();
    let path = Path::new("big_vase.obj");
    let p = met::prep::prepare_mesh(big, Some(&children), &settings, path, "big", "test").unwrap();
    assert!(p.simplified);
    assert_eq!(p.input_to_face.len(), 64_000);
    let area = m.face_areas();
    let total: f64 = area.iter().sum();
    let kept: f64 = (0..64_000)
        .filter(|&i| p.bundle.labels[p.input_to_face[i] as usize] == children[i])
        .map(|i| area[i])
        .sum();
    eprintln!(
        "carry-back map: {:.2}% of the area keeps its label",
        100.0 * kept / total
    );
    assert!(
        kept / total >= 0.995,
        "{:.2}% of the area",
        100.0 * kept / total
    );
}
