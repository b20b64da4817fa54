//! `met predict`: label every face of any mesh (DESIGN.md section 7). The mesh is prepared with
//! the prep settings stored in the model's `config.json` (cleaned, simplified when larger than
//! the model's input, featurised), labelled by the model, and the labels are carried back to
//! every INPUT face through the prep's face map.

use crate::bundle::Bundle;
use crate::checkpoint::DeviceArg;
use crate::error::{Error, Result};
use crate::mesh::InputMesh;
use crate::model::{Attention, Batch};
use std::path::{Path, PathBuf};

/// Arguments of `met predict`.
#[derive(Debug, Clone, clap::Args)]
pub struct PredictArgs {
    /// Mesh to label (OBJ, PLY or OFF; any size, triangles or polygons).
    pub mesh: PathBuf,
    /// A built-in model's name (`met models` lists them), a model directory, or a run folder
    /// (its `best/` model is used).
    #[arg(long, default_value = crate::builtin::DEFAULT_MODEL)]
    pub model: String,
    /// The up axis of the mesh file: z turns a Z-up file (most STL/CAD exports) to the y-up
    /// frame the built-in models were trained in before labelling it.
    #[arg(long, value_enum, default_value_t)]
    pub up: UpAxis,
    /// Where to write labels.json (one 0-based label per input face, and the class names).
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Also write the input mesh as a PLY with one colour per face.
    #[arg(long)]
    pub ply: Option<PathBuf>,
    /// Add per-face class probabilities to labels.json.
    #[arg(long)]
    pub probabilities: bool,
    /// Attention implementation [default: the one the model was trained with].
    #[arg(long, value_enum)]
    pub attention: Option<Attention>,
    /// Where to compute.
    #[arg(long, value_enum, default_value_t)]
    pub device: DeviceArg,
}

/// `--up`: which axis of the file points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum UpAxis {
    /// y up (OBJ/glTF convention, the MeshCNN data sets).
    #[default]
    Y,
    /// z up (most STL and CAD exports).
    Z,
}

impl UpAxis {
    /// The mesh turned so that its up axis is y: z-up (x, y, z) -> (x, z, -y), a rotation of
    /// -90 degrees about x (no mirror, so face orientation and normals stay right).
    pub fn to_y_up(self, mesh: &InputMesh) -> InputMesh {
        let mut out = mesh.clone();
        if self == UpAxis::Z {
            for v in &mut out.vertices {
                *v = [v[0], v[2], -v[1]];
            }
        }
        out
    }
}

fn mesh_name(path: &Path) -> String {
    path.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The content of labels.json.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Labels {
    /// One 0-based class per input face, in file order.
    pub labels: Vec<u32>,
    pub classes: Vec<String>,
    /// probabilities: [input faces][classes], when asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probabilities: Option<Vec<Vec<f32>>>,
}

/// Label a mesh file; returns the labels and the mesh as read.
pub fn predict_file(args: &PredictArgs) -> Result<(Labels, InputMesh)> {
    let device = args.device.device()?;
    let loaded = crate::builtin::load_model(&args.model, &device)?;
    let info = &loaded.info;
    let input = crate::mesh::load(&args.mesh)?;
    let mut prepared = crate::prep::prepare_mesh(
        args.up.to_y_up(&input),
        None,
        &info.prep,
        &args.mesh,
        &mesh_name(&args.mesh),
        "predict",
    )?;
    // Outputs show the mesh in its own frame.
    prepared.input = input;
    let bundle = &prepared.bundle;
    info.check_fits(bundle, &args.mesh)?;
    let f = bundle.num_faces();
    let attention = args.attention.unwrap_or(info.attention);
    let probs = face_probabilities(&loaded.model, bundle, attention, &device)?;
    let best: Vec<u32> = probs[..f]
        .iter()
        .map(|p| {
            p.iter()
                .enumerate()
                .fold(
                    (0, f32::NEG_INFINITY),
                    |acc, (i, &v)| if v > acc.1 { (i, v) } else { acc },
                )
                .0 as u32
        })
        .collect();
    let n_in = prepared.input.faces.len();
    if prepared.input_to_face.len() != n_in {
        return Err(Error::input(
            &args.mesh,
            format!(
                "prep mapped {} of {n_in} input faces",
                prepared.input_to_face.len()
            ),
        ));
    }
    let mut labels = Vec::with_capacity(n_in);
    for &j in &prepared.input_to_face {
        let j = j as usize;
        if j >= f {
            return Err(Error::input(
                &args.mesh,
                format!("prep mapped an input face to face {j} of {f}"),
            ));
        }
        labels.push(best[j]);
    }
    let probabilities = args.probabilities.then(|| {
        prepared
            .input_to_face
            .iter()
            .map(|&j| probs[j as usize].clone())
            .collect()
    });
    Ok((
        Labels {
            labels,
            classes: info.classes.clone(),
            probabilities,
        },
        prepared.input,
    ))
}

/// probabilities: [N][C] softmax of the model's logits for one bundle.
fn face_probabilities(
    model: &crate::model::MeT,
    bundle: &Bundle,
    attention: Attention,
    device: &candle_core::Device,
) -> Result<Vec<Vec<f32>>> {
    let batch = Batch::from_bundles(&[bundle], device)?;
    let logits = model.forward(&batch, attention, false)?.detach();
    let probs = candle_nn::ops::softmax_last_dim(&logits.squeeze(0)?)?;
    Ok(probs.to_vec2::<f32>()?)
}

/// Run `met predict`.
pub fn run(args: &PredictArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let (labels, input) = predict_file(args)?;
    crate::atomic::write_json(&args.output, &labels)?;
    if let Some(ply) = &args.ply {
        write_colored_ply(ply, &input, &labels.labels)?;
    }
    eprintln!(
        "met: labelled {} faces of {} in {:.2} s -> {}",
        labels.labels.len(),
        args.mesh.display(),
        t0.elapsed().as_secs_f64(),
        args.output.display()
    );
    Ok(())
}

/// Distinct face colours, one per class (cycled beyond 20 classes): Tableau 10 and its light
/// variants, which stay distinguishable side by side.
pub const PALETTE: [[u8; 3]; 20] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
    [174, 199, 232],
    [255, 187, 120],
    [152, 223, 138],
    [255, 152, 150],
    [197, 176, 213],
    [196, 156, 148],
    [247, 182, 210],
    [199, 199, 199],
    [219, 219, 141],
    [158, 218, 229],
];

