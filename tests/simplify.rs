//! Simplification to the prep limits, with labels carried over, on real meshes:
//! the full-resolution COSEG chairs and a MeshCNN alien subdivided to 24k faces.

use met::dataset::Dataset;
use met::mesh::clean::{clean, edge_manifold_stats, triangulate};
use met::mesh::simplify::simplify;
use met::mesh::transfer::{transfer_labels, FaceLocator};
use met::mesh::{self, Mesh};
use std::time::Instant;

mod common;
use common::{fixture as data, subdivide_labelled as subdivide};

const MAX_V: usize = 1200;
const MAX_F: usize = 2412;

/// Simplify, transfer, and check limits, manifoldness and label agreement.
fn check(name: &str, input: &Mesh, labels: &[i64]) {
    let (nm_in, _) = edge_manifold_stats(&input.faces);
    let t = Instant::now();
    let s = simplify(input, MAX_V, MAX_F).unwrap_or_else(|e| panic!("{name}: {}", e.0));
    let t_simplify = t.elapsed();
    let loc = FaceLocator::new(&s).unwrap();
    let map = loc.nearest_to_faces(input);
    let sl = transfer_labels(input, labels, &s, &map);
    let t_all = t.elapsed();
    assert!(
        s.vertices.len() <= MAX_V && s.faces.len() <= MAX_F,
        "{name}: {} vertices / {} faces",
        s.vertices.len(),
        s.faces.len()
    );
    // Not simplified far below the limits either.
    assert!(
        s.faces.len() > MAX_F / 2,
        "{name}: only {} faces",
        s.faces.len()
    );
    // Every input here is edge-manifold, so any non-manifold edge out is one simplify made.
    assert_eq!(nm_in, 0, "{name}: the input has non-manifold edges");
    let (nm_out, _) = edge_manifold_stats(&s.faces);
    assert_eq!(nm_out, 0, "{name}: simplification made non-manifold edges");
    assert!(s
        .faces
        .iter()
        .all(|f| f[0] != f[1] && f[1] != f[2] && f[0] != f[2]));
    // Share of the input area whose label equals the label of the face it maps to.
    let areas = input.face_areas();
    let total: f64 = areas.iter().sum();
    let agree: f64 = (0..input.faces.len())
        .filter(|&f| sl[map[f] as usize] == labels[f])
        .map(|f| areas[f])
        .sum();
    let share = agree / total;
    eprintln!(
        "{name}: {} V / {} F -> {} V / {} F in {:.1} ms (with transfer {:.1} ms), \
         label agreement {:.2}% of area",
        input.vertices.len(),
        input.faces.len(),
        s.vertices.len(),
        s.faces.len(),
        t_simplify.as_secs_f64() * 1e3,
        t_all.as_secs_f64() * 1e3,
        100.0 * share
    );
    // README: >= 99.5% of the input area keeps its label.
    assert!(
        share >= 0.995,
        "{name}: only {:.1}% of the area agrees",
        100.0 * share
    );
    // Every label present on a sizeable share of the input survives.
    for l in labels
        .iter()
        .copied()
        .collect::<std::collections::BTreeSet<_>>()
    {
        let a: f64 = (0..labels.len())
            .filter(|&f| labels[f] == l)
            .map(|f| areas[f])
            .sum();
        if a / total > 0.05 {
            assert!(sl.contains(&l), "{name}: label {l} lost");
        }
    }
}

#[test]
fn coseg_chairs_full_resolution() {
    let ds = Dataset::open(&data("coseg_original_sample/chairs")).unwrap();
    assert_eq!(ds.items.len(), 3);
    for item in &ds.items {
        let input = mesh::load(&item.mesh).unwrap();
        let labels = ds.read_labels(item, &input).unwrap();
        let tri = triangulate(&input);
        let c = clean(&tri.mesh);
        let cl: Vec<i64> = c
            .kept
            .iter()
            .map(|&t| labels[tri.tri_to_input[t as usize] as usize])
            .collect();
        // All three are over the limits (2560, 5232 and 20602 faces), so each is simplified.
        assert!(
            c.mesh.faces.len() > MAX_F || c.mesh.vertices.len() > MAX_V,
            "{}: {} faces, not over the limits",
            item.source,
            c.mesh.faces.len()
        );
        check(&item.source, &c.mesh, &cl);
    }
}

#[test]
fn subdivided_alien_24k_faces() {
    let ds = Dataset::open(&data("meshcnn/coseg_aliens")).unwrap();
    let item = ds.items.iter().find(|i| i.stem == "1").unwrap();
    let input = mesh::load(&item.mesh).unwrap();
    let labels = ds.read_labels(item, &input).unwrap();
    let m = Mesh {
        vertices: input.vertices.clone(),
        faces: input.faces.iter().map(|f| [f[0], f[1], f[2]]).collect(),
    };
    let (m, l) = subdivide(&m, &labels);
    let (m, l) = subdivide(&m, &l);
    assert_eq!(m.faces.len(), 24_000);
    check("aliens/1 subdivided twice", &m, &l);
}

#[test]
fn subdivided_chair_41k_faces() {
    let ds = Dataset::open(&data("coseg_original_sample/chairs")).unwrap();
    let item = ds.items.iter().find(|i| i.stem == "1").unwrap();
    let input = mesh::load(&item.mesh).unwrap();
    let labels = ds.read_labels(item, &input).unwrap();
    let m = triangulate(&input).mesh;
    let (m, l) = subdivide(&m, &labels);
    let (m, l) = subdivide(&m, &l);
    assert_eq!(m.faces.len(), 40_960);
    check("chairs/1 subdivided twice", &m, &l);
}

#[test]
fn small_mesh_is_not_simplified() {
    let m = mesh::load(&data("meshcnn/coseg_vases/train/0001.obj")).unwrap();
    let t = triangulate(&m);
    assert_eq!(simplify(&t.mesh, MAX_V, MAX_F).unwrap(), t.mesh);
}
