//! The per-mesh pipeline, shared by `met prep` (labelled data set items) and `met predict`
//! (one unlabelled file): load -> triangulate -> clean -> simplify when over the limits (labels
//! follow by [`crate::mesh::transfer`]'s rule) -> [`crate::features::compute`] -> padded
//! [`Bundle`].

use super::PrepSettings;
use crate::bundle::{Bundle, BundleMeta, VERSION};
use crate::dataset::{Dataset, Item};
use crate::error::{Error, Result};
use crate::features::Features;
use crate::mesh::transfer::{transfer_labels, FaceLocator};
use crate::mesh::{self, clean, InputMesh, Mesh};
use std::path::Path;

/// One mesh run through the whole pipeline, with the map back to its input faces.
#[derive(Debug, Clone)]
pub struct PreparedMesh {
    /// Labels are -1 when the mesh came without labels.
    pub bundle: crate::bundle::Bundle,
    /// input_to_face: [input faces]  the bundle face that carries each input face's label
    /// (after cleaning and simplification; every input face gets one, degenerate ones too).
    pub input_to_face: Vec<u32>,
    /// The mesh as read from the file.
    pub input: crate::mesh::InputMesh,
    /// Whether the mesh was simplified (false: bundle face i is cleaned face i).
    pub simplified: bool,
}

/// Prepare one unlabelled mesh file (any format [`crate::mesh::load`] reads) as `met predict` needs it.
pub fn prepare_file(
    path: &std::path::Path,
    settings: &PrepSettings,
) -> crate::Result<PreparedMesh> {
    let input = mesh::load(path)?;
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    prepare_mesh(input, None, settings, path, &name, "predict")
}

/// The pipeline on a loaded mesh. `labels`: [input faces] 0-based, -1 unlabelled, or `None`.
/// `path` names the mesh in errors; `source` and `split` go into the bundle's metadata.
pub fn prepare_mesh(
    input: InputMesh,
    labels: Option<&[i64]>,
    settings: &PrepSettings,
    path: &Path,
    source: &str,
    split: &str,
) -> Result<PreparedMesh> {
    settings.check()?;
    mesh::check(&input, path)?;
    if let Some(l) = labels {
        if l.len() != input.faces.len() {
            return Err(Error::input(
                path,
                format!("{} labels for {} faces", l.len(), input.faces.len()),
            ));
        }
    }
    let tri = clean::triangulate(&input);
    let cleaned = clean::clean(&tri.mesh);
    if cleaned.mesh.faces.is_empty() {
        return Err(Error::input(path, "every face is degenerate (zero area)"));
    }
    // Per cleaned face: the input polygon it came from.
    let clean_to_input: Vec<u32> = cleaned
        .kept
        .iter()
        .map(|&t| tri.tri_to_input[t as usize])
        .collect();
    // Per input polygon: a cleaned face that stands for it (its first surviving triangle).
    let mut input_to_clean: Vec<Option<u32>> = vec![None; input.faces.len()];
    for (t, out) in cleaned.input_to_output.iter().enumerate() {
        let p = tri.tri_to_input[t] as usize;
        if input_to_clean[p].is_none() {
            input_to_clean[p] = *out;
        }
    }
    let clean_labels: Option<Vec<i64>> =
        labels.map(|l| clean_to_input.iter().map(|&p| l[p as usize]).collect());

    let needs_simplify = cleaned.mesh.vertices.len() > settings.max_vertices
        || cleaned.mesh.faces.len() > settings.max_faces;
    let (simple, clean_to_simple, simple_labels) = if needs_simplify {
        let simple =
            mesh::simplify::simplify(&cleaned.mesh, settings.max_vertices, settings.max_faces)
                .map_err(|e| Error::input(path, e))?;
        let locator = FaceLocator::new(&simple)
            .ok_or_else(|| Error::input(path, "simplification left no faces"))?;
        let map = locator.nearest_to_faces(&cleaned.mesh);
        let sl = clean_labels
            .as_ref()
            .map(|l| transfer_labels(&cleaned.mesh, l, &simple, &map));
        (simple, map, sl)
    } else {
        let n = cleaned.mesh.faces.len() as u32;
        (cleaned.mesh.clone(), (0..n).collect(), clean_labels)
    };

    // Every input polygon gets a bundle face; fully degenerate ones the face nearest to them.
    let mut locator = None;
    let mut input_to_face = Vec::with_capacity(input.faces.len());
    for (p, c) in input_to_clean.iter().enumerate() {
        let face = match c {
            Some(c) => clean_to_simple[*c as usize],
            None => {
                let loc = locator.get_or_insert_with(|| FaceLocator::new(&simple));
                let loc = loc
                    .as_ref()
                    .ok_or_else(|| Error::input(path, "mesh has no faces"))?;
                loc.nearest(&polygon_centroid(&input, p))
            }
        };
        input_to_face.push(face);
    }

    let feats = crate::features::compute(&simple, &settings.features())
        .map_err(|e| Error::input(path, format!("features: {e}")))?;
    let bundle = assemble(
        &simple,
        &feats,
        simple_labels.as_deref(),
        settings,
        source,
        split,
    )
    .map_err(|m| Error::input(path, m))?;
    bundle.validate(path)?;
    Ok(PreparedMesh {
        bundle,
        input_to_face,
        input,
        simplified: needs_simplify,
    })
}

