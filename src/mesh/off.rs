//! OFF (Object File Format), as written by COSEG and many mesh tools. Hand-written: the format
//! is a dozen lines of grammar and no maintained crate reads it.
//!
//! `OFF` (optionally `COFF`, `NOFF`, ... with per-vertex extras, which are skipped), then
//! `nV nF nE`, then nV vertex lines `x y z ...`, then nF face lines `n i1 .. in [colour]`.
//! `#` starts a comment. The counts line may share the `OFF` line (`OFF 8 6 0`).

use super::InputMesh;
use crate::error::{Error, Result};
use crate::limits::MAX_POLYGON_CORNERS;
use std::io::BufRead;
use std::path::Path;

/// Read OFF text line by line; `path` names the file in errors.
pub fn read(reader: impl BufRead, path: &Path) -> Result<InputMesh> {
    let bad = |msg: String| Error::input(path, msg);
    let mut lines = Lines {
        inner: reader.lines(),
        number: 0,
    };
    let (_, first) = lines
        .next_data()
        .map_err(bad)?
        .ok_or_else(|| bad("empty OFF file".into()))?;
    let mut tokens = first.split_whitespace();
    check_magic(tokens.next().unwrap_or("")).map_err(bad)?;
    // The counts may share the `OFF` line (`OFF 8 6 0`).
    let rest: Vec<String> = tokens.map(str::to_string).collect();
    let (counts_line, counts) = if rest.is_empty() {
        let (n, l) = lines
            .next_data()
            .map_err(bad)?
            .ok_or_else(|| bad("truncated OFF file: no counts line".into()))?;
        (n, l.split_whitespace().map(str::to_string).collect())
    } else {
        (1, rest)
    };
    let count = |i: usize, what: &str| -> Result<usize> {
        counts.get(i).and_then(|s| s.parse().ok()).ok_or_else(|| {
            bad(format!(
                "line {counts_line}: bad {what} count in OFF header"
            ))
        })
    };
    let (nv, nf) = (count(0, "vertex")?, count(1, "face")?);
    super::check_count(nv, "vertices", path)?;
    super::check_count(nf, "faces", path)?;
    // Capacity from the declared counts only up to what a small file could hold.
    let mut mesh = InputMesh {
        vertices: Vec::with_capacity(nv.min(1 << 16)),
        faces: Vec::with_capacity(nf.min(1 << 16)),
    };
    for k in 0..nv {
        let (n, l) = lines
            .next_data()
            .map_err(bad)?
            .ok_or_else(|| bad(format!("truncated OFF file: {k} of {nv} vertices")))?;
        mesh.vertices
            .push(vertex(&l).ok_or_else(|| bad(format!("line {n}: bad vertex `{}`", short(&l))))?);
    }
    for k in 0..nf {
        let (n, l) = lines
            .next_data()
            .map_err(bad)?
            .ok_or_else(|| bad(format!("truncated OFF file: {k} of {nf} faces")))?;
        mesh.faces
            .push(face(&l).map_err(|m| bad(format!("line {n}: {m}")))?);
    }
    if let Some((n, _)) = lines.next_data().map_err(bad)? {
        return Err(bad(format!(
            "line {n}: more data after the {nf} faces the header declares"
        )));
    }
    Ok(mesh)
}

/// `OFF`, optionally with the per-vertex-extras prefixes `ST`, `C`, `N` (`COFF`, `NOFF`,
/// `STCNOFF`, ...). `4OFF` and `nOFF` (4 or n dimensions) and binary OFF are not ours to read.
fn check_magic(magic: &str) -> std::result::Result<(), String> {
    let Some(prefix) = magic.strip_suffix("OFF") else {
        return Err(format!(
            "not an OFF file (first word `{}`, expected `OFF`)",
            short(magic)
        ));
    };
    let rest = prefix.strip_prefix("ST").unwrap_or(prefix);
    let rest = rest.strip_prefix('C').unwrap_or(rest);
    let rest = rest.strip_prefix('N').unwrap_or(rest);
    match rest {
        "" => Ok(()),
        r if r.ends_with('4') || r.ends_with('n') => Err(format!(
            "`{magic}` is a {}-dimensional OFF file; only 3-D meshes are supported",
            if r.ends_with('4') { "4" } else { "n" }
        )),
        _ => Err(format!(
            "not an OFF file (first word `{}`, expected `OFF`)",
            short(magic)
        )),
    }
}

/// `x y z ...` (extra numbers per vertex are colours, normals, texture coordinates).
fn vertex(line: &str) -> Option<[f64; 3]> {
    let mut it = line.split_whitespace();
    let mut xyz = [0f64; 3];
    for x in xyz.iter_mut() {
        *x = it.next()?.parse().ok()?;
    }
    Some(xyz)
}

/// `n i1 .. in [colour]`.
fn face(line: &str) -> std::result::Result<Vec<u32>, String> {
    let mut it = line.split_whitespace();
    let len: usize = it
        .next()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| format!("bad face `{}`", short(line)))?;
    if len > MAX_POLYGON_CORNERS {
        return Err(format!(
            "face with {len} vertices; at most {MAX_POLYGON_CORNERS} are accepted"
        ));
    }
    (0..len)
        .map(|_| it.next().and_then(|s| s.parse::<u32>().ok()))
        .collect::<Option<Vec<u32>>>()
        .ok_or_else(|| format!("face `{}` does not list {len} vertex ids", short(line)))
}

/// At most 60 characters of `s`, for quoting a bad line.
fn short(s: &str) -> String {
    match s.char_indices().nth(60) {
        Some((i, _)) => format!("{}...", &s[..i]),
        None => s.to_string(),
    }
}

/// Non-empty lines with comments removed, numbered from 1.
struct Lines<L> {
    inner: L,
    number: usize,
}

impl<L: Iterator<Item = std::io::Result<String>>> Lines<L> {
    fn next_data(&mut self) -> std::result::Result<Option<(usize, String)>, String> {
        for line in self.inner.by_ref() {
            self.number += 1;
            let line = line.map_err(|e| match e.kind() {
                std::io::ErrorKind::InvalidData => format!("line {}: not text", self.number),
                _ => e.to_string(),
            })?;
            let data = line.split('#').next().unwrap_or("").trim();
            if !data.is_empty() {
                return Ok(Some((self.number, data.to_string())));
            }
        }
        Ok(None)
    }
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
