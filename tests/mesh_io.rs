//! Mesh loading: the same mesh from every format, and one-line errors for bad files.

use met::mesh::{self, InputMesh};
use std::path::{Path, PathBuf};

/// A unit cube of six quads whose vertices are first used in file order (so that tobj's
/// first-use numbering equals the file's), plus one triangle on top of it.
fn cube() -> InputMesh {
    InputMesh {
        vertices: vec![
            [0., 0., 0.],
            [1., 0., 0.],
            [1., 1., 0.],
            [0., 1., 0.],
            [0., 0., 1.],
            [1., 0., 1.],
            [1., 1., 1.],
            [0., 1., 1.],
            [0.5, 0.5, 1.5],
        ],
        faces: vec![
            vec![0, 1, 2, 3],
            vec![4, 5, 6, 7],
            vec![0, 1, 5, 4],
            vec![1, 2, 6, 5],
            vec![2, 3, 7, 6],
            vec![3, 0, 4, 7],
            vec![4, 5, 8],
        ],
    }
}

fn obj_text(m: &InputMesh) -> String {
    let mut s = String::from("# cube\n");
    for v in &m.vertices {
        s += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for f in &m.faces {
        let ids: Vec<String> = f.iter().map(|i| (i + 1).to_string()).collect();
        s += &format!("f {}\n", ids.join(" "));
    }
    s
}

fn ply_header(m: &InputMesh, format: &str, vtype: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment met test\nelement vertex {}\nproperty {vtype} x\n\
         property {vtype} y\nproperty {vtype} z\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        m.vertices.len(),
        m.faces.len()
    )
}

fn ply_ascii(m: &InputMesh) -> Vec<u8> {
    let mut s = ply_header(m, "ascii", "float");
    for v in &m.vertices {
        s += &format!("{} {} {}\n", v[0], v[1], v[2]);
    }
    for f in &m.faces {
        let ids: Vec<String> = f.iter().map(|i| i.to_string()).collect();
        s += &format!("{} {}\n", f.len(), ids.join(" "));
    }
    s.into_bytes()
}

/// Binary little-endian PLY with double coordinates (written by hand: a test must not
/// depend on the reader's own writer).
fn ply_binary(m: &InputMesh) -> Vec<u8> {
    let mut b = ply_header(m, "binary_little_endian", "double").into_bytes();
    for v in &m.vertices {
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    for f in &m.faces {
        b.push(f.len() as u8);
        for &i in f {
            b.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    b
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn same_mesh_from_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let m = cube();
    let files = [
        write(dir.path(), "cube.obj", obj_text(&m)),
        write(dir.path(), "cube_ascii.ply", ply_ascii(&m)),
        write(dir.path(), "cube_binary.ply", ply_binary(&m)),
        write(dir.path(), "cube.off", mesh::off::to_string(&m)),
    ];
    for f in &files {
        let got = mesh::load(f).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(got, m, "{}", f.display());
        // Triangulated: 6 quads -> 12 triangles, plus the extra triangle.
        let t = mesh::clean::triangulate(&got);
        assert_eq!(t.mesh.faces.len(), 13);
        assert_eq!(t.tri_to_input[..4], [0, 0, 1, 1]);
    }
}

#[test]
fn bundled_obj_loads_in_file_order() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/vases_mini/train/0001.obj");
    let m = mesh::load(&p).unwrap();
    assert_eq!((m.vertices.len(), m.faces.len()), (498, 1000));
    let t = mesh::clean::triangulate(&m);
    let c = mesh::clean::clean(&t.mesh);
    assert!(
        c.unchanged(&t.mesh),
        "a clean mesh keeps its faces in file order"
    );
}

/// Every bad file gives an error that is one line, names the file and says `expect`.
fn assert_bad(dir: &Path, name: &str, bytes: impl AsRef<[u8]>, expect: &str) {
    let p = write(dir, name, bytes);
    let msg = match mesh::load(&p) {
        Ok(m) => panic!("{name}: loaded {m:?}, expected an error"),
        Err(e) => e.to_string(),
    };
    assert!(!msg.contains('\n'), "{name}: error is not one line: {msg}");
    assert!(
        msg.contains(name),
        "{name}: error does not name the file: {msg}"
    );
    assert!(
        msg.to_lowercase().contains(expect),
        "{name}: error `{msg}` does not say `{expect}`"
    );
}

#[test]
fn bad_files_give_one_line_errors() {
    let d = tempfile::tempdir().unwrap();
    let d = d.path();
    let m = cube();
    // empty
    assert_bad(d, "empty.obj", "", "empty");
    assert_bad(d, "empty.ply", "", "empty");
    assert_bad(d, "empty.off", "", "empty");
    // truncated
    let obj = obj_text(&m);
    assert_bad(d, "trunc.obj", &obj[..obj.len() - 4], "face");
    let off = mesh::off::to_string(&m);
    assert_bad(d, "trunc.off", &off[..off.len() / 2], "truncated");
    let bin = ply_binary(&m);
    assert_bad(d, "trunc.ply", &bin[..bin.len() - 10], "truncated");
    let asc = ply_ascii(&m);
    assert_bad(d, "trunc_ascii.ply", &asc[..asc.len() - 12], "truncated");
    // NaN / infinite coordinates
    let mut nan = m.clone();
    nan.vertices[2][1] = f64::NAN;
    assert_bad(d, "nan.obj", obj_text(&nan), "nan");
    assert_bad(d, "nan.off", mesh::off::to_string(&nan), "nan");
    assert_bad(d, "nan.ply", ply_binary(&nan), "nan");
    let mut inf = m.clone();
    inf.vertices[0][0] = f64::INFINITY;
    assert_bad(d, "inf.off", mesh::off::to_string(&inf), "infinite");
    assert_bad(d, "inf.ply", ply_binary(&inf), "infinite");
    // The ascii PLY grammar has no `inf`: a parse error, still naming the file.
    assert_bad(d, "inf_ascii.ply", ply_ascii(&inf), "malformed");
    // face index out of range
    let mut oor = m.clone();
    oor.faces[3][1] = 9;
    assert_bad(d, "range.obj", obj_text(&oor), "obj");
    assert_bad(d, "range.off", mesh::off::to_string(&oor), "vertex 9");
    assert_bad(d, "range.ply", ply_binary(&oor), "vertex 9");
    // face with fewer than 3 vertices
    let mut two = m.clone();
    two.faces[1] = vec![0, 1];
    assert_bad(d, "two.obj", obj_text(&two), "2 vertices");
    assert_bad(d, "two.off", mesh::off::to_string(&two), "2 vertices");
    assert_bad(d, "two.ply", ply_ascii(&two), "2 vertices");
    // no faces
    let mut none = m.clone();
    none.faces.clear();
    assert_bad(d, "nofaces.obj", obj_text(&none), "no faces");
    assert_bad(d, "nofaces.off", mesh::off::to_string(&none), "no faces");
    assert_bad(d, "nofaces.ply", ply_ascii(&none), "no faces");
    // not a mesh at all
    assert_bad(d, "garbage.ply", "hello\n", "ply");
    assert_bad(d, "garbage.off", "hello\n", "off");
    assert_bad(d, "mesh.3ds", "MM", "unknown mesh format");
}
