//! STL and glTF/GLB input: the same mesh in each format loads to the faces of its OBJ, broken
//! or truncated files give one line naming the file, and the generic layout takes them.

use base64::Engine;
mod common;
use common::meshes::*;
use met::mesh::InputMesh;
use std::path::Path;

/// Coordinates pass through f32 in STL and glTF.
const F32_TOL: f64 = 1e-5;

fn load(p: &Path) -> InputMesh {
    met::mesh::load(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn load_err(p: &Path) -> String {
    let e = met::mesh::load(p)
        .expect_err("a broken file must not load")
        .to_string();
    assert!(!e.contains('\n'), "one line: {e}");
    assert!(e.contains(&p.display().to_string()), "names the file: {e}");
    e
}

#[test]
fn stl_ascii_and_binary_load_the_obj_faces() {
    let dir = tempfile::tempdir().unwrap();
    let (obj, _) = chair();
    let want = face_corners(&obj);
    let cases = [
        ("ascii.stl", ascii_stl(&obj).into_bytes()),
        ("binary.stl", binary_stl(&obj, "binary from met tests")),
        // Many CAD exports start their binary header with `solid` too.
        ("solid_header.STL", binary_stl(&obj, "solid but binary")),
    ];
    for (name, bytes) in cases {
        let p = dir.path().join(name);
        write(&p, bytes);
        let m = load(&p);
        assert!(same_faces(&face_corners(&m), &want, F32_TOL), "{name}");
        // Shared corners are welded: as many vertices as the OBJ uses, not 3 per face.
        assert!(
            m.vertices.len() <= obj.vertices.len(),
            "{name}: {}",
            m.vertices.len()
        );
    }
    // `solid` alone on the first line is ascii as well.
    let p = dir.path().join("bare.stl");
    write(&p, ascii_stl(&obj).replacen("solid test", "solid", 1));
    assert!(same_faces(&face_corners(&load(&p)), &want, F32_TOL));
}

#[test]
fn broken_stl_is_one_line_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (obj, _) = chair();
    let bin = binary_stl(&obj, "x");
    let ascii = ascii_stl(&obj);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.stl", Vec::new(), "empty"),
        (
            "short_binary.stl",
            bin[..bin.len() - 20].to_vec(),
            "truncated",
        ),
        ("tiny.stl", b"garbage".to_vec(), "not an STL"),
        (
            "cut_ascii.stl",
            ascii.as_bytes()[..ascii.len() / 2].to_vec(),
            "STL",
        ),
        (
            "bad_number.stl",
            ascii.replacen("vertex ", "vertex x", 1).into_bytes(),
            "STL",
        ),
    ];
    for (name, bytes, needle) in cases {
        let p = dir.path().join(name);
        write(&p, bytes);
        let e = load_err(&p);
        assert!(e.contains(needle), "{name}: {e}");
    }
}

/// A .gltf whose single buffer is a base64 data URI: the chair's faces split over two
/// primitives (u16 and u32 indices) of a child node, under a translated parent node.
fn gltf_json(m: &InputMesh, shift: [f64; 3]) -> String {
    let mut bin = Vec::new();
    for v in &m.vertices {
        for k in 0..3 {
            bin.extend_from_slice(&((v[k] - shift[k]) as f32).to_le_bytes());
        }
    }
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for v in &m.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min((v[k] - shift[k]) as f32);
            hi[k] = hi[k].max((v[k] - shift[k]) as f32);
        }
    }
    let half = m.faces.len() / 2;
    let pos_len = bin.len();
    for f in &m.faces[..half] {
        for &i in f {
            bin.extend_from_slice(&(i as u16).to_le_bytes());
        }
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let second = bin.len();
    for f in &m.faces[half..] {
        for &i in f {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    let b64 = base64::engine::general_purpose::STANDARD.encode(&bin);
    serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"translation": shift, "children": [1]}, {"mesh": 0}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": 0}, "indices": 1},
            {"attributes": {"POSITION": 0}, "indices": 2},
        ]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": m.vertices.len(), "type": "VEC3",
             "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5123, "count": 3 * half, "type": "SCALAR"},
            {"bufferView": 2, "componentType": 5125, "count": 3 * (m.faces.len() - half),
             "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos_len},
            {"buffer": 0, "byteOffset": pos_len, "byteLength": 6 * half},
            {"buffer": 0, "byteOffset": second, "byteLength": bin.len() - second},
        ],
        "buffers": [{"byteLength": bin.len(),
                     "uri": format!("data:application/octet-stream;base64,{b64}")}],
    })
    .to_string()
}

