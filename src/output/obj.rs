//! Wavefront OBJ + MTL: the input mesh with faces in file order and a `usemtl` line wherever the
//! class changes, one material per class (`Kd` = the class colour). Face order is kept (rather
//! than grouping faces by class) so face i of the OBJ is face i of labels.json.

use super::{class_color, Labelled};
use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Write `obj` and its material library beside it (same stem, `.mtl`).
pub fn write(obj: &Path, m: &Labelled) -> Result<()> {
    let mtl = obj.with_extension("mtl");
    let mtl_name = mtl
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "labels.mtl".into());
    let names = material_names(m.classes);
    crate::atomic::write_with(&mtl, |w| {
        let io = |e| Error::io(&mtl, e);
        writeln!(w, "# met predict: one material per class").map_err(io)?;
        for (c, name) in names.iter().enumerate() {
            let [r, g, b] = class_color(c as u32).map(|x| x as f64 / 255.0);
            writeln!(
                w,
                "\nnewmtl {name}\nKa 0 0 0\nKd {r:.4} {g:.4} {b:.4}\nKs 0 0 0\nd 1\nillum 1"
            )
            .map_err(io)?;
        }
        Ok(())
    })?;
    crate::atomic::write_with(obj, |w| {
        write_obj(w, m, &names, &mtl_name).map_err(|e| Error::io(obj, e))
    })
}

fn write_obj(w: &mut dyn Write, m: &Labelled, names: &[String], mtl: &str) -> std::io::Result<()> {
    writeln!(
        w,
        "# met predict: faces in input order, materials = predicted classes"
    )?;
    writeln!(w, "mtllib {mtl}")?;
    for v in &m.mesh.vertices {
        writeln!(w, "v {} {} {}", v[0], v[1], v[2])?;
    }
    let mut current = None;
    for (f, &l) in m.mesh.faces.iter().zip(m.labels) {
        if current != Some(l) {
            writeln!(w, "usemtl {}", names[l as usize])?;
            current = Some(l);
        }
        write!(w, "f")?;
        for &v in f {
            write!(w, " {}", v as u64 + 1)?;
        }
        writeln!(w)?;
    }
    Ok(())
}

/// Material names: the class name with anything but letters, digits, `_`, `-` and `.` turned to
/// `_` (OBJ names end at white space), made unique with the class index where two collide.
pub fn material_names(classes: &[String]) -> Vec<String> {
    let clean: Vec<String> = classes
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let s: String = c
                .chars()
                .map(|ch| {
                    if ch.is_alphanumeric() || "_-.".contains(ch) {
                        ch
                    } else {
                        '_'
                    }
                })
                .collect();
            if s.is_empty() {
                format!("class{i}")
            } else {
                s
            }
        })
        .collect();
    clean
        .iter()
        .enumerate()
        .map(|(i, s)| {
            if clean.iter().filter(|t| *t == s).count() > 1 {
                format!("{s}_{i}")
            } else {
                s.clone()
            }
        })
        .collect()
}