/// Write `mesh` as a binary PLY whose faces carry `red green blue` from their label.
pub fn write_colored_ply(path: &Path, mesh: &InputMesh, labels: &[u32]) -> Result<()> {
    use ply_rs_bw::ply::{
        Addable, DefaultElement, ElementDef, Encoding, Ply, Property, PropertyDef, PropertyType,
        ScalarType,
    };
    if labels.len() != mesh.faces.len() {
        return Err(Error::invalid(format!(
            "{} labels for {} faces",
            labels.len(),
            mesh.faces.len()
        )));
    }
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = Encoding::BinaryLittleEndian;
    ply.header
        .comments
        .push("face colours = predicted classes (met predict)".into());
    let mut vdef = ElementDef::new("vertex".into());
    for c in ["x", "y", "z"] {
        vdef.properties.add(PropertyDef::new(
            c.into(),
            PropertyType::Scalar(ScalarType::Double),
        ));
    }
    ply.header.elements.add(vdef);
    let mut fdef = ElementDef::new("face".into());
    fdef.properties.add(PropertyDef::new(
        "vertex_indices".into(),
        PropertyType::List(ScalarType::UChar, ScalarType::Int),
    ));
    for c in ["red", "green", "blue"] {
        fdef.properties.add(PropertyDef::new(
            c.into(),
            PropertyType::Scalar(ScalarType::UChar),
        ));
    }
    ply.header.elements.add(fdef);
    let vertices = mesh
        .vertices
        .iter()
        .map(|v| {
            let mut e = DefaultElement::new();
            for (k, c) in ["x", "y", "z"].iter().zip(v) {
                e.insert(k.to_string(), Property::Double(*c));
            }
            e
        })
        .collect();
    ply.payload.insert("vertex".into(), vertices);
    let mut faces = Vec::with_capacity(mesh.faces.len());
    for (face, &l) in mesh.faces.iter().zip(labels) {
        if face.len() > u8::MAX as usize {
            return Err(Error::input(
                path,
                format!("a face with {} vertices does not fit PLY", face.len()),
            ));
        }
        let rgb = PALETTE[l as usize % PALETTE.len()];
        let mut e = DefaultElement::new();
        e.insert(
            "vertex_indices".into(),
            Property::ListInt(face.iter().map(|&i| i as i32).collect()),
        );
        for (k, c) in ["red", "green", "blue"].iter().zip(rgb) {
            e.insert(k.to_string(), Property::UChar(c));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ply_has_one_colour_per_face() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.ply");
        let mesh = InputMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 1.0, 0.5],
            ],
            faces: vec![vec![0, 1, 2], vec![2, 1, 3]],
        };
        write_colored_ply(&p, &mesh, &[0, 3]).unwrap();
        let mut f = std::fs::File::open(&p).unwrap();
        let ply = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new()
            .read_ply(&mut f)
            .unwrap();
        let faces = &ply.payload["face"];
        assert_eq!(faces.len(), 2);
        assert_eq!(ply.payload["vertex"].len(), 4);
        let red = |i: usize| match faces[i]["red"] {
            ply_rs_bw::ply::Property::UChar(r) => r,
            _ => panic!("red is not uchar"),
        };
        assert_eq!(red(0), PALETTE[0][0]);
        assert_eq!(red(1), PALETTE[3][0]);
        assert!(write_colored_ply(&p, &mesh, &[0]).is_err());
    }
}
