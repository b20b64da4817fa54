//! `met eval` figures worked out by hand: a model forced to answer class 0 everywhere must score
//! each mesh's class-0 area share, and the IoU, confusion and soft-edge figures that follow from
//! it; the ground-truth labels must score a soft-edge accuracy of 1.

mod common;

use common::*;
use met::bundle::Bundle;
use met::dataset::meshcnn_edges;
use std::path::Path;

fn faces(b: &Bundle) -> Vec<[u32; 3]> {
    b.faces
        .chunks_exact(3)
        .map(|c| [c[0] as u32, c[1] as u32, c[2] as u32])
        .collect()
}

/// Set the head's last layer of the model in `dir` to answer class 0 for every face: zero
/// weights, bias (10, 0, 0, ...).
fn force_class_0(dir: &Path) {
    use candle_core::{Device, Tensor};
    let path = dir.join("model.safetensors");
    let mut t = candle_core::safetensors::load(&path, &Device::Cpu).unwrap();
    let w = t["head.1.weight"].zeros_like().unwrap();
    let c = t["head.1.bias"].dims1().unwrap();
    let bias: Vec<f32> = (0..c).map(|i| if i == 0 { 10.0 } else { 0.0 }).collect();
    t.insert("head.1.weight".into(), w);
    t.insert(
        "head.1.bias".into(),
        Tensor::new(bias, &Device::Cpu).unwrap(),
    );
    candle_core::safetensors::save(&t, &path).unwrap();
}

#[test]
fn constant_class_0_scores_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let root = fixture("meshcnn/coseg_vases");
    let prepared = dir.path().join("prepared");
    let o = met(&["prep", s(&root), "-o", s(&prepared)]);
    assert!(o.status.success(), "{}", text(&o));
    let run = dir.path().join("run");
    let cfg = tiny_config(dir.path());
    let o = met(&[
        "train",
        "--data",
        s(&prepared),
        "--out",
        s(&run),
        "--config",
        s(&cfg),
        "--epochs",
        "1",
        "--seed",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    force_class_0(&run.join("best"));
    let o = met(&[
        "eval",
        "--data",
        s(&prepared),
        "--model",
        s(&run),
        "--split",
        "test",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();

    // By hand, from the test bundles and their .seseg files.
    let c = 4;
    let (mut share0, mut soft0) = (Vec::new(), Vec::new());
    let mut count = vec![0u64; c];
    for stem in ["0014", "0021", "0022"] {
        let b = Bundle::load(&prepared.join(format!("test/{stem}.safetensors"))).unwrap();
        let f = b.num_faces();
        let (lab, area) = (&b.labels[..f], &b.area[..f]);
        let labelled: f64 = area.iter().map(|&a| a as f64).sum();
        assert!(lab.iter().all(|&l| (0..c as i64).contains(&l)));
        let a0: f64 = (0..f)
            .filter(|&i| lab[i] == 0)
            .map(|i| area[i] as f64)
            .sum();
        share0.push(a0 / labelled);
        for &l in lab {
            count[l as usize] += 1;
        }
        // MeshCNN soft-edge accuracy with every face answering 0: the edges whose soft label
        // of class 0 is > 0, each weighing a third of its faces' areas, over the mesh area.
        let soft = met::metrics::read_seseg(&root.join(format!("sseg/{stem}.seseg"))).unwrap();
        let tris = faces(&b);
        let edges = meshcnn_edges(&tris);
        assert_eq!(edges.len(), soft.len());
        let id: std::collections::HashMap<_, _> =
            edges.iter().enumerate().map(|(i, &e)| (e, i)).collect();
        let mut weight = vec![0f64; edges.len()];
        for (t, &a) in tris.iter().zip(area) {
            for i in 0..3 {
                let (p, q) = (t[i], t[(i + 1) % 3]);
                weight[id[&[p.min(q), p.max(q)]]] += a as f64 / 3.0;
            }
        }
        let right: f64 = (0..edges.len())
            .filter(|&e| soft[e][0] > 0.0)
            .map(|e| weight[e])
            .sum();
        soft0.push(right / labelled);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let total: u64 = count.iter().sum();
    let close = |key: &str, want: f64| {
        let got = r[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key}: {}", r[key]));
        assert!((got - want).abs() <= 1e-6, "{key}: {got}, by hand {want}");
    };
    assert!(
        count.iter().all(|&n| n > 0),
        "every class present: {count:?}"
    );
    assert_eq!(r["meshes"], 3);
    assert_eq!(r["faces"], total);
    close("area_accuracy", mean(&share0));
    close("face_accuracy", count[0] as f64 / total as f64);
    // Class 0: its faces over all faces (every face is predicted 0); the others: 0.
    let iou: Vec<f64> = r["iou"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(iou.len(), c);
    assert!(
        (iou[0] - count[0] as f64 / total as f64).abs() <= 1e-12,
        "{iou:?}"
    );
    assert!(iou[1..].iter().all(|&x| x == 0.0), "{iou:?}");
    close("mean_iou", iou[0] / c as f64);
    let confusion: Vec<Vec<u64>> = serde_json::from_value(r["confusion"].clone()).unwrap();
    let want: Vec<Vec<u64>> = (0..c)
        .map(|t| (0..c).map(|p| if p == 0 { count[t] } else { 0 }).collect())
        .collect();
    assert_eq!(confusion, want);
    assert_eq!(r["soft_edge_meshes"], 3);
    close("soft_edge_accuracy", mean(&soft0));
    // Each mesh's own figures too.
    assert_eq!(r["per_mesh"].as_array().unwrap().len(), 3);
    for (m, want) in r["per_mesh"].as_array().unwrap().iter().zip(&share0) {
        assert!(
            (m["area_accuracy"].as_f64().unwrap() - want).abs() <= 1e-6,
            "{m}"
        );
    }
}

#[test]
fn ground_truth_scores_soft_edge_1() {
    let settings = met::prep::PrepSettings::default();
    for set in ["coseg_chairs", "coseg_vases", "coseg_aliens", "human_seg"] {
        let root = fixture(&format!("meshcnn/{set}"));
        let ds = met::dataset::Dataset::open(&root).unwrap();
        assert_eq!(ds.items.len(), 5);
        for item in &ds.items {
            let b = met::prep::prepare_item(&ds, item, &settings)
                .unwrap()
                .bundle;
            let f = b.num_faces();
            let truth: Vec<u32> = b.labels[..f].iter().map(|&l| l as u32).collect();
            let soft =
                met::metrics::read_seseg(&root.join(format!("sseg/{}.seseg", item.stem))).unwrap();
            let acc =
                met::metrics::soft_edge_accuracy(&faces(&b), &truth, &b.area[..f], &soft).unwrap();
            assert!((acc - 1.0).abs() <= 1e-6, "{set}/{}: {acc}", item.stem);
        }
    }
}
