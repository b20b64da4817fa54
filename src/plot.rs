//! `met plot`: loss and accuracy curves of a training run (its `metrics.jsonl`) as PNG or SVG,
//! drawn with the chart kit of [`crate::output::chart`].

use crate::error::{Error, Result};
use crate::output::chart::{draw, picture_kind, Area, DrawResult, Paint};
use crate::train::EpochMetrics;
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
    let out = crate::train::parse_history(path)?;
    if out.is_empty() {
        return Err(Error::input(path, "no epochs recorded yet"));
    }
    Ok(out)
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
