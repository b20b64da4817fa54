//! Files a person opens to see a segmentation: the labelled input mesh as GLB (one material per
//! class: Blender, three.js, web viewers), OBJ + MTL (`usemtl` per class), PLY with face or
//! vertex colours, a PNG render with a legend, and one label per line (COSEG's `.seg`).
//!
//! Every writer takes a [`Labelled`] mesh (the input mesh as read, one class per input face, the
//! class names) and writes through [`crate::atomic`]. Colours come from [`PALETTE`], so the same
//! class has the same colour in every file and in labels.json's legend.

pub mod chart;
pub mod glb;
pub mod obj;
pub mod ply;
pub mod png;
pub mod txt;

use crate::error::{Error, Result};
use crate::mesh::InputMesh;
use std::path::Path;

/// Distinct class colours (cycled beyond 20 classes): Tableau 10 and its light variants, which
/// stay distinguishable side by side.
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

/// The sRGB colour of class `c`.
pub fn class_color(c: u32) -> [u8; 3] {
    PALETTE[c as usize % PALETTE.len()]
}

/// One legend entry: a class, its colour as `#rrggbb` and as numbers.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LegendEntry {
    pub class: String,
    pub color: String,
    pub rgb: [u8; 3],
}

/// The legend of `classes`, in class order.
pub fn legend(classes: &[String]) -> Vec<LegendEntry> {
    classes
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let rgb = class_color(i as u32);
            LegendEntry {
                class: c.clone(),
                color: format!("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2]),
                rgb,
            }
        })
        .collect()
}

/// A mesh as read from its file with one class per face.
#[derive(Debug, Clone, Copy)]
pub struct Labelled<'a> {
    pub mesh: &'a InputMesh,
    /// labels: [input faces] 0-based classes, each < classes.len()
    pub labels: &'a [u32],
    pub classes: &'a [String],
}

impl<'a> Labelled<'a> {
    /// Check that the labels fit the mesh and the class list; `path` names the output in errors.
    pub fn new(
        mesh: &'a InputMesh,
        labels: &'a [u32],
        classes: &'a [String],
        path: &Path,
    ) -> Result<Self> {
        if labels.len() != mesh.faces.len() {
            return Err(Error::input(
                path,
                format!("{} labels for {} faces", labels.len(), mesh.faces.len()),
            ));
        }
        if let Some(l) = labels.iter().find(|&&l| l as usize >= classes.len()) {
            return Err(Error::input(
                path,
                format!("label {l} outside the {} classes", classes.len()),
            ));
        }
        Ok(Self {
            mesh,
            labels,
            classes,
        })
    }

    /// Triangles (polygons fanned as prep does) and the class of each.
    pub fn triangles(&self) -> (Vec<[u32; 3]>, Vec<u32>) {
        let tri = crate::mesh::clean::triangulate(self.mesh);
        let labels = tri
            .tri_to_input
            .iter()
            .map(|&p| self.labels[p as usize])
            .collect();
        (tri.mesh.faces, labels)
    }
}

/// `--colors`: where PLY carries the class colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ColorMode {
    /// `red green blue` on each face (MeshLab's face colour mode).
    #[default]
    Face,
    /// On the vertices, each face with its own three corners (CloudCompare, Open3D and the
    /// many viewers that read only vertex colours).
    Vertex,
}
