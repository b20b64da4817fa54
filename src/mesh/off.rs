//! OFF (Object File Format), as written by COSEG and many mesh tools. Hand-written: the format
//! is a dozen lines of grammar and no maintained crate reads it.
//!
//! `OFF` (optionally `COFF`, `NOFF`, ... with per-vertex extras, which are skipped), then
//! `nV nF nE`, then nV vertex lines `x y z ...`, then nF face lines `n i1 .. in [colour]`.
//! `#` starts a comment. The counts line may share the `OFF` line (`OFF 8 6 0`).

use super::InputMesh;
use crate::error::{Error, Result};
use std::path::Path;

pub fn load(path: &Path) -> Result<InputMesh> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse(&text).map_err(|msg| Error::input(path, msg))
}

/// Parse OFF text; the error says what is wrong without the file name.
pub fn parse(text: &str) -> std::result::Result<InputMesh, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty());
    let (_, first) = lines.next().ok_or("empty OFF file")?;
    let mut tokens = first.split_whitespace();
    let magic = tokens.next().unwrap_or("");
    if !magic.ends_with("OFF") {
        return Err(format!(
            "not an OFF file (first word `{magic}`, expected `OFF`)"
        ));
    }
    // Extra numbers per vertex line beyond x y z are allowed (normals, colours, texture).
    let rest: Vec<&str> = tokens.collect();
    let counts_line;
    let counts: Vec<&str> = if rest.is_empty() {
        let (n, l) = lines.next().ok_or("truncated OFF file: no counts line")?;
        counts_line = n;
        l.split_whitespace().collect()
    } else {
        counts_line = 1;
        rest
    };
    let count = |i: usize, what: &str| -> std::result::Result<usize, String> {
        counts
            .get(i)
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| format!("line {counts_line}: bad {what} count in OFF header"))
    };
    let (nv, nf) = (count(0, "vertex")?, count(1, "face")?);
    let mut mesh = InputMesh {
        vertices: Vec::with_capacity(nv.min(1 << 24)),
        faces: Vec::with_capacity(nf.min(1 << 24)),
    };
    for k in 0..nv {
        let (n, l) = lines
            .next()
            .ok_or_else(|| format!("truncated OFF file: {k} of {nv} vertices"))?;
        let mut xyz = [0f64; 3];
        let mut it = l.split_whitespace();
        for x in xyz.iter_mut() {
            *x = it
                .next()
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| format!("line {n}: bad vertex `{l}`"))?;
        }
        mesh.vertices.push(xyz);
    }
    for k in 0..nf {
        let (n, l) = lines
            .next()
            .ok_or_else(|| format!("truncated OFF file: {k} of {nf} faces"))?;
        let mut it = l.split_whitespace();
        let len: usize = it
            .next()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| format!("line {n}: bad face `{l}`"))?;
        let face = (0..len)
            .map(|_| it.next().and_then(|s| s.parse::<u32>().ok()))
            .collect::<Option<Vec<u32>>>()
            .ok_or_else(|| format!("line {n}: face `{l}` does not list {len} vertex ids"))?;
        mesh.faces.push(face);
    }
    Ok(mesh)
}

/// OFF text of a mesh (used by tests and to export fixtures).
pub fn to_string(mesh: &InputMesh) -> String {
    use std::fmt::Write;
    let mut s = format!("OFF\n{} {} 0\n", mesh.vertices.len(), mesh.faces.len());
    for v in &mesh.vertices {
        let _ = writeln!(s, "{} {} {}", v[0], v[1], v[2]);
    }
    for f in &mesh.faces {
        let _ = write!(s, "{}", f.len());
        for i in f {
            let _ = write!(s, " {i}");
        }
        s.push('\n');
    }
    s
}