fn polygon_centroid(input: &InputMesh, p: usize) -> [f64; 3] {
    let f = &input.faces[p];
    let mut c = [0.0; 3];
    for &v in f {
        for (ck, x) in c.iter_mut().zip(input.vertices[v as usize]) {
            *ck += x / f.len() as f64;
        }
    }
    c
}

/// The padded bundle of one mesh (N = settings.pad_to, K = max(3, max degree)).
fn assemble(
    mesh: &Mesh,
    f: &Features,
    labels: Option<&[i64]>,
    settings: &PrepSettings,
    source: &str,
    split: &str,
) -> std::result::Result<Bundle, String> {
    let nf = mesh.faces.len();
    let n = settings.pad_to;
    let d = crate::features::feature_width(settings.eigenvectors, settings.hks, settings.sdf);
    if nf > n {
        return Err(format!("{nf} faces do not fit the padded size {n}"));
    }
    if f.features.len() != nf * d || f.neighbors.len() != nf || f.cluster.len() != nf {
        return Err(format!(
            "feature stage returned {} values / {} neighbour rows / {} clusters for {nf} faces",
            f.features.len(),
            f.neighbors.len(),
            f.cluster.len()
        ));
    }
    let k = f.neighbors.iter().map(Vec::len).max().unwrap_or(0).max(3);
    let mut features = vec![0f32; n * d];
    features[..nf * d].copy_from_slice(&f.features);
    let mut neighbors = vec![-1i64; n * k];
    for (i, row) in f.neighbors.iter().enumerate() {
        for (j, &x) in row.iter().enumerate() {
            neighbors[i * k + j] = x as i64;
        }
    }
    let pad = |real: Vec<i64>| {
        let mut v = real;
        v.resize(n, -1);
        v
    };
    let cluster = pad(f.cluster.iter().map(|&c| c as i64).collect());
    let labels = pad(labels.map_or_else(|| vec![-1; nf], <[i64]>::to_vec));
    let mut valid = vec![0u8; n];
    valid[..nf].fill(1);
    let mut area = vec![0f32; n];
    for (a, &x) in area.iter_mut().zip(&f.area) {
        *a = x as f32;
    }
    let vertices: Vec<f32> = f.vertices.iter().flatten().map(|&x| x as f32).collect();
    let faces: Vec<i64> = mesh.faces.iter().flatten().map(|&v| v as i64).collect();
    let bundle = Bundle {
        meta: BundleMeta {
            version: VERSION,
            source: source.to_string(),
            split: split.to_string(),
            num_faces: nf,
            num_vertices: f.vertices.len(),
            num_clusters: f.num_clusters,
            eigenvectors: settings.eigenvectors,
            lambda: settings.lambda,
            hks: settings.hks,
            sdf: settings.sdf,
            standardise: settings.standardise,
        },
        n,
        k,
        features,
        neighbors,
        cluster,
        valid,
        area,
        labels,
        vertices,
        faces,
    };
    Ok(bundle)
}

/// Prepare one data set item (load, labels, pipeline).
pub fn prepare_item(ds: &Dataset, item: &Item, settings: &PrepSettings) -> Result<PreparedMesh> {
    let input = mesh::load(&item.mesh)?;
    let labels = ds.read_labels(item, &input)?;
    prepare_mesh(
        input,
        Some(&labels),
        settings,
        &item.mesh,
        &item.source,
        &item.split,
    )
}
