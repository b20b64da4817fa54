//! `met prep` and `met inspect` end to end, through the binary.

mod common;

use common::{fixture, full_data, met, s, text};
use met::bundle::Bundle;
use met::dataset::Dataset;
use met::prep::Manifest;
use std::path::Path;

/// `met prep` of a MeshCNN set: the manifest, and every bundle against the data set read
/// directly. These meshes need no cleaning and no simplification, so bundle face i is OBJ face i
/// and the bundle's labels equal the data set's face labels. Returns the output folder.
fn prep_meshcnn_set(root: &Path, classes: usize, train: usize, test: usize) -> tempfile::TempDir {
    let out = tempfile::tempdir().unwrap();
    let o = met(&["prep", s(root), "-o", s(out.path())]);
    assert!(o.status.success(), "{}", text(&o));
    let m = Manifest::load(&out.path().join("manifest.json")).unwrap();
    assert_eq!(m.layout, "meshcnn");
    let want: Vec<String> = (1..=classes).map(|c| c.to_string()).collect();
    assert_eq!(m.classes, want, "{}", root.display());
    assert_eq!(m.splits["train"].len(), train);
    assert_eq!(m.splits["test"].len(), test);
    assert!(m.failed.is_empty(), "{:?}", m.failed);
    assert_eq!(Path::new(&m.root), std::fs::canonicalize(root).unwrap());
    let ds = Dataset::open(root).unwrap();
    assert_eq!(ds.items.len(), train + test);
    for item in &ds.items {
        let rel = format!("{}/{}.safetensors", item.split, item.stem);
        assert!(
            m.splits[&item.split].contains(&rel),
            "{rel} not in the manifest"
        );
        let b = Bundle::load(&out.path().join(&rel)).unwrap();
        let input = met::mesh::load(&item.mesh).unwrap();
        let labels = ds.read_labels(item, &input).unwrap();
        let f = input.faces.len();
        assert_eq!(b.meta.num_faces, f, "{}", item.source);
        assert_eq!(b.n, 2412);
        assert_eq!(&b.labels[..f], &labels[..], "{}", item.source);
        assert!(b.labels[f..].iter().all(|&l| l == -1));
        assert_eq!(b.meta.source, item.source);
        assert_eq!(b.meta.split, item.split);
    }
    // A second run finds everything up to date.
    let o = met(&["prep", s(root), "-o", s(out.path())]);
    let up_to_date = format!("{} up to date", train + test);
    assert!(
        o.status.success() && text(&o).contains(&up_to_date),
        "{}",
        text(&o)
    );
    out
}

#[test]
fn prep_meshcnn_fixture_sets() {
    for (set, classes) in [
        ("coseg_chairs", 3),
        ("coseg_vases", 4),
        ("coseg_aliens", 4),
        ("human_seg", 8),
    ] {
        prep_meshcnn_set(&fixture(&format!("meshcnn/{set}")), classes, 2, 3);
    }
}

#[test]
#[ignore = "reads the full data sets: MET_DATA=../shared/data cargo test -- --ignored"]
fn prep_full_meshcnn_sets() {
    // Counts of ../shared/data/SOURCES.md: 1,291 meshes in all.
    for (set, classes, train, test) in [
        ("coseg_vases", 4, 252, 45),
        ("coseg_chairs", 3, 337, 60),
        ("coseg_aliens", 4, 169, 29),
        ("human_seg", 8, 381, 18),
    ] {
        prep_meshcnn_set(&full_data(set), classes, train, test);
    }
}

