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

/// Colours a written PLY carries (`red green blue` uchar properties).
#[derive(Debug, Clone, Copy)]
pub enum Colors<'a> {
    None,
    /// One colour per face.
    Face(&'a [[u8; 3]]),
    /// One colour per vertex.
    Vertex(&'a [[u8; 3]]),
}

/// Write `mesh` as a binary little-endian PLY (double `x y z`, polygons as a uchar-counted int
/// list), with `colors` and one `comment` line.
pub fn write(path: &Path, mesh: &InputMesh, colors: Colors, comment: &str) -> Result<()> {
    use ply_rs_bw::ply::{
        Addable, ElementDef, Encoding, Ply, PropertyDef, PropertyType, ScalarType,
    };
    let (face_rgb, vertex_rgb) = match colors {
        Colors::None => (None, None),
        Colors::Face(c) => (Some(c), None),
        Colors::Vertex(c) => (None, Some(c)),
    };
    let bad = |what: &str, n: usize, m: usize| {
        Error::input(path, format!("{n} {what} colours for {m} {what}s"))
    };
    if let Some(c) = face_rgb.filter(|c| c.len() != mesh.faces.len()) {
        return Err(bad("face", c.len(), mesh.faces.len()));
    }
    if let Some(c) = vertex_rgb.filter(|c| c.len() != mesh.vertices.len()) {
        return Err(bad("vertex", c.len(), mesh.vertices.len()));
    }
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = Encoding::BinaryLittleEndian;
    ply.header.comments.push(comment.into());
    let scalar = |name: &str, t| PropertyDef::new(name.into(), PropertyType::Scalar(t));
    let mut vdef = ElementDef::new("vertex".into());
    for c in ["x", "y", "z"] {
        vdef.properties.add(scalar(c, ScalarType::Double));
    }
    let mut fdef = ElementDef::new("face".into());
    fdef.properties.add(PropertyDef::new(
        "vertex_indices".into(),
        PropertyType::List(ScalarType::UChar, ScalarType::Int),
    ));
    let def = if vertex_rgb.is_some() {
        &mut vdef
    } else {
        &mut fdef
    };
    if colors_present(colors) {
        for c in RGB {
            def.properties.add(scalar(c, ScalarType::UChar));
        }
    }
    ply.header.elements.add(vdef);
    ply.header.elements.add(fdef);
    let vertices = mesh
        .vertices
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let mut e = DefaultElement::new();
            for (k, c) in ["x", "y", "z"].iter().zip(v) {
                e.insert(k.to_string(), Property::Double(*c));
            }
            if let Some(rgb) = vertex_rgb {
                insert_rgb(&mut e, rgb[i]);
            }
            e
        })
        .collect();
    ply.payload.insert("vertex".into(), vertices);
    let mut faces = Vec::with_capacity(mesh.faces.len());
    for (i, face) in mesh.faces.iter().enumerate() {
        if face.len() > u8::MAX as usize {
            return Err(Error::input(
                path,
                format!("a face with {} vertices does not fit PLY", face.len()),
            ));
        }
        let mut e = DefaultElement::new();
        e.insert(
            "vertex_indices".into(),
            Property::ListInt(face.iter().map(|&i| i as i32).collect()),
        );
        if let Some(rgb) = face_rgb {
            insert_rgb(&mut e, rgb[i]);
        }
        faces.push(e);
    }
    ply.payload.insert("face".into(), faces);
    crate::atomic::write_with(path, |mut w| {
        ply_rs_bw::writer::Writer::new()
            .write_ply(&mut w, &mut ply)
            .map(|_| ())
            .map_err(|e| Error::io(path, e))
    })
}

const RGB: [&str; 3] = ["red", "green", "blue"];

fn colors_present(c: Colors) -> bool {
    !matches!(c, Colors::None)
}

fn insert_rgb(e: &mut DefaultElement, rgb: [u8; 3]) {
    for (k, c) in RGB.iter().zip(rgb) {
        e.insert(k.to_string(), Property::UChar(c));
    }
}
