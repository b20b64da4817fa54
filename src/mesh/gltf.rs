//! glTF 2.0 (`.gltf` with embedded `data:` or side-by-side buffers, and binary `.glb`) via the
//! `gltf` crate.
//!
//! Every triangle primitive (modes TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN) of every mesh node
//! of the default scene (else the first scene, else every root node) becomes part of one mesh,
//! its positions moved by the node's world transform; faces come in node order (depth first),
//! then primitive order, then index order. Points and lines are skipped. Refused, with a message:
//! compressed geometry (Draco, meshopt) and quantized positions (KHR_mesh_quantization), which
//! would need their own decoders. glTF splits vertices at seams of normals and UVs; corners with
//! bit-identical world positions are welded back into one vertex so the surface is connected.

use super::InputMesh;
use crate::error::{Error, Result};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;
use std::collections::HashMap;
use std::path::Path;

/// A 4x4 column-major matrix (glTF's convention).
type Mat4 = [[f64; 4]; 4];

pub fn load(path: &Path) -> Result<InputMesh> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if bytes.is_empty() {
        return Err(Error::input(path, "empty glTF file"));
    }
    let bad = |m: String| Error::input(path, m);
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| {
        bad(format!(
            "malformed or truncated glTF: {}",
            super::one_line(e)
        ))
    })?;
    if let Some(ext) = gltf.extensions_required().find(|e| !SUPPORTED.contains(e)) {
        return Err(bad(format!(
            "needs glTF extension {ext}, which met does not read"
        )));
    }
    let buffers = load_buffers(&gltf, path)?;
    let roots: Vec<gltf::Node> = match gltf.default_scene().or_else(|| gltf.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            // No scene: the nodes nobody lists as a child.
            let children: std::collections::HashSet<usize> = gltf
                .nodes()
                .flat_map(|n| n.children().map(|c| c.index()).collect::<Vec<_>>())
                .collect();
            gltf.nodes()
                .filter(|n| !children.contains(&n.index()))
                .collect()
        }
    };
    let mut out = Builder::default();
    let identity: Mat4 = std::array::from_fn(|c| std::array::from_fn(|r| (r == c) as u8 as f64));
    for node in roots {
        out.visit(&node, &identity, &buffers, 0).map_err(bad)?;
    }
    if out.mesh.faces.is_empty() {
        return Err(bad("glTF file holds no triangle primitives".into()));
    }
    Ok(out.mesh)
}

/// Extensions that change nothing about positions and triangles.
const SUPPORTED: [&str; 4] = [
    "KHR_materials_unlit",
    "KHR_texture_transform",
    "KHR_materials_emissive_strength",
    "KHR_materials_variants",
];