#[test]
fn prep_coseg_original_and_bundled_fixture() {
    let out = tempfile::tempdir().unwrap();
    let o = met(&[
        "prep",
        s(&fixture("coseg_original_sample")),
        "-o",
        s(out.path()),
        "-j",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let m = Manifest::load(&out.path().join("manifest.json")).unwrap();
    assert_eq!(m.layout, "coseg");
    assert_eq!(m.splits["train"].len(), 3);
    for rel in &m.splits["train"] {
        let b = Bundle::load(&out.path().join(rel)).unwrap();
        assert!(b.meta.num_faces <= 2412 && b.meta.num_vertices <= 1200);
        assert!(b.labels[..b.meta.num_faces]
            .iter()
            .all(|&l| (0..3).contains(&l)));
    }
    let fixture = fixture("vases_mini");
    let o = met(&[
        "prep",
        s(&fixture),
        "-o",
        s(&out.path().join("mini")),
        "--force",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let m = Manifest::load(&out.path().join("mini/manifest.json")).unwrap();
    assert_eq!(m.splits["train"].len() + m.splits["test"].len(), 6);
    // Changed settings make every bundle stale.
    let o = met(&[
        "prep",
        s(&fixture),
        "-o",
        s(&out.path().join("mini")),
        "--eigenvectors",
        "8",
    ]);
    assert!(
        o.status.success() && text(&o).contains("6 prepared"),
        "{}",
        text(&o)
    );
    let b = Bundle::load(&out.path().join("mini/train/0001.safetensors")).unwrap();
    assert_eq!(b.feature_dim(), 20);

    // inspect: a good bundle and a bad one.
    let o = met(&[
        "inspect",
        s(&out.path().join("mini/train/0001.safetensors")),
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for want in [
        "features   F32  [2412, 20]",
        "faces      I64  [1000, 3]",
        "clusters",
        "labels",
    ] {
        assert!(t.contains(want), "inspect output lacks `{want}`:\n{t}");
    }
    let bad = out.path().join("bad.safetensors");
    std::fs::write(&bad, b"\x10\x00\x00\x00\x00\x00\x00\x00{not json").unwrap();
    let o = met(&["inspect", s(&bad)]);
    let t = text(&o);
    assert!(
        !o.status.success() && t.contains("bad.safetensors") && t.lines().count() == 1,
        "{t}"
    );
}

/// An n x n grid of quads in a plane through `origin` spanned by `u` and `w`; vertex ids
/// start at `base`. `shared_row0` reuses the given ids for row 0 (to glue sheets together).
fn sheet(
    n: usize,
    origin: [f64; 3],
    u: [f64; 3],
    w: [f64; 3],
    base: usize,
    shared_row0: Option<&[usize]>,
) -> (Vec<[f64; 3]>, Vec<Vec<usize>>) {
    let mut vertices = Vec::new();
    let mut id = vec![vec![0usize; n + 1]; n + 1];
    for (j, ids) in id.iter_mut().enumerate() {
        for (i, slot) in ids.iter_mut().enumerate() {
            if let (0, Some(row)) = (j, shared_row0) {
                *slot = row[i];
                continue;
            }
            let (a, b) = (i as f64 / n as f64, j as f64 / n as f64);
            vertices.push([0, 1, 2].map(|k| origin[k] + a * u[k] + b * w[k]));
            *slot = base + vertices.len() - 1;
        }
    }
    let mut faces = Vec::new();
    for j in 0..n {
        for i in 0..n {
            faces.push(vec![id[j][i], id[j][i + 1], id[j + 1][i + 1], id[j + 1][i]]);
        }
    }
    (vertices, faces)
}

fn write_obj(path: &Path, v: &[[f64; 3]], f: &[Vec<usize>]) {
    let mut t = String::new();
    for p in v {
        t += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for q in f {
        let ids: Vec<String> = q.iter().map(|i| (i + 1).to_string()).collect();
        t += &format!("f {}\n", ids.join(" "));
    }
    std::fs::write(path, t).unwrap();
}

fn write_labels(path: &Path, labels: impl Iterator<Item = i64>) {
    let t: Vec<String> = labels.map(|l| l.to_string()).collect();
    std::fs::write(path, t.join("\n") + "\n").unwrap();
}

#[test]
fn generic_layout_odd_meshes_and_failures() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("data");
    let train = root.join("train");
    std::fs::create_dir_all(&train).unwrap();
    std::fs::write(root.join("classes.txt"), "left\nright\n").unwrap();
    let n = 8;
    // Boundary: one open sheet of quads (polygons get triangulated).
    let (v, f) = sheet(n, [0.; 3], [1., 0., 0.], [0., 1., 0.], 0, None);
    write_obj(&train.join("open.obj"), &v, &f);
    write_labels(
        &train.join("open.txt"),
        (0..f.len()).map(|i| (i % n >= n / 2) as i64),
    );
    // Multi-component: two separate sheets; JSON labels, some unlabelled (-1).
    let (mut v, mut f) = sheet(6, [0.; 3], [1., 0., 0.], [0., 1., 0.], 0, None);
    let (v2, f2) = sheet(6, [3., 0., 0.], [1., 0., 0.], [0., 0., 1.], v.len(), None);
    v.extend(v2);
    f.extend(f2);
    write_obj(&train.join("two.obj"), &v, &f);
    let labels: Vec<i64> = (0..f.len())
        .map(|i| if i == 5 { -1 } else { (i >= 36) as i64 })
        .collect();
    std::fs::write(
        train.join("two.json"),
        serde_json::to_string(&labels).unwrap(),
    )
    .unwrap();
    // Non-manifold: three sheets glued along one line (a fin on a plane), plus a duplicate
    // and a degenerate face for cleaning to drop.
    let (mut v, mut f) = sheet(n, [0.; 3], [1., 0., 0.], [0., 1., 0.], 0, None);
    let spine: Vec<usize> = (0..=n).collect();
    for w in [[0., -1., 0.], [0., 0., 1.]] {
        let (v2, f2) = sheet(n, [0.; 3], [1., 0., 0.], w, v.len(), Some(&spine));
        v.extend(v2);
        f.extend(f2);
    }
    let nf_quads = f.len();
    f.push(f[3].clone());
    f.push(vec![0, 1, 2]); // collinear corners on the spine: zero area
    write_obj(&train.join("fin.obj"), &v, &f);
    write_labels(
        &train.join("fin.txt"),
        (0..f.len()).map(|i| (i >= 64) as i64),
    );
    // A PLY in its own split, and failures: NaN coordinate, wrong label count.
    let test = root.join("test");
    std::fs::create_dir_all(&test).unwrap();
    let (v, f) = sheet(n, [0.; 3], [1., 0., 0.], [0., 1., 0.], 0, None);
    let mut ply = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty double x\nproperty double y\n\
         property double z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        v.len(),
        f.len()
    );
    for p in &v {
        ply += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    for q in &f {
        ply += &format!("4 {} {} {} {}\n", q[0], q[1], q[2], q[3]);
    }
    std::fs::write(test.join("sheet.ply"), ply).unwrap();
    write_labels(&test.join("sheet.txt"), (0..f.len()).map(|_| 1));
    let mut bad_v = v.clone();
    bad_v[7][2] = f64::NAN;
    write_obj(&test.join("nan.obj"), &bad_v, &f);
    write_labels(&test.join("nan.txt"), (0..f.len()).map(|_| 0));
    write_obj(&test.join("count.obj"), &v, &f);
    write_labels(&test.join("count.txt"), (0..f.len() - 1).map(|_| 0));

    let out = dir.path().join("out");
    let o = met(&["prep", s(&root), "-o", s(&out)]);
    let t = text(&o);
    assert!(
        !o.status.success(),
        "failures must give a non-zero exit: {t}"
    );
    assert!(t.contains("nan.obj") && t.contains("NaN"), "{t}");
    assert!(t.contains("count.txt") && t.contains("63 labels"), "{t}");
    let m = Manifest::load(&out.join("manifest.json")).unwrap();
    assert_eq!(m.layout, "generic");
    assert_eq!(m.classes, ["left", "right"]);
    assert_eq!(
        m.splits["train"],
        [
            "train/fin.safetensors",
            "train/open.safetensors",
            "train/two.safetensors"
        ]
    );
    assert_eq!(m.splits["test"], ["test/sheet.safetensors"]);
    let failed: Vec<&str> = m.failed.iter().map(|f| f.source.as_str()).collect();
    assert_eq!(failed, ["test/count.obj", "test/nan.obj"]);

    let fin = Bundle::load(&out.join("train/fin.safetensors")).unwrap();
    assert_eq!(
        fin.meta.num_faces,
        2 * nf_quads,
        "duplicate and degenerate faces dropped"
    );
    assert!(
        fin.k > 3,
        "non-manifold spine edges give degree > 3 (K = {})",
        fin.k
    );
    let two = Bundle::load(&out.join("train/two.safetensors")).unwrap();
    assert_eq!(
        two.labels[10], -1,
        "unlabelled face stays -1 (polygon 5 -> triangles 10, 11)"
    );
    assert_eq!(two.labels[100], 1);
    assert!(
        two.meta.num_clusters >= 2,
        "one cluster per component at least"
    );
}

#[test]
fn unknown_layout_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("readme.txt"), "nothing here").unwrap();
    let o = met(&["prep", s(dir.path()), "-o", s(&dir.path().join("out"))]);
    let t = text(&o);
    assert!(!o.status.success());
    assert_eq!(t.lines().count(), 1, "{t}");
    for want in ["MeshCNN", "COSEG", "generic"] {
        assert!(t.contains(want), "{t}");
    }
}

#[test]
fn prepare_file_maps_every_input_face() {
    // A polygon mesh with a degenerate face, and a large mesh that gets simplified.
    let dir = tempfile::tempdir().unwrap();
    let (v, mut f) = sheet(8, [0.; 3], [1., 0., 0.], [0., 1., 0.], 0, None);
    f.push(vec![0, 1, 2]);
    let p = dir.path().join("sheet.obj");
    write_obj(&p, &v, &f);
    let settings = met::prep::PrepSettings::default();
    let pm = met::prep::prepare_file(&p, &settings).unwrap();
    assert!(!pm.simplified);
    assert_eq!(pm.input_to_face.len(), 65);
    assert_eq!(pm.bundle.meta.num_faces, 128);
    assert_eq!(pm.input_to_face[3], 6, "quad 3 -> its first triangle");
    assert!(pm.bundle.labels.iter().all(|&l| l == -1));

    let big = fixture("coseg_original_sample/chairs/shapes/109.off");
    let pm = met::prep::prepare_file(&big, &settings).unwrap();
    assert!(pm.simplified);
    assert_eq!(pm.input_to_face.len(), 20602);
    let nf = pm.bundle.meta.num_faces as u32;
    assert!(nf <= 2412 && pm.input_to_face.iter().all(|&x| x < nf));
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

#[test]
fn changed_mesh_or_labels_are_prepared_again() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("vases");
    copy_dir(&fixture("vases_mini"), &root);
    let out = dir.path().join("out");
    let o = met(&["prep", s(&root), "-o", s(&out)]);
    assert!(
        o.status.success() && text(&o).contains("6 prepared"),
        "{}",
        text(&o)
    );
    let later = std::time::SystemTime::now() + std::time::Duration::from_secs(60);
    for p in [root.join("train/0002.obj"), root.join("seg/0014.eseg")] {
        let f = std::fs::File::options().write(true).open(&p).unwrap();
        f.set_modified(later).unwrap();
    }
    let o = met(&["prep", s(&root), "-o", s(&out)]);
    let t = text(&o);
    assert!(
        o.status.success() && t.contains("2 prepared, 4 up to date"),
        "{t}"
    );
}

#[test]
fn meshcnn_bad_or_missing_labels_fail_alone() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("vases");
    copy_dir(&fixture("vases_mini"), &root);
    let eseg = root.join("seg/0001.eseg");
    let lines: Vec<String> = std::fs::read_to_string(&eseg)
        .unwrap()
        .lines()
        .take(1499)
        .map(String::from)
        .collect();
    std::fs::write(&eseg, lines.join("\n")).unwrap();
    std::fs::remove_file(root.join("seg/0002.eseg")).unwrap();
    std::fs::write(root.join("seg/0003.eseg"), "1\nx\n").unwrap();
    let out = dir.path().join("out");
    let o = met(&["prep", s(&root), "-o", s(&out)]);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains("0001.eseg: 1499 edge labels, but the mesh train/0001.obj has 1500 edges"),
        "{t}"
    );
    assert!(t.contains("0002.obj: no label file"), "{t}");
    assert!(
        t.contains("0003.eseg: line 2: `x` is not an integer label"),
        "{t}"
    );
    let m = Manifest::load(&out.join("manifest.json")).unwrap();
    assert_eq!(m.failed.len(), 3);
    assert_eq!(m.splits["train"], ["train/0004.safetensors"]);
    assert_eq!(m.splits["test"].len(), 2);
}

/// `--standardise area` is kept in the manifest and every bundle, shown by `met inspect`, and
/// a later prep with the default frame prepares every mesh again; an unknown way is refused.
#[test]
fn area_standardisation_is_recorded_and_changes_only_the_frame() {
    use met::features::standardise::Standardise;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let root = fixture("vases_mini");
    let o = met(&["prep", s(&root), "-o", s(&out), "--standardise", "area"]);
    assert!(
        o.status.success() && text(&o).contains("6 prepared"),
        "{}",
        text(&o)
    );
    let m = Manifest::load(&out.join("manifest.json")).unwrap();
    assert_eq!(m.settings.standardise, Standardise::Area);
    let json = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(json.contains("\"standardise\": \"area\""), "{json}");
    let rel = &m.splits["train"][0];
    let area = Bundle::load(&out.join(rel)).unwrap();
    assert_eq!(area.meta.standardise, Standardise::Area);
    let o = met(&["inspect", s(&out.join(rel))]);
    assert!(text(&o).contains("standardise area"), "{}", text(&o));

    let o = met(&["prep", s(&root), "-o", s(&out)]);
    assert!(
        o.status.success() && text(&o).contains("6 prepared"),
        "{}",
        text(&o)
    );
    let json = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(!json.contains("standardise"), "{json}");
    let bbox = Bundle::load(&out.join(rel)).unwrap();
    assert_eq!(bbox.meta.standardise, Standardise::Bbox);
    let d = bbox.feature_dim();
    let f = bbox.meta.num_faces;
    let differ = |lo: usize, hi: usize| {
        (0..f)
            .any(|i| bbox.features[i * d + lo..i * d + hi] != area.features[i * d + lo..i * d + hi])
    };
    assert!(differ(0, 9), "the coordinates did not move");
    assert!(!differ(9, d), "more than the coordinates changed");

    let o = met(&["prep", s(&root), "-o", s(&out), "--standardise", "blob"]);
    assert!(
        !o.status.success() && text(&o).contains("blob"),
        "{}",
        text(&o)
    );
}
