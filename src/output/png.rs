//! A headless picture of a labelled mesh: four fixed views (front, right, back, three-quarter
//! from above) in flat shading with one light, the class colours, and a legend with each
//! class's share of the surface.
//!
//! The views are rasterised here with a z-buffer: orthographic, flat shading and a known light
//! are twenty lines of edge functions, and neither an OpenGL context nor a GPU is available on
//! a server. Text and legend go through `plotters` (bitmap backend, the bundled DejaVu font,
//! so nothing depends on system fonts) and the file is encoded with `png`.

use super::{class_color, Labelled};
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// Canvas: a 2x2 grid of square views on the left, the legend on the right.
const TILE: usize = 480;
const TITLE_H: usize = 36;
pub const LEGEND_W: usize = 340;
pub const WIDTH: usize = 2 * TILE + LEGEND_W;
pub const HEIGHT: usize = TITLE_H + 2 * TILE;
/// Supersampling per axis (edges are averaged over SS x SS samples).
const SS: usize = 2;
pub const BACKGROUND: [u8; 3] = [250, 250, 250];

/// An RGB image, rows top to bottom. pixels: [height * width * 3]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
}

/// Render `m` (its mesh in a y-up frame) and write the PNG; `title` heads the picture.
pub fn write(path: &Path, m: &Labelled, title: &str) -> Result<()> {
    let img = render(m, title).map_err(|e| Error::input(path, e))?;
    let bytes = encode(&img).map_err(|e| Error::input(path, e))?;
    crate::atomic::write_bytes(path, &bytes)
}

/// The picture of `m`: views, titles and legend.
pub fn render(m: &Labelled, title: &str) -> std::result::Result<Image, String> {
    let mut img = Image {
        width: WIDTH,
        height: HEIGHT,
        pixels: BACKGROUND.repeat(WIDTH * HEIGHT),
    };
    let (tris, labels) = m.triangles();
    for (i, view) in VIEWS.iter().enumerate() {
        let (x0, y0) = ((i % 2) * TILE, TITLE_H + (i / 2) * TILE);
        draw_view(&mut img, (x0, y0), &m.mesh.vertices, &tris, &labels, view);
    }
    annotate(&mut img, m, title).map_err(|e| format!("drawing the legend: {e}"))?;
    Ok(img)
}

struct View {
    name: &'static str,
    /// Unit vector from the object towards the viewer.
    eye: [f64; 3],
    /// Up on the screen, before orthogonalising against `eye`.
    up: [f64; 3],
}

const VIEWS: [View; 4] = [
    View {
        name: "front",
        eye: [0.0, 0.0, 1.0],
        up: [0.0, 1.0, 0.0],
    },
    View {
        name: "right",
        eye: [1.0, 0.0, 0.0],
        up: [0.0, 1.0, 0.0],
    },
    View {
        name: "back",
        eye: [0.0, 0.0, -1.0],
        up: [0.0, 1.0, 0.0],
    },
    // Azimuth 45 degrees, elevation 30 degrees.
    View {
        name: "3/4 above",
        eye: [0.612_372, 0.5, 0.612_372],
        up: [0.0, 1.0, 0.0],
    },
];

/// Rasterise one view into the TILE x TILE square at `origin`.
fn draw_view(
    img: &mut Image,
    origin: (usize, usize),
    vertices: &[[f64; 3]],
    tris: &[[u32; 3]],
    labels: &[u32],
    view: &View,
) {
    use crate::mesh::{cross, dot, norm, sub};
    let unit = |v: [f64; 3]| {
        let n = norm(&v).max(1e-300);
        [v[0] / n, v[1] / n, v[2] / n]
    };
    let ez = unit(view.eye);
    let ex = unit(cross(&view.up, &ez));
    let ey = cross(&ez, &ex);
    // Light from the upper left, in front of the viewer.
    let light: [f64; 3] = std::array::from_fn(|k| -0.35 * ex[k] + 0.48 * ey[k] + 0.8 * ez[k]);
    let cam: Vec<[f64; 3]> = vertices
        .iter()
        .map(|v| [dot(v, &ex), dot(v, &ey), dot(v, &ez)])
        .collect();
    let used = tris.iter().flatten().map(|&v| cam[v as usize]);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in used {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let n = TILE * SS;
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12);
    let scale = 0.86 * n as f64 / extent;
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    // Screen position of a camera-space point: x right, y down, in samples.
    let screen = |p: &[f64; 3]| {
        [
            n as f64 / 2.0 + (p[0] - centre[0]) * scale,
            n as f64 / 2.0 - (p[1] - centre[1]) * scale,
            p[2],
        ]
    };
    let mut depth = vec![f64::NEG_INFINITY; n * n];
    let mut color = vec![BACKGROUND.map(f32::from); n * n];
    for (t, &l) in tris.iter().zip(labels) {
        let [a, b, c] = t.map(|v| &vertices[v as usize]);
        let normal = unit(cross(&sub(b, a), &sub(c, a)));
        // Two-sided: input meshes are not always consistently oriented.
        let shade = 0.3 + 0.7 * dot(&normal, &light).abs().min(1.0);
        let rgb = class_color(l).map(|x| (x as f64 * shade) as f32);
        let p = t.map(|v| screen(&cam[v as usize]));
        fill_triangle(&p, n, |i, z| {
            if z > depth[i] {
                depth[i] = z;
                color[i] = rgb;
            }
        });
    }
    downsample(img, origin, &color, n);
}

