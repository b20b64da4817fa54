//! PLY with the class colours on the faces or, for viewers that read only vertex colours, on
//! the vertices (each face then gets its own three corners, so colours do not blend across
//! class borders). The format itself is [`crate::mesh::ply::write`], beside the reader.

use super::{class_color, ColorMode, Labelled};
use crate::error::Result;
use crate::mesh::ply::{write as write_ply, Colors};
use crate::mesh::InputMesh;
use std::path::Path;

pub fn write(path: &Path, m: &Labelled, mode: ColorMode) -> Result<()> {
    let colors: Vec<[u8; 3]> = m.labels.iter().map(|&l| class_color(l)).collect();
    let comment = "colours = predicted classes (met predict)";
    match mode {
        ColorMode::Face => write_ply(path, m.mesh, Colors::Face(&colors), comment),
        ColorMode::Vertex => {
            let (split, corner_colors) = split_corners(m.mesh, &colors);
            write_ply(path, &split, Colors::Vertex(&corner_colors), comment)
        }
    }
}

/// The mesh with every face corner a vertex of its own, and each corner's face colour.
fn split_corners(mesh: &InputMesh, face_colors: &[[u8; 3]]) -> (InputMesh, Vec<[u8; 3]>) {
    let corners: usize = mesh.faces.iter().map(Vec::len).sum();
    let mut out = InputMesh {
        vertices: Vec::with_capacity(corners),
        faces: Vec::with_capacity(mesh.faces.len()),
    };
    let mut colors = Vec::with_capacity(corners);
    for (f, &rgb) in mesh.faces.iter().zip(face_colors) {
        let base = out.vertices.len() as u32;
        out.vertices
            .extend(f.iter().map(|&v| mesh.vertices[v as usize]));
        colors.extend(std::iter::repeat_n(rgb, f.len()));
        out.faces.push((base..base + f.len() as u32).collect());
    }
    (out, colors)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ply_rs_bw::ply::{DefaultElement, Property};

    fn read(p: &Path) -> ply_rs_bw::ply::Ply<DefaultElement> {
        let mut f = std::fs::File::open(p).unwrap();
        ply_rs_bw::parser::Parser::<DefaultElement>::new()
            .read_ply(&mut f)
            .unwrap()
    }

    fn red(e: &DefaultElement) -> u8 {
        match e["red"] {
            Property::UChar(r) => r,
            _ => panic!("red is not uchar"),
        }
    }

    #[test]
    fn face_and_vertex_colours() {
        let dir = tempfile::tempdir().unwrap();
        let mesh = InputMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 1.0, 0.5],
            ],
            faces: vec![vec![0, 1, 2], vec![2, 1, 3]],
        };
        let classes = ["a", "b", "c", "d"].map(String::from);
        let p = dir.path().join("c.ply");
        let m = Labelled::new(&mesh, &[0, 3], &classes, &p).unwrap();
        write(&p, &m, ColorMode::Face).unwrap();
        let ply = read(&p);
        assert_eq!(ply.payload["vertex"].len(), 4);
        assert_eq!(red(&ply.payload["face"][0]), class_color(0)[0]);
        assert_eq!(red(&ply.payload["face"][1]), class_color(3)[0]);

        write(&p, &m, ColorMode::Vertex).unwrap();
        let ply = read(&p);
        assert_eq!(ply.payload["vertex"].len(), 6);
        assert_eq!(red(&ply.payload["vertex"][2]), class_color(0)[0]);
        assert_eq!(red(&ply.payload["vertex"][3]), class_color(3)[0]);
        assert!(Labelled::new(&mesh, &[0], &classes, &p).is_err());
        assert!(Labelled::new(&mesh, &[0, 4], &classes, &p).is_err());
    }
}
