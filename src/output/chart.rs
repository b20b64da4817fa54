//! Charts as PNG or SVG, drawn with `plotters` (bitmap and SVG backends, text in the bundled
//! DejaVu font): the kit `met plot` draws its curves with, and the confusion-matrix picture of
//! `met eval --confusion-png`.

use super::png::{encode, register_fonts, Image};
use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

pub type Area<DB> = DrawingArea<DB, Shift>;
pub type DrawResult = std::result::Result<(), String>;

/// A picture that can be drawn on any plotters backend.
pub trait Paint {
    fn paint<DB: DrawingBackend>(&self, area: &Area<DB>) -> DrawResult;
}

/// Draw `picture` into `path`, PNG or SVG by its extension.
pub fn draw(path: &Path, (w, h): (u32, u32), picture: &impl Paint) -> Result<()> {
    register_fonts();
    let bad = |e: String| Error::input(path, e);
    match picture_kind(path)? {
        Kind::Svg => {
            let mut svg = String::new();
            {
                let area = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                picture.paint(&area).map_err(bad)?;
                area.present().map_err(|e| bad(e.to_string()))?;
            }
            crate::atomic::write_bytes(path, svg.as_bytes())
        }
        Kind::Png => {
            let mut img = Image {
                width: w as usize,
                height: h as usize,
                pixels: vec![255; w as usize * h as usize * 3],
            };
            {
                let area = BitMapBackend::with_buffer(&mut img.pixels, (w, h)).into_drawing_area();
                picture.paint(&area).map_err(bad)?;
                area.present().map_err(|e| bad(e.to_string()))?;
            }
            crate::atomic::write_bytes(path, &encode(&img).map_err(bad)?)
        }
    }
}

pub enum Kind {
    Png,
    Svg,
}

/// PNG or SVG, by the file's extension.
pub fn picture_kind(path: &Path) -> Result<Kind> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => Ok(Kind::Png),
        Some("svg") => Ok(Kind::Svg),
        _ => Err(Error::input(path, "the picture must end in .png or .svg")),
    }
}

/// The confusion matrix (rows: truth, columns: predicted) as a heat map, each row normalised
/// to its true class's faces, with the share and the face count in every cell.
pub struct Confusion<'a> {
    pub classes: &'a [String],
    /// counts: [truth][predicted] faces
    pub counts: &'a [Vec<u64>],
    pub title: &'a str,
}

impl Paint for Confusion<'_> {
    fn paint<DB: DrawingBackend>(&self, area: &Area<DB>) -> DrawResult {
        confusion(area, self.classes, self.counts, self.title)
    }
}

fn confusion<DB: DrawingBackend>(
    area: &Area<DB>,
    classes: &[String],
    counts: &[Vec<u64>],
    title: &str,
) -> DrawResult {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    area.fill(&WHITE).map_err(e)?;
    let (w, h) = area.dim_in_pixel();
    let c = classes.len().max(1);
    let (left, top) = (150i32, 70i32);
    let cell = (((w as i32 - left - 20).min(h as i32 - top - 60)) / c as i32).max(8);
    let text = |s: u32| ("sans-serif", s).into_font().color(&RGBColor(30, 30, 30));
    area.draw_text(title, &text(18), (12, 10)).map_err(e)?;
    area.draw_text("predicted →", &text(14), (left, top - 44))
        .map_err(e)?;
    area.draw_text("truth ↓", &text(14), (12, top - 20))
        .map_err(e)?;
    for (i, name) in classes.iter().enumerate() {
        let label: String = name.chars().take(16).collect();
        let x = left + i as i32 * cell;
        area.draw_text(&label, &text(13), (x + 2, top - 20))
            .map_err(e)?;
        area.draw_text(
            &label,
            &text(13),
            (12, top + i as i32 * cell + cell / 2 - 7),
        )
        .map_err(e)?;
    }
    for (t, row) in counts.iter().enumerate().take(c) {
        let total: u64 = row.iter().sum();
        for (p, &n) in row.iter().enumerate().take(c) {
            let share = if total > 0 {
                n as f64 / total as f64
            } else {
                0.0
            };
            // White to deep blue.
            let mix = |full: u8| (255.0 - share * (255.0 - full as f64)) as u8;
            let fill = RGBColor(mix(8), mix(69), mix(148));
            let (x, y) = (left + p as i32 * cell, top + t as i32 * cell);
            area.draw(&Rectangle::new(
                [(x, y), (x + cell - 1, y + cell - 1)],
                fill.filled(),
            ))
            .map_err(e)?;
            if cell >= 36 {
                let ink = if share > 0.5 { WHITE } else { BLACK };
                let style = ("sans-serif", 13).into_font().color(&ink);
                area.draw_text(
                    &format!("{:.1}%", 100.0 * share),
                    &style,
                    (x + 4, y + cell / 2 - 15),
                )
                .map_err(e)?;
                area.draw_text(&n.to_string(), &style, (x + 4, y + cell / 2 + 2))
                    .map_err(e)?;
            }
        }
    }
    Ok(())
}
