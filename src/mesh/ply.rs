//! PLY (ascii, binary little- and big-endian) via `ply-rs-bw`, the maintained fork of `ply-rs`
//! (which has had no release since 2018 and does not build warning-free on current Rust).
//!
//! Reads `element vertex` (properties `x y z`, any numeric type) and `element face` (a list
//! property `vertex_indices` or `vertex_index`, any integer type). Other elements and properties
//! (normals, colours, `tristrips`, ...) are ignored.

use super::InputMesh;
use crate::error::{Error, Result};
use ply_rs_bw::ply::{DefaultElement, Property};
use std::path::Path;

pub fn load(path: &Path) -> Result<InputMesh> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    if file.metadata().map(|m| m.len()).unwrap_or(0) == 0 {
        return Err(Error::input(path, "empty PLY file"));
    }
    let mut reader = std::io::BufReader::new(file);
    let parser = ply_rs_bw::parser::Parser::<DefaultElement>::new();
    let ply = parser.read_ply(&mut reader).map_err(|e| {
        Error::input(
            path,
            format!("malformed or truncated PLY: {}", super::one_line(e)),
        )
    })?;
    let bad = |msg: String| Error::input(path, msg);
    let mut mesh = InputMesh::default();
    let vertices = ply.payload.get("vertex").map(Vec::as_slice).unwrap_or(&[]);
    for (i, v) in vertices.iter().enumerate() {
        let mut xyz = [0f64; 3];
        for (x, name) in xyz.iter_mut().zip(["x", "y", "z"]) {
            *x = v
                .get(name)
                .and_then(scalar)
                .ok_or_else(|| bad(format!("vertex {i} has no numeric `{name}` property")))?;
        }
        mesh.vertices.push(xyz);
    }
    let faces = ply
        .payload
        .get("face")
        .ok_or_else(|| bad("PLY file has no `face` element".into()))?;
    for (i, f) in faces.iter().enumerate() {
        let ids = f
            .get("vertex_indices")
            .or_else(|| f.get("vertex_index"))
            .ok_or_else(|| bad(format!("face {i} has no `vertex_indices` list")))?;
        let ids = index_list(ids).ok_or_else(|| {
            bad(format!(
                "face {i}: `vertex_indices` must be non-negative integers"
            ))
        })?;
        mesh.faces.push(ids);
    }
    Ok(mesh)
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(x) => x as f64,
        Property::UChar(x) => x as f64,
        Property::Short(x) => x as f64,
        Property::UShort(x) => x as f64,
        Property::Int(x) => x as f64,
        Property::UInt(x) => x as f64,
        Property::Float(x) => x as f64,
        Property::Double(x) => x,
        _ => return None,
    })
}

fn index_list(p: &Property) -> Option<Vec<u32>> {
    // `to_u32_list` rejects negative signed values and float lists.
    p.to_u32_list()
}
