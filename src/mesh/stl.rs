//! STL (ascii and binary) via `stl_io`. STL is a triangle soup: every facet repeats its three
//! corners. `stl_io` welds corners with bit-identical coordinates into one vertex (STL writers
//! emit the same float for a shared corner, so exact welding recovers the surface); facet
//! normals and the binary attribute bytes are ignored. Faces stay in file order.

use super::InputMesh;
use crate::error::{Error, Result};
use std::path::Path;

/// Binary STL: an 80-byte header, a little-endian u32 facet count, then 50 bytes per facet.
const HEADER: usize = 84;
const FACET: usize = 50;

pub fn load(path: &Path) -> Result<InputMesh> {
    let mut bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if bytes.is_empty() {
        return Err(Error::input(path, "empty STL file"));
    }
    prepare_bytes(&mut bytes).map_err(|m| Error::input(path, m))?;
    let stl = stl_io::read_stl(&mut std::io::Cursor::new(bytes)).map_err(|e| {
        Error::input(
            path,
            format!("malformed or truncated STL: {}", super::one_line(e)),
        )
    })?;
    Ok(InputMesh {
        vertices: stl
            .vertices
            .iter()
            .map(|v| [v[0] as f64, v[1] as f64, v[2] as f64])
            .collect(),
        faces: stl
            .faces
            .iter()
            .map(|f| f.vertices.iter().map(|&i| i as u32).collect())
            .collect(),
    })
}

/// Decide ascii or binary ourselves and nudge the bytes so that `stl_io`'s own test (the file
/// starts with `solid `) agrees: many binary writers put `solid` in the header too, and some
/// ascii files open with a bare `solid` line. A binary file must hold its stated facet count.
fn prepare_bytes(bytes: &mut Vec<u8>) -> std::result::Result<(), String> {
    let binary_len = (bytes.len() >= HEADER).then(|| {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        (n, HEADER + n * FACET)
    });
    if let Some((_, want)) = binary_len {
        if bytes.len() >= want {
            // Binary: the header is free text and ignored, so blank a leading `solid`.
            if bytes.starts_with(b"solid") {
                bytes[..5].fill(b' ');
            }
            return Ok(());
        }
    }
    if bytes.starts_with(b"solid") {
        if !bytes.starts_with(b"solid ") {
            // `solid\n` (no name): give the line a name so the ascii reader accepts it.
            bytes.splice(5..5, *b" met");
        }
        return Ok(());
    }
    match binary_len {
        Some((n, want)) => Err(format!(
            "truncated binary STL: the header promises {n} facets ({want} bytes), the file has {} bytes",
            bytes.len()
        )),
        None => Err(format!(
            "not an STL file: {} bytes, neither `solid ...` text nor an 84-byte binary header",
            bytes.len()
        )),
    }
}
