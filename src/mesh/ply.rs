//! PLY (ascii, binary little- and big-endian) via `ply-rs-bw`, the maintained fork of `ply-rs`
//! (which has had no release since 2018 and does not build warning-free on current Rust).
//!
//! Reads `element vertex` (properties `x y z`, any numeric type) and `element face` (a list
//! property `vertex_indices` or `vertex_index`, any integer type). Other elements and properties
//! (normals, colours, `tristrips`, ...) are skipped.
//!
//! Elements are read into small typed structs ([`Vertex`], [`Face`]; other elements into a
//! zero-sized one), not the crate's per-element hash maps (~400 bytes each), and the header is
//! checked before any element is read: counts within [`MAX_MESH_ELEMENTS`], the properties we
//! need present with usable types. So memory stays proportional to the file's real content.

use super::InputMesh;
use crate::error::{Error, Result};
use crate::limits::MAX_MESH_ELEMENTS;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    DefaultElement, ElementDef, Header, Property, PropertyAccess, PropertyAccessResult as Access,
    PropertyType, ScalarType,
};
use std::io::BufRead;
use std::path::Path;

/// A vertex: x, y, z (the header check makes sure the file has all three).
#[derive(Debug, Clone, Copy, Default)]
struct Vertex {
    xyz: [f64; 3],
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, name: &str, p: ply_rs_bw::ply::Property) -> Access {
        use ply_rs_bw::ply::Property as P;
        let k = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return Access::Ignored,
        };
        self.xyz[k] = match p {
            P::Char(x) => x as f64,
            P::UChar(x) => x as f64,
            P::Short(x) => x as f64,
            P::UShort(x) => x as f64,
            P::Int(x) => x as f64,
            P::UInt(x) => x as f64,
            P::Float(x) => x as f64,
            P::Double(x) => x,
            _ => return Access::UnsupportedType,
        };
        Access::Set
    }
}

/// A face's vertex ids. An empty list, or a negative id, stops the parser at once
/// (`UnsupportedType`; the header check has excluded every other cause of that answer), so a
/// file of empty faces (one byte each) is refused at its first face, not after reading them
/// all. A short non-empty list is kept for [`super::check`] to report with its length.
#[derive(Debug, Clone, Default)]
struct Face {
    ids: Vec<u32>,
}

impl Face {
    fn set<T: Copy + TryInto<u32>>(&mut self, name: &str, v: &[T]) -> Access {
        if !is_index_list(name) {
            return Access::Ignored;
        }
        if v.is_empty() {
            return Access::UnsupportedType;
        }
        match v.iter().map(|&x| x.try_into().ok()).collect() {
            Some(ids) => {
                self.ids = ids;
                Access::Set
            }
            None => Access::UnsupportedType,
        }
    }
}

impl PropertyAccess for Face {
    fn new() -> Self {
        Self::default()
    }
    fn set_list_char(&mut self, name: &str, v: Vec<i8>) -> Access {
        self.set(name, &v)
    }
    fn set_list_uchar(&mut self, name: &str, v: Vec<u8>) -> Access {
        self.set(name, &v)
    }
    fn set_list_short(&mut self, name: &str, v: Vec<i16>) -> Access {
        self.set(name, &v)
    }
    fn set_list_ushort(&mut self, name: &str, v: Vec<u16>) -> Access {
        self.set(name, &v)
    }
    fn set_list_int(&mut self, name: &str, v: Vec<i32>) -> Access {
        self.set(name, &v)
    }
    fn set_list_uint(&mut self, name: &str, v: Vec<u32>) -> Access {
        self.set(name, &v)
    }
}

/// Any other element: nothing kept, so a `Vec` of them allocates nothing.
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

fn is_index_list(name: &str) -> bool {
    name == "vertex_indices" || name == "vertex_index"
}

/// Read a PLY; `path` names the file in errors.
pub fn read(reader: impl BufRead, path: &Path) -> Result<InputMesh> {
    let bad = |msg: String| Error::input(path, msg);
    let mut reader = Reader::new(reader);
    let header = Parser::<Skip>::new()
        .read_header(&mut reader)
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::UnexpectedEof => bad("empty or truncated PLY header".into()),
            _ => bad(format!("not a valid PLY header{}", at_line(e.line()))),
        })?;
    check_header(&header).map_err(bad)?;
    let mut mesh = InputMesh::default();
    let mut has_faces = false;
    for (name, def) in &header.elements {
        let failed = |e: ply_rs_bw::parser::ParseError| bad(payload_error(def, &e));
        match name.as_str() {
            "vertex" => {
                let v = Parser::<Vertex>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(failed)?;
                mesh.vertices = v.into_iter().map(|v| v.xyz).collect();
            }
            "face" => {
                let f = Parser::<Face>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(failed)?;
                mesh.faces = f.into_iter().map(|f| f.ids).collect();
                has_faces = true;
            }
            _ => {
                Parser::<Skip>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(failed)?;
            }
        }
    }
    if !has_faces {
        return Err(bad("PLY file has no `face` element".into()));
    }
    Ok(mesh)
}

/// Refuse, before reading any element, what would make the element reader misbehave: huge
/// counts, elements that take no bytes (a count of them costs time, not file size), a vertex
/// without numeric x y z, a face without an integer index list.
fn check_header(header: &Header) -> std::result::Result<(), String> {
    for (name, def) in &header.elements {
        if def.count > MAX_MESH_ELEMENTS {
            return Err(format!(
                "element `{name}` declares {} entries; at most {MAX_MESH_ELEMENTS} are accepted",
                def.count
            ));
        }
        if def.properties.is_empty() && def.count > 0 {
            return Err(format!("element `{name}` has no properties"));
        }
    }
    if let Some(v) = header.elements.get("vertex") {
        for c in ["x", "y", "z"] {
            match v.properties.get(c).map(|p| &p.data_type) {
                Some(PropertyType::Scalar(_)) => {}
                Some(_) => return Err(format!("vertex property `{c}` is a list, not a number")),
                None => return Err(format!("vertex element has no `{c}` property")),
            }
        }
    }
    if let Some(f) = header.elements.get("face") {
        let list = f.properties.iter().find(|(n, _)| is_index_list(n));
        match list.map(|(_, p)| &p.data_type) {
            Some(PropertyType::List(_, t))
                if !matches!(t, ScalarType::Float | ScalarType::Double) => {}
            Some(_) => return Err("face `vertex_indices` must be a list of integers".into()),
            None => return Err("face element has no `vertex_indices` list".into()),
        }
    }
    Ok(())
}

/// What went wrong reading the entries of element `def`, without the parser's internals.
fn payload_error(def: &ElementDef, e: &ply_rs_bw::parser::ParseError) -> String {
    let name = &def.name;
    let msg = e.to_string();
    if msg.contains("unsupported by the destination element") {
        return if name == "face" {
            format!(
                "a face has no vertex ids, or a negative one{}",
                at_line(e.line())
            )
        } else {
            format!("element `{name}` has a property of an unusable type")
        };
    }
    match e.kind() {
        std::io::ErrorKind::UnexpectedEof => {
            format!(
                "truncated PLY: fewer than the {} `{name}` entries the header declares",
                def.count
            )
        }
        _ => format!("malformed or truncated `{name}` entry{}", at_line(e.line())),
    }
}

fn at_line(line: Option<usize>) -> String {
    line.map(|l| format!(" (line {l})")).unwrap_or_default()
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
    use ply_rs_bw::ply::{Addable, ElementDef, Encoding, Ply, PropertyDef, PropertyType};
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
