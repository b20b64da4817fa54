//! MeshCNN edge order and edge -> face labels against the numpy reference files
//! (fixtures/reference, every file).

mod common;

use met::dataset::{meshcnn_edges, Dataset};
use safetensors::SafeTensors;
use std::path::Path;

fn i64s(st: &SafeTensors, name: &str) -> (Vec<usize>, Vec<i64>) {
    let t = st.tensor(name).unwrap();
    let v = t
        .data()
        .chunks_exact(8)
        .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    (t.shape().to_vec(), v)
}

#[test]
fn edges_and_face_labels_match_reference() {
    let files = common::reference_files();
    let data = common::reference_data();
    let mut datasets = std::collections::HashMap::new();
    for file in &files {
        let bytes = std::fs::read(file).unwrap();
        let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
        let mesh_rel = header.metadata().as_ref().unwrap()["mesh"].clone();
        let st = SafeTensors::deserialize(&bytes).unwrap();
        let mesh_path = data.join(&mesh_rel);
        // <set>/<split>/<stem>.obj
        let set = Path::new(&mesh_rel).components().next().unwrap();
        let set_dir = data.join(set);
        let ds = datasets
            .entry(set_dir.clone())
            .or_insert_with(|| Dataset::open(&set_dir).unwrap());
        let item = ds
            .items
            .iter()
            .find(|i| i.mesh == mesh_path)
            .unwrap_or_else(|| panic!("{} not in the data set", mesh_path.display()));
        let input = met::mesh::load(&item.mesh).unwrap();

        // Edge order. `tobj` numbers vertices in order of first use, not file order, so the
        // edges are compared as unordered pairs of positions (file vertex ids resolved with the
        // file's own `v` lines).
        let tris: Vec<[u32; 3]> = input.faces.iter().map(|f| [f[0], f[1], f[2]]).collect();
        let edges = meshcnn_edges(&tris);
        let (shape, want) = i64s(&st, "edges");
        assert_eq!(
            shape,
            vec![edges.len(), 2],
            "{}: edge count",
            file.display()
        );
        let file_v = obj_positions(&item.mesh);
        let key = |a: [f64; 3], b: [f64; 3]| {
            let (a, b) = (a.map(f64::to_bits), b.map(f64::to_bits));
            if a <= b {
                [a, b]
            } else {
                [b, a]
            }
        };
        for (k, e) in edges.iter().enumerate() {
            let got = key(input.vertices[e[0] as usize], input.vertices[e[1] as usize]);
            let exp = key(
                file_v[want[2 * k] as usize],
                file_v[want[2 * k + 1] as usize],
            );
            assert_eq!(got, exp, "{}: edge {k} differs", file.display());
        }

        let labels = ds.read_labels(item, &input).unwrap();
        let (_, want) = i64s(&st, "face_labels");
        assert_eq!(labels, want, "{}: face labels", file.display());
    }
}

/// The `v x y z` lines of an OBJ, in file order, read as f32 like tobj does.
fn obj_positions(path: &Path) -> Vec<[f64; 3]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let x: Vec<f64> = l
                .split_whitespace()
                .map(|t| t.parse::<f32>().unwrap() as f64)
                .collect();
            [x[0], x[1], x[2]]
        })
        .collect()
}