/// Box filter the n x n samples (SS per pixel and axis) into the tile at `origin`.
fn downsample(img: &mut Image, origin: (usize, usize), color: &[[f32; 3]], n: usize) {
    for y in 0..TILE {
        for x in 0..TILE {
            let mut sum = [0f32; 3];
            for sy in 0..SS {
                for sx in 0..SS {
                    let c = color[(y * SS + sy) * n + x * SS + sx];
                    for (s, c) in sum.iter_mut().zip(c) {
                        *s += c;
                    }
                }
            }
            let o = ((origin.1 + y) * img.width + origin.0 + x) * 3;
            for (px, s) in img.pixels[o..o + 3].iter_mut().zip(sum) {
                *px = (s / (SS * SS) as f32).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}

/// Call `plot(sample index, depth)` for every sample centre of the n x n grid inside the
/// triangle `p` (screen x, y and depth per corner), depth interpolated linearly.
fn fill_triangle(p: &[[f64; 3]; 3], n: usize, mut plot: impl FnMut(usize, f64)) {
    let area =
        (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
    if area.abs() < 1e-12 {
        return; // edge-on or degenerate: covers no sample centre
    }
    let lo = |k: usize| {
        p.iter()
            .map(|q| q[k])
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0) as usize
    };
    let hi = |k: usize| {
        (p.iter()
            .map(|q| q[k])
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil() as usize)
            .min(n)
    };
    for y in lo(1)..hi(1) {
        let cy = y as f64 + 0.5;
        for x in lo(0)..hi(0) {
            let cx = x as f64 + 0.5;
            let edge = |a: &[f64; 3], b: &[f64; 3]| {
                (b[0] - a[0]) * (cy - a[1]) - (cx - a[0]) * (b[1] - a[1])
            };
            let w = [edge(&p[1], &p[2]), edge(&p[2], &p[0]), edge(&p[0], &p[1])].map(|e| e / area);
            if w.iter().all(|&x| x >= 0.0) {
                plot(y * n + x, w[0] * p[0][2] + w[1] * p[1][2] + w[2] * p[2][2]);
            }
        }
    }
}

/// Title, view names, legend boxes with each class's share of the mesh's area.
fn annotate(img: &mut Image, m: &Labelled, title: &str) -> std::result::Result<(), String> {
    register_fonts();
    let (w, h) = (img.width as u32, img.height as u32);
    let root = BitMapBackend::with_buffer(&mut img.pixels, (w, h)).into_drawing_area();
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    let text = |size: u32| {
        ("sans-serif", size)
            .into_font()
            .color(&RGBColor(40, 40, 40))
    };
    root.draw_text(title, &text(20), (12, 8)).map_err(err)?;
    for (i, view) in VIEWS.iter().enumerate() {
        let (x0, y0) = ((i % 2) * TILE, TITLE_H + (i / 2) * TILE);
        root.draw_text(view.name, &text(15), (x0 as i32 + 10, y0 as i32 + 6))
            .map_err(err)?;
    }
    let share = class_area_share(m);
    let x = (2 * TILE + 16) as i32;
    root.draw_text(
        "classes (share of area)",
        &text(17),
        (x, TITLE_H as i32 + 10),
    )
    .map_err(err)?;
    // Rows that fit the canvas (30 classes); a longer list is cut with a note.
    let rows = (HEIGHT - TITLE_H - 80) / 30;
    for (c, name) in m.classes.iter().enumerate().take(rows) {
        let y = TITLE_H as i32 + 44 + 30 * c as i32;
        let [r, g, b] = class_color(c as u32);
        root.draw(&Rectangle::new(
            [(x, y), (x + 22, y + 22)],
            RGBColor(r, g, b).filled(),
        ))
        .map_err(err)?;
        let label = format!("{name}  {:.1}%", 100.0 * share[c]);
        root.draw_text(&label, &text(16), (x + 32, y + 2))
            .map_err(err)?;
    }
    if m.classes.len() > rows {
        let y = (TITLE_H + 44 + 30 * rows) as i32;
        let more = format!("... {} more classes", m.classes.len() - rows);
        root.draw_text(&more, &text(15), (x, y)).map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// share: [classes] fraction of the mesh's surface area labelled with each class.
pub fn class_area_share(m: &Labelled) -> Vec<f64> {
    let (tris, labels) = m.triangles();
    let mut area = vec![0.0; m.classes.len()];
    for (t, &l) in tris.iter().zip(&labels) {
        let [a, b, c] = t.map(|v| &m.mesh.vertices[v as usize]);
        area[l as usize] += crate::mesh::triangle_area(a, b, c);
    }
    let total: f64 = area.iter().sum();
    area.iter().map(|a| a / total.max(1e-300)).collect()
}

/// Make the bundled DejaVu Sans the `sans-serif` of every plotters drawing in this process.
pub(crate) fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The font is compiled in; a failure here would be a broken build, not bad input.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// PNG bytes of an RGB image.
pub fn encode(img: &Image) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = ::png::Encoder::new(&mut out, img.width as u32, img.height as u32);
        enc.set_color(::png::ColorType::Rgb);
        enc.set_depth(::png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(&img.pixels).map_err(|e| e.to_string())?;
    }
    Ok(out)
}
