//! Shared by tests/inputs_stl_gltf.rs, tests/outputs.rs and tests/prep_multi.rs: fixture
//! meshes, labels that need no model, and writers for the formats met only reads.
#![allow(dead_code)]

use met::mesh::InputMesh;
use std::path::{Path, PathBuf};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// fixtures/meshcnn/<set>/<split>/<stem>.obj
pub fn fixture(set: &str, split: &str, stem: &str) -> PathBuf {
    repo().join(format!("fixtures/meshcnn/{set}/{split}/{stem}.obj"))
}

/// The first test chair of the fixtures (1000 triangles) and its path.
pub fn chair() -> (InputMesh, PathBuf) {
    let p = fixture("coseg_chairs", "test", "0014");
    (met::mesh::load(&p).unwrap(), p)
}

/// Three classes by height (lowest, middle, highest third of the y range, by face centroid).
pub fn bands(mesh: &InputMesh) -> Vec<u32> {
    let y = |f: &Vec<u32>| {
        f.iter().map(|&v| mesh.vertices[v as usize][1]).sum::<f64>() / f.len() as f64
    };
    let ys: Vec<f64> = mesh.faces.iter().map(y).collect();
    let (lo, hi) = ys
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    ys.iter()
        .map(|&v| (((v - lo) / (hi - lo + 1e-12)) * 3.0).floor().min(2.0) as u32)
        .collect()
}

/// Per face, its corner positions (what two files of the same mesh must agree on, whatever
/// their vertex numbering).
pub fn face_corners(mesh: &InputMesh) -> Vec<Vec<[f64; 3]>> {
    mesh.faces
        .iter()
        .map(|f| f.iter().map(|&v| mesh.vertices[v as usize]).collect())
        .collect()
}

/// Whether two lists of faces agree corner by corner within `tol`.
pub fn same_faces(a: &[Vec<[f64; 3]>], b: &[Vec<[f64; 3]>], tol: f64) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(f, g)| {
            f.len() == g.len()
                && f.iter()
                    .zip(g)
                    .all(|(p, q)| (0..3).all(|k| (p[k] - q[k]).abs() <= tol))
        })
}

/// A triangle mesh as ascii STL (`%e` floats, so f32-exact).
pub fn ascii_stl(mesh: &InputMesh) -> String {
    let mut s = String::from("solid test\n");
    for f in &mesh.faces {
        s.push_str("facet normal 0 0 0\n outer loop\n");
        for &v in f {
            let p = mesh.vertices[v as usize].map(|x| x as f32);
            s.push_str(&format!("  vertex {:e} {:e} {:e}\n", p[0], p[1], p[2]));
        }
        s.push_str(" endloop\nendfacet\n");
    }
    s.push_str("endsolid test\n");
    s
}

/// A triangle mesh as binary STL with the given 80-byte header text.
pub fn binary_stl(mesh: &InputMesh, header: &str) -> Vec<u8> {
    let mut out = vec![b' '; 80];
    out[..header.len()].copy_from_slice(header.as_bytes());
    out.extend_from_slice(&(mesh.faces.len() as u32).to_le_bytes());
    for f in &mesh.faces {
        out.extend_from_slice(&[0u8; 12]); // normal
        for &v in f {
            for x in mesh.vertices[v as usize] {
                out.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// `mesh` as COSEG's OFF.
pub fn off(mesh: &InputMesh) -> String {
    let mut s = format!("OFF\n{} {} 0\n", mesh.vertices.len(), mesh.faces.len());
    for v in &mesh.vertices {
        s.push_str(&format!("{} {} {}\n", v[0], v[1], v[2]));
    }
    for f in &mesh.faces {
        let ids: Vec<String> = f.iter().map(|v| v.to_string()).collect();
        s.push_str(&format!("{} {}\n", f.len(), ids.join(" ")));
    }
    s
}

pub fn write(path: &Path, bytes: impl AsRef<[u8]>) {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(path, bytes).unwrap();
}

/// Decode a PNG: (width, height, RGB pixels).
pub fn read_png(path: &Path) -> (usize, usize, Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    buf.truncate(info.buffer_size());
    (info.width as usize, info.height as usize, buf)
}

/// Keep a copy of a picture under target/test-pictures/ for a person to look at.
pub fn keep(path: &Path) {
    let dir = repo().join("target/test-pictures");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(path, dir.join(path.file_name().unwrap())).unwrap();
}
