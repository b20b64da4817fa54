//! met::features against the numpy/scipy/scikit-learn reference values in
//! fixtures/reference (see its README): neighbours, areas, coordinates and normals,
//! eigenvalues, eigenvector subspaces and Ward partitions, for every reference mesh.

mod common;

use met::features::{self, FeatureSettings};
use met::mesh::Mesh;
use safetensors::SafeTensors;
use std::collections::HashMap;
use std::path::Path;

/// Minimal OBJ reader for the MeshCNN files ('v x y z', 'f a b c', 1-based, triangles), so this
/// test checks the features alone, independent of the mesh loader.
fn read_obj(path: &Path) -> Mesh {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut mesh = Mesh::default();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it.take(3).map(|s| s.parse().unwrap()).collect();
                mesh.vertices.push([c[0], c[1], c[2]]);
            }
            Some("f") => {
                let c: Vec<u32> = it
                    .map(|s| s.split('/').next().unwrap().parse::<u32>().unwrap() - 1)
                    .collect();
                assert_eq!(c.len(), 3, "{}: non-triangle face", path.display());
                mesh.faces.push([c[0], c[1], c[2]]);
            }
            _ => {}
        }
    }
    mesh
}

struct Reference {
    meta: HashMap<String, String>,
    tensors: HashMap<String, (Vec<usize>, Vec<u8>, safetensors::Dtype)>,
}

impl Reference {
    fn load(path: &Path) -> Self {
        let bytes = std::fs::read(path).unwrap();
        let (_, meta) = SafeTensors::read_metadata(&bytes).unwrap();
        let meta = meta.metadata().clone().unwrap_or_default();
        let st = SafeTensors::deserialize(&bytes).unwrap();
        let tensors = st
            .tensors()
            .into_iter()
            .map(|(name, t)| (name, (t.shape().to_vec(), t.data().to_vec(), t.dtype())))
            .collect();
        Self { meta, tensors }
    }
    fn f64s(&self, name: &str) -> (Vec<usize>, Vec<f64>) {
        let (shape, data, dtype) = &self.tensors[name];
        assert_eq!(*dtype, safetensors::Dtype::F64, "{name}");
        let v = data
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()));
        (shape.clone(), v.collect())
    }
    fn i64s(&self, name: &str) -> (Vec<usize>, Vec<i64>) {
        let (shape, data, dtype) = &self.tensors[name];
        assert_eq!(*dtype, safetensors::Dtype::I64, "{name}");
        let v = data
            .chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()));
        (shape.clone(), v.collect())
    }
    fn meta_usize(&self, key: &str) -> usize {
        self.meta[key].parse().unwrap()
    }
}

