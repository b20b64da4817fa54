//! A synthetic prepared data set for the train/eval tests: bumpy grids labelled by side, small
//! enough that a forward pass takes milliseconds.

use met::bundle::{Bundle, BundleMeta};
use met::prep::{Manifest, PrepSettings};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub const E: usize = 4;
pub const PAD: usize = 160;

/// A (w x h)-square grid bent into z = amp * sin(2x + phase), triangulated; labels: 0 left of
/// x = shift, 1 right of it; clusters: 2 x 2 squares. Padded to `PAD` rows.
pub fn grid_bundle(split: &str, stem: &str, w: usize, h: usize, phase: f32, shift: f32) -> Bundle {
    let vid = |i: usize, j: usize| (j * (w + 1) + i) as i64;
    let mut vertices = Vec::new();
    for j in 0..=h {
        for i in 0..=w {
            let x = -1.0 + 2.0 * i as f32 / w as f32;
            let y = -1.0 + 2.0 * j as f32 / h as f32;
            vertices.extend([x, y, 0.3 * (2.0 * x + phase).sin()]);
        }
    }
    let mut faces = Vec::new();
    let mut cluster = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let c = ((j / 2) * w.div_ceil(2) + i / 2) as i64;
            faces.extend([vid(i, j), vid(i + 1, j), vid(i, j + 1)]);
            faces.extend([vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)]);
            cluster.extend([c, c]);
        }
    }
    let f = faces.len() / 3;
    assert!(f <= PAD);
    let m = w.div_ceil(2) * h.div_ceil(2);
    let d = 12 + E;
    let (mut features, mut area, mut labels) =
        (vec![0f32; PAD * d], vec![0f32; PAD], vec![-1i64; PAD]);
    // Dual graph through shared edges.
    let mut by_edge: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
    for fi in 0..f {
        let t = &faces[3 * fi..3 * fi + 3];
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(fi);
        }
    }
    let mut nb: Vec<Vec<i64>> = vec![Vec::new(); f];
    for fs in by_edge.values() {
        for &a in fs {
            for &b in fs {
                if a != b {
                    nb[a].push(b as i64);
                }
            }
        }
    }
    let k = 3;
    let mut neighbors = vec![-1i64; PAD * k];
    for (fi, list) in nb.iter_mut().enumerate() {
        list.sort_unstable();
        for (s, &j) in list.iter().enumerate() {
            neighbors[fi * k + s] = j;
        }
    }
    for fi in 0..f {
        let p: Vec<[f32; 3]> = (0..3)
            .map(|c| {
                let v = faces[3 * fi + c] as usize;
                [vertices[3 * v], vertices[3 * v + 1], vertices[3 * v + 2]]
            })
            .collect();
        let u = [0, 1, 2].map(|c| p[1][c] - p[0][c]);
        let v = [0, 1, 2].map(|c| p[2][c] - p[0][c]);
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let row = &mut features[fi * d..(fi + 1) * d];
        for c in 0..3 {
            row[c..]
                .iter_mut()
                .step_by(3)
                .take(3)
                .zip(&p)
                .for_each(|(x, q)| *x = q[c]);
            row[9 + c] = n[c] / len;
        }
        let cx = (p[0][0] + p[1][0] + p[2][0]) / 3.0;
        let cy = (p[0][1] + p[1][1] + p[2][1]) / 3.0;
        for e in 0..E {
            row[12 + e] = ((e + 1) as f32 * cx + e as f32 * cy).cos() * 0.3;
        }
        area[fi] = len / 2.0;
        labels[fi] = (cx > shift) as i64;
    }
    let mut cl = vec![-1i64; PAD];
    cl[..f].copy_from_slice(&cluster);
    let mut valid = vec![0u8; PAD];
    valid[..f].iter_mut().for_each(|x| *x = 1);
    Bundle {
        meta: BundleMeta {
            version: met::bundle::VERSION,
            source: format!("{split}/{stem}.obj"),
            split: split.into(),
            num_faces: f,
            num_vertices: vertices.len() / 3,
            num_clusters: m,
            eigenvectors: E,
            lambda: 8.0,
            hks: 0,
            sdf: 0,
            standardise: Default::default(),
        },
        n: PAD,
        k,
        features,
        neighbors,
        cluster: cl,
        valid,
        area,
        labels,
        vertices,
        faces,
    }
}

/// Write a prepared folder with `train` and `test` grids; returns its path.
pub fn synthetic_data(dir: &Path, n_train: usize, n_test: usize) -> PathBuf {
    let out = dir.join("prepared");
    let mut splits = BTreeMap::new();
    for (split, n) in [("train", n_train), ("test", n_test)] {
        let mut list = Vec::new();
        for i in 0..n {
            let stem = format!("{split}{i:03}");
            let b = grid_bundle(
                split,
                &stem,
                8,
                8 + i % 2,
                i as f32 * 0.7,
                (i as f32 * 0.37).sin() * 0.2,
            );
            let rel = format!("{split}/{stem}.safetensors");
            b.save(&out.join(&rel)).unwrap();
            list.push(rel);
        }
        splits.insert(split.to_string(), list);
    }
    write_manifest(&out, splits);
    out
}

pub fn write_manifest(out: &Path, splits: BTreeMap<String, Vec<String>>) {
    let settings = PrepSettings {
        pad_to: PAD,
        max_faces: PAD,
        eigenvectors: E,
        ..PrepSettings::default()
    };
    let manifest = Manifest {
        format: "met-manifest".into(),
        version: 1,
        layout: "meshcnn".into(),
        root: out.join("root").display().to_string(),
        classes: vec!["left".into(), "right".into()],
        settings,
        splits,
        failed: Vec::new(),
    };
    met::atomic::write_json(&out.join("manifest.json"), &manifest).unwrap();
}

/// A tiny model config (one layer, narrow) for fast tests.
pub fn tiny_config(dir: &Path) -> PathBuf {
    let p = dir.join("tiny.json");
    std::fs::write(&p, r#"{"d_t": 32, "d_p": 32, "layers": 1, "heads": 2}"#).unwrap();
    p
}
