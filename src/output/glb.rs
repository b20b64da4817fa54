//! Binary glTF 2.0 (GLB): the input mesh (polygons fanned into triangles) as one mesh with one
//! primitive per class present, each with its own material (name = class name, base colour =
//! class colour, matte, double-sided since input meshes are not always consistently wound).
//!
//! Written by hand rather than with a glTF crate: a GLB is a 12-byte header, a JSON chunk and a
//! binary chunk, and the JSON needed here is a dozen objects. Layout of the BIN chunk: positions
//! (f32 VEC3), then the u32 indices of each primitive one after the other. No normals are
//! written: glTF viewers then shade flat, which shows the faces' classes crisply. The tests run
//! the Khronos validator over these files.

use super::{class_color, Labelled};
use crate::error::{Error, Result};
use serde_json::{json, Value};
use std::path::Path;

const GLB_MAGIC: u32 = 0x4654_6C67; // "glTF"
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// Write `m` to `path` as GLB; `name` becomes the mesh and node name.
pub fn write(path: &Path, m: &Labelled, name: &str) -> Result<()> {
    let bytes = encode(m, name).map_err(|e| Error::input(path, e))?;
    crate::atomic::write_bytes(path, &bytes)
}

/// The GLB file of `m`.
pub fn encode(m: &Labelled, name: &str) -> std::result::Result<Vec<u8>, String> {
    let (tris, labels) = m.triangles();
    if tris.is_empty() {
        return Err("no triangles to write".into());
    }
    let mut bin: Vec<u8> = Vec::new();
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for v in &m.mesh.vertices {
        for k in 0..3 {
            let x = v[k] as f32;
            if !x.is_finite() {
                return Err("a vertex coordinate does not fit f32".into());
            }
            lo[k] = lo[k].min(x);
            hi[k] = hi[k].max(x);
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    let positions_len = bin.len();
    let mut accessors = vec![json!({
        "bufferView": 0, "componentType": FLOAT, "count": m.mesh.vertices.len(),
        "type": "VEC3", "min": lo, "max": hi,
    })];
    let mut primitives = Vec::new();
    let indices_start = bin.len();
    for c in 0..m.classes.len() as u32 {
        let start = bin.len() - indices_start;
        let mut count = 0usize;
        for (t, _) in tris.iter().zip(&labels).filter(|(_, &l)| l == c) {
            for &v in t {
                bin.extend_from_slice(&v.to_le_bytes());
            }
            count += 3;
        }
        if count == 0 {
            continue; // an accessor may not be empty; the material stays for the legend
        }
        primitives.push(json!({
            "attributes": { "POSITION": 0 },
            "indices": accessors.len(),
            "material": c,
            "mode": 4,
        }));
        accessors.push(json!({
            "bufferView": 1, "byteOffset": start, "componentType": UNSIGNED_INT,
            "count": count, "type": "SCALAR",
        }));
    }
    let materials: Vec<Value> = (0..m.classes.len())
        .map(|c| {
            let [r, g, b] = class_color(c as u32).map(srgb_to_linear);
            json!({
                "name": m.classes[c],
                "pbrMetallicRoughness": {
                    "baseColorFactor": [r, g, b, 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 1.0,
                },
                "doubleSided": true,
            })
        })
        .collect();
    let doc = json!({
        "asset": { "version": "2.0", "generator": concat!("met ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "name": name }],
        "meshes": [{ "name": name, "primitives": primitives }],
        "materials": materials,
        "accessors": accessors,
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": positions_len, "target": ARRAY_BUFFER },
            { "buffer": 0, "byteOffset": indices_start, "byteLength": bin.len() - indices_start,
              "target": ELEMENT_ARRAY_BUFFER },
        ],
        "buffers": [{ "byteLength": bin.len() }],
    });
    let json = serde_json::to_vec(&doc).map_err(|e| e.to_string())?;
    Ok(container(json, bin))
}

/// Header + JSON chunk (space-padded) + BIN chunk (zero-padded), every chunk 4-byte aligned.
fn container(mut json: Vec<u8>, mut bin: Vec<u8>) -> Vec<u8> {
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    for word in [GLB_MAGIC, 2, total as u32, json.len() as u32, CHUNK_JSON] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    out.extend_from_slice(&json);
    for word in [bin.len() as u32, CHUNK_BIN] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    out.extend_from_slice(&bin);
    out
}

/// glTF colour factors are linear; the palette is sRGB.
fn srgb_to_linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    let lin = if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    };
    (lin * 1e6).round() / 1e6
}
