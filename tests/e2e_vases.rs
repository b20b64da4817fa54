//! End to end on real data: `met prep` the COSEG vases fixture (6 MeshCNN meshes), `met train`
//! a one-layer small model for two epochs, `met eval` it (with MeshCNN soft-edge accuracy),
//! `met predict` a vase subdivided 1-to-4 three times (64 000 faces, simplified by prep), and
//! check labels.json and the coloured PLY face by face.

mod train_common;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use train_common::*;

fn fixture() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/vases_mini");
    assert!(
        p.join("train").is_dir(),
        "fixture {} is missing: the end-to-end test needs it",
        p.display()
    );
    p
}

/// Read the `v`/`f` lines of a MeshCNN OBJ (triangles, 1-based).
fn read_obj(p: &Path) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let (mut v, mut f) = (Vec::new(), Vec::new());
    for line in std::fs::read_to_string(p).unwrap().lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it.take(3).map(|x| x.parse().unwrap()).collect();
                v.push([c[0], c[1], c[2]]);
            }
            Some("f") => {
                let c: Vec<usize> = it
                    .take(3)
                    .map(|x| x.split('/').next().unwrap().parse::<usize>().unwrap() - 1)
                    .collect();
                f.push([c[0], c[1], c[2]]);
            }
            _ => {}
        }
    }
    (v, f)
}

/// 1-to-4 midpoint subdivision (shape unchanged, 4x the faces).
fn subdivide(v: &mut Vec<[f64; 3]>, f: &[[usize; 3]]) -> Vec<[usize; 3]> {
    let mut mid: HashMap<(usize, usize), usize> = HashMap::new();
    let mut out = Vec::with_capacity(4 * f.len());
    for t in f {
        let mut m = [0usize; 3];
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let key = (a.min(b), a.max(b));
            m[k] = *mid.entry(key).or_insert_with(|| {
                v.push([0, 1, 2].map(|c| 0.5 * (v[a][c] + v[b][c])));
                v.len() - 1
            });
        }
        out.push([t[0], m[0], m[2]]);
        out.push([m[0], t[1], m[1]]);
        out.push([m[2], m[1], t[2]]);
        out.push([m[0], m[1], m[2]]);
    }
    out
}

fn write_obj(p: &Path, v: &[[f64; 3]], f: &[[usize; 3]]) {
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

    augmentation_keeps_real_normals_consistent(&prepared);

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

    // A vase subdivided three times: 64 000 faces, far over the model's 2412.
    let (mut v, mut f) = read_obj(&fixture().join("test/0014.obj"));
    for _ in 0..3 {
        f = subdivide(&mut v, &f);
    }
    assert_eq!(f.len(), 64_000);
    let big = dir.path().join("big_vase.obj");
    write_obj(&big, &v, &f);
    let labels = dir.path().join("labels.json");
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
    let l: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&labels).unwrap()).unwrap();
    let lab = l["labels"].as_array().unwrap();
    assert_eq!(lab.len(), 64_000);
    assert!(lab.iter().all(|x| x.as_u64().is_some_and(|c| c < 4)));
    assert_eq!(l["classes"].as_array().unwrap().len(), 4);
    let probs = l["probabilities"].as_array().unwrap();
    assert_eq!(probs.len(), 64_000);
    for (p, &ref c) in probs.iter().zip(lab).step_by(997) {
        let p: Vec<f64> = p
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-4);
        let argmax = (0..4).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap();
        assert_eq!(argmax as u64, c.as_u64().unwrap());
    }

    let mut file = std::fs::File::open(&ply).unwrap();
    let parsed = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new()
        .read_ply(&mut file)
        .unwrap();
    assert_eq!(parsed.payload["vertex"].len(), v.len());
    let faces = &parsed.payload["face"];
    assert_eq!(faces.len(), 64_000);
    let uchar = |p: &ply_rs_bw::ply::Property| match p {
        ply_rs_bw::ply::Property::UChar(x) => *x,
        other => panic!("colour is not uchar: {other:?}"),
    };
    for (face, c) in faces.iter().zip(lab).step_by(101) {
        let rgb = [
            uchar(&face["red"]),
            uchar(&face["green"]),
            uchar(&face["blue"]),
        ];
        assert_eq!(rgb, met::output::PALETTE[c.as_u64().unwrap() as usize]);
    }

    // A mesh that fails to load: one line naming the file.
    let broken = dir.path().join("broken.obj");
    std::fs::write(&broken, "v 0 0 0\nf 1 2 3\n").unwrap();
    let o = met(&["predict", s(&broken), "--model", s(&run), "-o", s(&labels)]);
    assert_fails_with(&o, &["broken.obj"]);
}

/// On real prepared bundles: feature normals follow (v2 - v1) x (v3 - v1) before and after
/// augmentation, stay unit, and every eigenvector column keeps or flips its sign as a whole.
fn augmentation_keeps_real_normals_consistent(prepared: &Path) {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let path = prepared.join("train/0001.safetensors");
    let orig = met::bundle::Bundle::load(&path).unwrap();
    let d = orig.feature_dim();
    let check = |b: &met::bundle::Bundle| {
        for r in b.features.chunks_exact(d).take(b.num_faces()) {
            let u = [0, 1, 2].map(|k| r[3 + k] - r[k]);
            let w = [0, 1, 2].map(|k| r[6 + k] - r[k]);
            let c = [
                u[1] * w[2] - u[2] * w[1],
                u[2] * w[0] - u[0] * w[2],
                u[0] * w[1] - u[1] * w[0],
            ];
            let len = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            let n = &r[9..12];
            let nl = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((nl - 1.0).abs() < 1e-3, "normal length {nl}");
            if len > 1e-6 {
                let cos = (0..3).map(|k| n[k] * c[k] / len).sum::<f32>();
                assert!(cos > 0.999, "normal off the face by cos {cos}");
            }
        }
    };
    check(&orig);
    let mut b = orig.clone();
    met::augment::augment(&mut b, &met::augment::AugmentSettings::default(), &mut rng);
    check(&b);
    for e in 12..d {
        let col = |x: &met::bundle::Bundle| -> Vec<f32> {
            x.features
                .chunks_exact(d)
                .take(x.num_faces())
                .map(|r| r[e])
                .collect()
        };
        let (a, z) = (col(&orig), col(&b));
        assert!(
            a == z || a.iter().zip(&z).all(|(p, q)| *p == -*q),
            "eigenvector column {e} not kept or flipped as a whole"
        );
    }
}