#[test]
fn gltf_and_glb_load_the_obj_faces() {
    let dir = tempfile::tempdir().unwrap();
    let (obj, _) = chair();
    let want = face_corners(&obj);
    let p = dir.path().join("chair.gltf");
    write(&p, gltf_json(&obj, [0.25, -1.0, 2.0]));
    let m = load(&p);
    assert!(same_faces(&face_corners(&m), &want, F32_TOL));

    // The GLB met writes groups faces by class; it must hold the same faces.
    let labels = bands(&obj);
    let classes = ["low", "middle", "high"].map(String::from);
    let glb = dir.path().join("chair.glb");
    let lm = met::output::Labelled::new(&obj, &labels, &classes, &glb).unwrap();
    met::output::glb::write(&glb, &lm, "chair").unwrap();
    let back = load(&glb);
    let key = |f: &Vec<[f64; 3]>| {
        f.iter()
            .flatten()
            .map(|x| (x * 1e4).round() as i64)
            .collect::<Vec<_>>()
    };
    let mut a: Vec<_> = face_corners(&back).iter().map(key).collect();
    let mut b: Vec<_> = want.iter().map(key).collect();
    a.sort();
    b.sort();
    assert_eq!(a, b);
}

#[test]
fn broken_gltf_is_one_line_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (obj, _) = chair();
    let labels = bands(&obj);
    let classes = ["a", "b", "c"].map(String::from);
    let good = dir.path().join("good.glb");
    let lm = met::output::Labelled::new(&obj, &labels, &classes, &good).unwrap();
    met::output::glb::write(&good, &lm, "chair").unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let json = gltf_json(&obj, [0.0; 3]);
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("cut.glb", bytes[..bytes.len() / 2].to_vec()),
        ("header_only.glb", bytes[..12].to_vec()),
        ("empty.glb", Vec::new()),
        ("cut.gltf", json.as_bytes()[..json.len() / 2].to_vec()),
        (
            "missing_bin.gltf",
            json.replace("\"uri\"", "\"no_uri\"").into_bytes(),
        ),
        (
            "bad_index.gltf",
            json.replace("\"indices\":2", "\"indices\":7").into_bytes(),
        ),
        (
            "points.gltf",
            json.replace("\"indices\":1}", "\"indices\":1,\"mode\":0}")
                .replace("\"indices\":2}", "\"indices\":2,\"mode\":1}")
                .into_bytes(),
        ),
    ];
    for (name, data) in cases {
        let p = dir.path().join(name);
        write(&p, data);
        let e = load_err(&p);
        eprintln!("{name}: {e}");
    }
    // A buffer in a file beside the .gltf is read; a missing one is an error naming it.
    let ext = dir.path().join("ext.gltf");
    write(
        &ext,
        r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4,"uri":"gone.bin"}]}"#,
    );
    assert!(load_err(&ext).contains("gone.bin"));
}

#[test]
fn generic_layout_takes_stl_and_glb() {
    let dir = tempfile::tempdir().unwrap();
    let (obj, _) = chair();
    let labels = bands(&obj);
    write(&dir.path().join("train/a.stl"), binary_stl(&obj, "a"));
    let classes = ["a", "b", "c"].map(String::from);
    let glb = dir.path().join("train/b.glb");
    let lm = met::output::Labelled::new(&obj, &labels, &classes, &glb).unwrap();
    met::output::glb::write(&glb, &lm, "b").unwrap();
    let text: String = labels.iter().map(|l| format!("{l}\n")).collect();
    write(&dir.path().join("train/a.txt"), &text);
    let ds = met::dataset::Dataset::open(dir.path()).unwrap();
    assert_eq!(ds.layout, met::dataset::Layout::Generic);
    let names: Vec<&str> = ds.items.iter().map(|i| i.source.as_str()).collect();
    assert_eq!(names, ["train/a.stl", "train/b.glb"]);
    let item = &ds.items[0];
    let input = met::mesh::load(&item.mesh).unwrap();
    assert_eq!(ds.read_labels(item, &input).unwrap().len(), 1000);
}