/// The bytes of every buffer: the GLB's BIN chunk, a base64 `data:` URI, or a file beside `path`.
fn load_buffers(gltf: &gltf::Gltf, path: &Path) -> Result<Vec<Vec<u8>>> {
    use base64::Engine;
    let mut out = Vec::new();
    for b in gltf.buffers() {
        let data = match b.source() {
            gltf::buffer::Source::Bin => gltf
                .blob
                .clone()
                .ok_or_else(|| Error::input(path, "buffer 0 refers to a missing GLB BIN chunk"))?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                let b64 = uri.split_once(";base64,").map(|(_, d)| d).ok_or_else(|| {
                    Error::input(
                        path,
                        format!("buffer {}: only base64 data URIs are read", b.index()),
                    )
                })?;
                base64::engine::general_purpose::STANDARD
                    .decode(b64)
                    .map_err(|e| {
                        Error::input(path, format!("buffer {}: bad base64: {e}", b.index()))
                    })?
            }
            gltf::buffer::Source::Uri(uri) => {
                if uri.contains("://") {
                    return Err(Error::input(
                        path,
                        format!("buffer {}: remote URI {uri} is not read", b.index()),
                    ));
                }
                let file = path.parent().unwrap_or(Path::new(".")).join(uri);
                std::fs::read(&file).map_err(|e| {
                    let msg = format!("buffer {}: cannot read {}: {e}", b.index(), file.display());
                    Error::input(path, msg)
                })?
            }
        };
        if data.len() < b.length() {
            return Err(Error::input(
                path,
                format!(
                    "buffer {} holds {} bytes, {} declared (truncated?)",
                    b.index(),
                    data.len(),
                    b.length()
                ),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

#[derive(Default)]
struct Builder {
    mesh: InputMesh,
    /// Bit pattern of a world position -> its vertex id (exact welding).
    ids: HashMap<[u64; 3], u32>,
}

impl Builder {
    fn visit(
        &mut self,
        node: &gltf::Node,
        parent: &Mat4,
        buffers: &[Vec<u8>],
        depth: usize,
    ) -> std::result::Result<(), String> {
        // A well-formed file is a tree; this only stops a cyclic one from recursing forever.
        if depth > 256 {
            return Err("node hierarchy deeper than 256 (a cycle?)".into());
        }
        let local = node.transform().matrix().map(|c| c.map(f64::from));
        let world = mat_mul(parent, &local);
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                self.primitive(&prim, &world, buffers).map_err(|m| {
                    format!("mesh {} primitive {}: {m}", mesh.index(), prim.index())
                })?;
            }
        }
        for child in node.children() {
            self.visit(&child, &world, buffers, depth + 1)?;
        }
        Ok(())
    }

    fn primitive(
        &mut self,
        prim: &gltf::Primitive,
        world: &Mat4,
        buffers: &[Vec<u8>],
    ) -> std::result::Result<(), String> {
        if !matches!(
            prim.mode(),
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            return Ok(());
        }
        let pos = prim
            .get(&gltf::Semantic::Positions)
            .ok_or("no POSITION attribute")?;
        check_accessor(&pos, &[DataType::F32], Dimensions::Vec3)?;
        if let Some(ix) = prim.indices() {
            check_accessor(
                &ix,
                &[DataType::U8, DataType::U16, DataType::U32],
                Dimensions::Scalar,
            )?;
        }
        let reader = prim.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
        let positions: Vec<[f32; 3]> = reader
            .read_positions()
            .ok_or("POSITION data lies outside its buffer")?
            .collect();
        let local: Vec<u32> = match reader.read_indices() {
            Some(ix) => ix.into_u32().collect(),
            None if prim.indices().is_some() => {
                return Err("index data lies outside its buffer".into())
            }
            None => (0..positions.len() as u32).collect(),
        };
        if let Some(&i) = local.iter().find(|&&i| i as usize >= positions.len()) {
            return Err(format!("index {i} past the {} vertices", positions.len()));
        }
        // A mirroring transform turns the winding around; undo it to keep normals outward.
        let flip = det3(world) < 0.0;
        let ids: Vec<u32> = positions.iter().map(|p| self.vertex(world, p)).collect();
        for mut t in triangles(prim.mode(), &local) {
            if flip {
                t.swap(1, 2);
            }
            self.mesh
                .faces
                .push(t.iter().map(|&i| ids[i as usize]).collect());
        }
        Ok(())
    }

    fn vertex(&mut self, m: &Mat4, p: &[f32; 3]) -> u32 {
        let p = p.map(f64::from);
        let w: [f64; 3] =
            std::array::from_fn(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r]);
        // +0.0 for -0.0, so both weld.
        let key = w.map(|x| (x + 0.0).to_bits());
        let next = self.mesh.vertices.len() as u32;
        *self.ids.entry(key).or_insert_with(|| {
            self.mesh.vertices.push(w);
            next
        })
    }
}

/// Refuse accessors the reader would misread (quantized or odd component types).
fn check_accessor(
    a: &gltf::Accessor,
    types: &[DataType],
    dims: Dimensions,
) -> std::result::Result<(), String> {
    if !types.contains(&a.data_type()) || a.dimensions() != dims || a.normalized() {
        return Err(format!(
            "accessor {} is {:?} {:?}{}; met reads {dims:?} of {types:?} (quantized or compressed \
             geometry is not read)",
            a.index(),
            a.dimensions(),
            a.data_type(),
            if a.normalized() { " normalized" } else { "" }
        ));
    }
    if a.count() == 0 {
        return Err(format!("accessor {} is empty", a.index()));
    }
    if let Some(s) = a.view().and_then(|v| v.stride()) {
        if s < a.size() {
            return Err(format!(
                "accessor {}: stride {s} < element size {}",
                a.index(),
                a.size()
            ));
        }
    }
    if a.view().is_none() && a.sparse().is_none() {
        return Err(format!(
            "accessor {} has no data (compressed geometry is not read)",
            a.index()
        ));
    }
    Ok(())
}

/// Triangles of a primitive's index list (strips and fans unrolled, as the spec draws them).
fn triangles(mode: Mode, ix: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (2..ix.len())
            .map(|i| {
                if i % 2 == 0 {
                    [ix[i - 2], ix[i - 1], ix[i]]
                } else {
                    [ix[i - 1], ix[i - 2], ix[i]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..ix.len()).map(|i| [ix[0], ix[i - 1], ix[i]]).collect(),
        _ => ix.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    }
}

fn mat_mul(a: &Mat4, b: &Mat4) -> Mat4 {
    std::array::from_fn(|c| std::array::from_fn(|r| (0..4).map(|k| a[k][r] * b[c][k]).sum()))
}

/// Determinant of the upper-left 3x3 block.
fn det3(m: &Mat4) -> f64 {
    let c = |i: usize, j: usize| m[j][i];
    c(0, 0) * (c(1, 1) * c(2, 2) - c(1, 2) * c(2, 1))
        - c(0, 1) * (c(1, 0) * c(2, 2) - c(1, 2) * c(2, 0))
        + c(0, 2) * (c(1, 0) * c(2, 1) - c(1, 1) * c(2, 0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_unroll_with_consistent_winding() {
        assert_eq!(
            triangles(Mode::TriangleStrip, &[0, 1, 2, 3]),
            vec![[0, 1, 2], [2, 1, 3]]
        );
        assert_eq!(
            triangles(Mode::TriangleFan, &[0, 1, 2, 3]),
            vec![[0, 1, 2], [0, 2, 3]]
        );
        assert_eq!(triangles(Mode::Triangles, &[0, 1, 2, 3]), vec![[0, 1, 2]]);
    }

    #[test]
    fn transforms_compose_column_major() {
        let mut t: Mat4 = std::array::from_fn(|c| std::array::from_fn(|r| (r == c) as u8 as f64));
        t[3] = [1.0, 2.0, 3.0, 1.0];
        let mut s = t;
        s[3] = [0.0, 0.0, 0.0, 1.0];
        s[0][0] = -2.0;
        let m = mat_mul(&t, &s); // scale, then translate
        let mut b = Builder::default();
        b.vertex(&m, &[1.0, 1.0, 1.0]);
        assert_eq!(b.mesh.vertices[0], [-1.0, 3.0, 4.0]);
        assert!(det3(&m) < 0.0);
    }
}
