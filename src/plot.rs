//! `met plot`: loss and accuracy curves of a training run (its `metrics.jsonl`) as PNG or SVG,
//! and the confusion-matrix picture of `met eval --confusion-png`. Drawn with `plotters`
//! (bitmap and SVG backends, text in the bundled DejaVu font).

use crate::error::{Error, Result};
use crate::output::png::{encode, register_fonts, Image};
use crate::train::EpochMetrics;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Arguments of `met plot`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlotArgs {
    /// A run folder (the `--out` of `met train`) or its metrics.jsonl.
    pub run: PathBuf,
    /// The picture: .png or .svg.
    #[arg(short, long, default_value = "curves.png")]
    pub output: PathBuf,
}

/// Run `met plot`.
pub fn run(args: &PlotArgs) -> Result<()> {
    picture_kind(&args.output)?;
    let file = if args.run.is_dir() {
        args.run.join(crate::train::METRICS_FILE)
    } else {
        args.run.clone()
    };
    let history = read_metrics(&file)?;
    let title = args
        .run
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    draw(
        &args.output,
        (1200, 500),
        &Curves {
            history: &history,
            title: &title,
        },
    )?;
    eprintln!(
        "met plot: {} epochs of {} -> {}",
        history.len(),
        file.display(),
        args.output.display()
    );
    Ok(())
}

/// Every line of a metrics.jsonl; an empty or malformed file is an error naming the line.
pub fn read_metrics(path: &Path) -> Result<Vec<EpochMetrics>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut out = Vec::new();
    for (i, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let m: EpochMetrics = serde_json::from_str(line)
            .map_err(|e| Error::input(path, format!("line {}: {e}", i + 1)))?;
        out.push(m);
    }
    if out.is_empty() {
        return Err(Error::input(path, "no epochs recorded yet"));
    }
    Ok(out)
}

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

/// Loss (left) and accuracy (right) against the epoch, training and validation.
pub struct Curves<'a> {
    pub history: &'a [EpochMetrics],
    pub title: &'a str,
}

impl Paint for Curves<'_> {
    fn paint<DB: DrawingBackend>(&self, area: &Area<DB>) -> DrawResult {
        curves(area, self.history, self.title)
    }
}

fn curves<DB: DrawingBackend>(area: &Area<DB>, h: &[EpochMetrics], title: &str) -> DrawResult {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    area.fill(&WHITE).map_err(e)?;
    let area = area
        .titled(&format!("met train: {title}"), ("sans-serif", 22))
        .map_err(e)?;
    let (left, right) = area.split_horizontally(area.dim_in_pixel().0 / 2);
    let epochs = h.iter().map(|m| m.epoch).max().unwrap_or(1).max(2) as f64;
    let loss: Vec<(f64, Option<f64>, Option<f64>)> = h
        .iter()
        .map(|m| (m.epoch as f64, Some(m.train_loss), m.val_loss))
        .collect();
    let acc: Vec<(f64, Option<f64>, Option<f64>)> = h
        .iter()
        .map(|m| {
            (
                m.epoch as f64,
                Some(100.0 * m.train_accuracy),
                m.val_accuracy.map(|v| 100.0 * v),
            )
        })
        .collect();
    let top = loss
        .iter()
        .flat_map(|&(_, a, b)| [a, b])
        .flatten()
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    panel(
        &left,
        "loss (area-weighted cross-entropy)",
        epochs,
        0.0..(top * 1.05).max(1e-3),
        &loss,
    )?;
    panel(
        &right,
        "area-weighted accuracy (%)",
        epochs,
        0.0..100.0,
        &acc,
    )
}

/// One chart: train (blue) and validation (orange) against the epoch.
fn panel<DB: DrawingBackend>(
    area: &Area<DB>,
    caption: &str,
    epochs: f64,
    y: std::ops::Range<f64>,
    points: &[(f64, Option<f64>, Option<f64>)],
) -> DrawResult {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 17))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(1.0..epochs, y)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("epoch")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    let blue = RGBColor(31, 119, 180);
    let orange = RGBColor(255, 127, 14);
    for (name, color, pick) in [("train", blue, 0usize), ("validation", orange, 1)] {
        let series: Vec<(f64, f64)> = points
            .iter()
            .filter_map(|&(x, a, b)| [a, b][pick].filter(|v| v.is_finite()).map(|v| (x, v)))
            .collect();
        if series.is_empty() {
            continue;
        }
        chart
            .draw_series(LineSeries::new(series.clone(), color.stroke_width(2)))
            .map_err(e)?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2)));
        chart
            .draw_series(series.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    Ok(())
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