/// |a - b| <= tol, false for NaN.
fn within(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Labels renumbered by first occurrence: equal vectors <=> identical partitions.
fn canonical(labels: &[i64]) -> Vec<usize> {
    let mut map = HashMap::new();
    labels
        .iter()
        .map(|l| {
            let next = map.len();
            *map.entry(*l).or_insert(next)
        })
        .collect()
}

/// Adjusted Rand index of two labelings (Hubert & Arabie).
fn adjusted_rand_index(a: &[i64], b: &[i64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let pairs = |x: f64| x * (x - 1.0) / 2.0;
    let mut table: HashMap<(i64, i64), f64> = HashMap::new();
    let mut rows: HashMap<i64, f64> = HashMap::new();
    let mut cols: HashMap<i64, f64> = HashMap::new();
    for (&x, &y) in a.iter().zip(b) {
        *table.entry((x, y)).or_default() += 1.0;
        *rows.entry(x).or_default() += 1.0;
        *cols.entry(y).or_default() += 1.0;
    }
    let index: f64 = table.values().map(|&n| pairs(n)).sum();
    let sa: f64 = rows.values().map(|&n| pairs(n)).sum();
    let sb: f64 = cols.values().map(|&n| pairs(n)).sum();
    let expected = sa * sb / pairs(a.len() as f64);
    let max = (sa + sb) / 2.0;
    if max == expected {
        return 1.0;
    }
    (index - expected) / (max - expected)
}

/// Residual norm of the projection of unit vector r onto the span of the orthonormal columns.
fn projection_residual(r: &[f64], columns: &[Vec<f64>]) -> f64 {
    let mut res = r.to_vec();
    for c in columns {
        let dot: f64 = r.iter().zip(c).map(|(a, b)| a * b).sum();
        res.iter_mut().zip(c).for_each(|(x, y)| *x -= dot * y);
    }
    res.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[test]
fn ari_of_known_partitions() {
    assert_eq!(adjusted_rand_index(&[0, 0, 1, 1], &[5, 5, 2, 2]), 1.0);
    let v = adjusted_rand_index(&[0, 0, 1, 1], &[0, 1, 0, 1]);
    assert!((v - (-0.5)).abs() < 1e-12, "{v}");
}

#[test]
fn every_reference_mesh_matches() {
    let files = common::reference_files();

    let settings = FeatureSettings::default();
    let e = settings.eigenvectors;
    let width = 12 + e;
    let mut failures = Vec::new();
    let mut identical_pipeline = 0;
    let mut identical_on_reference_rows = 0;
    let (mut worst_eig, mut worst_span, mut worst_ari) = (0.0f64, 0.0f64, 1.0f64);
    for file in &files {
        let name = file.file_name().unwrap().to_string_lossy().to_string();
        let r = Reference::load(file);
        let mesh = read_obj(&common::reference_data().join(&r.meta["mesh"]));
        let f = mesh.faces.len();
        assert_eq!(f, r.meta_usize("num_faces"), "{name}");
        let got = features::compute(&mesh, &settings).unwrap_or_else(|err| panic!("{name}: {err}"));
        let mut fail = |what: String| failures.push(format!("{name}: {what}"));

        // neighbours
        let (nshape, nref) = r.i64s("neighbors");
        let k = nshape[1];
        for i in 0..f {
            let want: Vec<i64> = nref[i * k..(i + 1) * k]
                .iter()
                .copied()
                .filter(|&x| x >= 0)
                .collect();
            let have: Vec<i64> = got.neighbors[i].iter().map(|&x| x as i64).collect();
            if want != have {
                fail(format!("face {i}: neighbours {have:?}, reference {want:?}"));
                break;
            }
        }
        if got.num_components != r.meta_usize("connected_components") {
            fail(format!(
                "components {} vs {}",
                got.num_components, r.meta["connected_components"]
            ));
        }

        // areas and the first 12 feature columns
        let (_, aref) = r.f64s("area");
        if let Some(i) = (0..f).find(|&i| !within(got.area[i], aref[i], 1e-6)) {
            fail(format!("area of face {i}: {} vs {}", got.area[i], aref[i]));
        }
        let (fshape, fref) = r.f64s("features");
        assert_eq!(fshape, vec![f, width], "{name}");
        'outer: for i in 0..f {
            for c in 0..12 {
                let (a, b) = (got.features[i * width + c] as f64, fref[i * width + c]);
                if !within(a, b, 1e-6) {
                    fail(format!("feature [{i}, {c}]: {a} vs {b}"));
                    break 'outer;
                }
            }
        }
        assert!(
            got.features.iter().all(|x| x.is_finite()),
            "{name}: non-finite feature"
        );

        // the real meshes must take the sparse path, not the dense fallback
        let graph = features::dual_graph::DualGraph::new(&mesh.faces, mesh.vertices.len()).unwrap();
        let lap = features::laplacian::Laplacian::new(&graph);
        let spectrum = features::eigen::smallest_nontrivial(&lap, e).unwrap();
        if !matches!(spectrum.solver, features::eigen::Solver::Sparse { .. }) {
            fail("eigenpairs came from the dense fallback, not the sparse solver".into());
        }

        // eigenvalues: reference holds the 24 smallest, the zero one(s) first
        let comps = r.meta_usize("connected_components");
        let (_, evref) = r.f64s("eigenvalues");
        assert_eq!(got.eigenvalues.len(), e, "{name}");
        for (j, (&a, &b)) in got
            .eigenvalues
            .iter()
            .zip(&evref[comps..comps + e])
            .enumerate()
        {
            worst_eig = worst_eig.max((a - b).abs());
            if !within(a, b, 1e-6) {
                fail(format!("eigenvalue {j}: {a} vs {b}"));
            }
        }

        // eigenvectors as subspaces: the first 8 reference vectors lie in the span of ours
        let ours: Vec<Vec<f64>> = (0..e)
            .map(|j| {
                (0..f)
                    .map(|i| got.features[i * width + 12 + j] as f64)
                    .collect()
            })
            .collect();
        for j in 0..8 {
            let rv: Vec<f64> = (0..f).map(|i| fref[i * width + 12 + j]).collect();
            let res = projection_residual(&rv, &ours);
            worst_span = worst_span.max(res);
            if !within(res, 0.0, 1e-3) {
                fail(format!(
                    "reference eigenvector {j} is {res:.2e} away from our span"
                ));
            }
        }

        // Ward: (1) on the reference's own rows the merge sequence must be sklearn's exactly;
        // (2) the full pipeline (our rows) must give the same partition or ARI >= 0.99.
        let (_, ward_ref) = r.i64s("ward");
        let m = r.meta_usize("num_clusters");
        assert_eq!(
            features::cluster_count(r.meta_usize("num_vertices"), f, comps, settings.lambda),
            m,
            "{name}: M"
        );
        let on_ref = features::ward::ward_labels(&fref, width, &got.neighbors, m);
        let on_ref: Vec<i64> = on_ref.iter().map(|&x| x as i64).collect();
        if canonical(&on_ref) == canonical(&ward_ref) {
            identical_on_reference_rows += 1;
        } else {
            fail(format!(
                "Ward on the reference rows differs from sklearn (ARI {:.4})",
                adjusted_rand_index(&on_ref, &ward_ref)
            ));
        }
        assert_eq!(got.num_clusters, m, "{name}: number of clusters");
        let ours: Vec<i64> = got.cluster.iter().map(|&x| x as i64).collect();
        if canonical(&ours) == canonical(&ward_ref) {
            identical_pipeline += 1;
        } else {
            let ari = adjusted_rand_index(&ours, &ward_ref);
            worst_ari = worst_ari.min(ari);
            eprintln!("{name}: pipeline partition differs from sklearn's, ARI {ari:.4}");
            if !within(ari, 1.0, 0.01) {
                fail(format!("Ward partition ARI {ari:.4} < 0.99"));
            }
        }
    }
    eprintln!(
        "reference: {} meshes; Ward identical on reference rows {identical_on_reference_rows}/12, \
         full pipeline {identical_pipeline}/12 (worst ARI {worst_ari:.4}); \
         max eigenvalue error {worst_eig:.2e}; max span residual {worst_span:.2e}",
        files.len()
    );
    assert!(
        failures.is_empty(),
        "{} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// `met prep` bundles against the reference, column by column: the 12 reference meshes go
/// through the binary (loader -> clean -> features -> padding -> f32), and every real row must
/// match (neighbours, areas, corners and normals, eigenvectors, Ward partition, labels) and
/// every padding row be empty.
#[test]
fn prep_bundles_match_reference() {
    let out = tempfile::tempdir().unwrap();
    for set in ["coseg_aliens", "coseg_chairs", "coseg_vases", "human_seg"] {
        let o = common::met(&[
            "prep",
            common::s(&common::reference_data().join(set)),
            "-o",
            common::s(&out.path().join(set)),
        ]);
        assert!(o.status.success(), "{}", common::text(&o));
    }
    let mut worst_column = 0.0f64;
    let mut worst_feature = [0.0f64; 2];
    for file in common::reference_files() {
        let name = file.file_name().unwrap().to_string_lossy().to_string();
        let r = Reference::load(&file);
        // `mesh` is <set>/<split>/<stem>.obj; the bundle is OUT/<set>/<split>/<stem>.safetensors.
        let rel = Path::new(&r.meta["mesh"]).with_extension("safetensors");
        let b = met::bundle::Bundle::load(&out.path().join(rel)).unwrap();
        let f = r.meta_usize("num_faces");
        let (n, k, d) = (b.n, b.k, b.feature_dim());
        assert_eq!((b.meta.num_faces, n, d), (f, 2412, 28), "{name}");
        assert_eq!(b.meta.num_vertices, r.meta_usize("num_vertices"), "{name}");
        assert_eq!(b.meta.num_clusters, r.meta_usize("num_clusters"), "{name}");

        // Padding rows hold nothing.
        assert!(b.features[f * d..].iter().all(|&x| x == 0.0), "{name}");
        assert!(b.neighbors[f * k..].iter().all(|&x| x == -1), "{name}");
        assert!(b.cluster[f..].iter().all(|&x| x == -1), "{name}");
        assert!(b.area[f..].iter().all(|&x| x == 0.0), "{name}");
        assert!(b.labels[f..].iter().all(|&x| x == -1), "{name}");
        let valid: Vec<u8> = (0..n).map(|i| (i < f) as u8).collect();
        assert_eq!(b.valid, valid, "{name}");

        // Neighbours: the same ascending lists, -1 padded.
        let (nshape, nref) = r.i64s("neighbors");
        for i in 0..f {
            let want: Vec<i64> = nref[i * nshape[1]..(i + 1) * nshape[1]]
                .iter()
                .copied()
                .filter(|&x| x >= 0)
                .chain(std::iter::repeat(-1))
                .take(k)
                .collect();
            assert_eq!(
                &b.neighbors[i * k..(i + 1) * k],
                &want[..],
                "{name}: face {i}"
            );
        }
        let (_, aref) = r.f64s("area");
        for (i, &want) in aref.iter().enumerate() {
            assert!(within(b.area[i] as f64, want, 1e-6), "{name}: area {i}");
        }

        // Corners to 1e-6. The OBJ loader reads coordinates as f32 (tobj), so far from the
        // origin (COSEG chairs sit near x = -6, z = 7 with a half extent of 0.5) a corner is
        // off by up to ~1e-6 of the half extent, and a normal by that over the triangle's
        // smallest height h: |dn| <= 1e-6 / h.
        let (_, fref) = r.f64s("features");
        for i in 0..f {
            let (row, want) = (&b.features[i * d..i * d + 12], &fref[i * d..i * d + 12]);
            let side = |p: usize, q: usize| {
                (0..3)
                    .map(|k| (want[3 * p + k] - want[3 * q + k]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            };
            let h = 2.0 * aref[i] / side(0, 1).max(side(1, 2)).max(side(2, 0));
            for c in 0..12 {
                let err = (row[c] as f64 - want[c]).abs();
                let (tol, w) = if c < 9 { (1e-6, 0) } else { (1e-6 / h, 1) };
                assert!(err <= tol, "{name}: [{i}, {c}] {} vs {}", row[c], want[c]);
                worst_feature[w] = worst_feature[w].max(if c < 9 { err } else { err * h });
            }
        }

        // Eigenvectors column by column, each with the reference's sign (largest-magnitude
        // entry positive). They depend on the dual graph alone, so the f32 coordinates do not
        // touch them: only the f32 rounding of the stored values remains.
        for j in 0..16 {
            let diff = (0..f)
                .map(|i| (b.features[i * d + 12 + j] as f64 - fref[i * d + 12 + j]).abs())
                .fold(0.0, f64::max);
            assert!(
                diff <= 1e-6,
                "{name}: eigenvector column {j} off by {diff:.2e}"
            );
            worst_column = worst_column.max(diff);
        }

        // Ward partition, numbered by each cluster's smallest face as the bundle stores it.
        let (_, ward) = r.i64s("ward");
        let want: Vec<i64> = canonical(&ward).iter().map(|&c| c as i64).collect();
        assert_eq!(&b.cluster[..f], &want[..], "{name}: Ward partition");
        let (_, labels) = r.i64s("face_labels");
        assert_eq!(&b.labels[..f], &labels[..], "{name}: labels");
    }
    eprintln!(
        "prep bundles: corners off by {:.2e} at most, normals by {:.2e} / h, eigenvectors by {:.2e}",
        worst_feature[0], worst_feature[1], worst_column
    );
}
