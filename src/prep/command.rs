//! The `met prep` command: a whole data set, in parallel, with a manifest.

use super::manifest::{Failure, Manifest, MANIFEST_FILE, MANIFEST_FORMAT, MANIFEST_VERSION};
use super::{prepare_item, PrepSettings};
use crate::dataset::{Dataset, Item};
use crate::error::{Error, Result};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

/// Arguments of `met prep`.
#[derive(Debug, Clone, clap::Args)]
pub struct PrepArgs {
    /// Data set folder (MeshCNN, COSEG or generic layout; detected automatically).
    pub dir: PathBuf,
    /// Output folder: <OUT>/<split>/<stem>.safetensors and <OUT>/manifest.json.
    #[arg(short, long, default_value = "prepared")]
    pub out: PathBuf,
    /// Simplify meshes with more vertices than this.
    #[arg(long, default_value_t = 1200)]
    pub max_vertices: usize,
    /// Simplify meshes with more faces than this; also the padded size N of every bundle.
    #[arg(long, default_value_t = 2412)]
    pub max_faces: usize,
    /// E, the number of Laplacian eigenvectors per face.
    #[arg(long, default_value_t = 16)]
    pub eigenvectors: usize,
    /// Lambda: a mesh with V vertices gets round(V / lambda) Ward clusters.
    #[arg(long, default_value_t = 8.0)]
    pub lambda: f64,
    /// Worker threads (default: every core).
    #[arg(short, long)]
    pub jobs: Option<usize>,
    /// Prepare every mesh again, even when its bundle is up to date.
    #[arg(long)]
    pub force: bool,
}

impl PrepArgs {
    pub fn settings(&self) -> PrepSettings {
        PrepSettings {
            max_vertices: self.max_vertices,
            max_faces: self.max_faces,
            pad_to: self.max_faces,
            eigenvectors: self.eigenvectors,
            lambda: self.lambda,
        }
    }
}

/// What happened to one item.
enum Outcome {
    Written,
    UpToDate,
    Failed(String),
}

/// Run `met prep`.
pub fn run(args: &PrepArgs) -> Result<()> {
    let settings = args.settings();
    settings.check()?;
    let start = Instant::now();
    let ds = Dataset::open(&args.dir)?;
    if ds.items.is_empty() {
        return Err(Error::input(&args.dir, "data set holds no meshes"));
    }
    let root = std::fs::canonicalize(&ds.root).map_err(|e| Error::io(&ds.root, e))?;
    let manifest_path = args.out.join(MANIFEST_FILE);
    // Bundles from an earlier run count as up to date only if made with the same settings
    // and the same class list.
    let previous = Manifest::load(&manifest_path).ok();
    let reuse = !args.force
        && previous.as_ref().is_some_and(|m| {
            m.settings == settings && m.classes == ds.classes && m.layout == ds.layout.name()
        });

    let bundle_rel = |item: &Item| format!("{}/{}.safetensors", item.split, item.stem);
    let mut first_of: BTreeMap<String, &Item> = BTreeMap::new();
    for item in &ds.items {
        first_of.entry(bundle_rel(item)).or_insert(item);
    }

    let pb = if std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new(ds.items.len() as u64);
        pb.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} meshes  {elapsed_precise} (eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        pb
    } else {
        indicatif::ProgressBar::hidden()
    };

    let work = || -> Vec<Outcome> {
        ds.items
            .par_iter()
            .map(|item| {
                let rel = bundle_rel(item);
                let out = if !std::ptr::eq(first_of[&rel], item) {
                    Outcome::Failed(format!(
                        "{}: same bundle name {rel} as {}",
                        item.mesh.display(),
                        first_of[&rel].source
                    ))
                } else {
                    let path = args.out.join(&rel);
                    if reuse && up_to_date(&path, item) {
                        Outcome::UpToDate
                    } else {
                        match prepare_item(&ds, item, &settings).and_then(|p| p.bundle.save(&path))
                        {
                            Ok(()) => Outcome::Written,
                            Err(e) => Outcome::Failed(e.to_string()),
                        }
                    }
                };
                if let Outcome::Failed(msg) = &out {
                    pb.suspend(|| eprintln!("met: {msg}"));
                }
                pb.inc(1);
                out
            })
            .collect()
    };
    let outcomes = match args.jobs {
        Some(j) => rayon::ThreadPoolBuilder::new()
            .num_threads(j.max(1))
            .build()
            .map_err(|e| Error::invalid(format!("thread pool: {e}")))?
            .install(work),
        None => work(),
    };
    pb.finish_and_clear();

    let mut splits: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut failed = Vec::new();
    let (mut written, mut kept) = (0, 0);
    for (item, o) in ds.items.iter().zip(outcomes) {
        match o {
            Outcome::Failed(reason) => failed.push(Failure {
                source: item.source.clone(),
                reason,
            }),
            ok => {
                if matches!(ok, Outcome::Written) {
                    written += 1;
                } else {
                    kept += 1;
                }
                splits
                    .entry(item.split.clone())
                    .or_default()
                    .push(bundle_rel(item));
            }
        }
    }
    for v in splits.values_mut() {
        v.sort();
    }
    let manifest = Manifest {
        format: MANIFEST_FORMAT.into(),
        version: MANIFEST_VERSION,
        layout: ds.layout.name().into(),
        root: root.to_string_lossy().into_owned(),
        classes: ds.classes.clone(),
        settings,
        splits,
        failed,
    };
    crate::atomic::write_json(&manifest_path, &manifest)?;
    let per_split: Vec<String> = manifest
        .splits
        .iter()
        .map(|(s, v)| format!("{s} {}", v.len()))
        .collect();
    println!(
        "met prep: {} layout, {} meshes ({}): {written} prepared, {kept} up to date, {} failed, \
         {:.1} s -> {}",
        ds.layout.name(),
        ds.items.len(),
        per_split.join(", "),
        manifest.failed.len(),
        start.elapsed().as_secs_f64(),
        manifest_path.display()
    );
    if !manifest.failed.is_empty() {
        return Err(Error::invalid(format!(
            "{} of {} meshes failed (listed in {})",
            manifest.failed.len(),
            ds.items.len(),
            manifest_path.display()
        )));
    }
    Ok(())
}

/// The bundle exists and is newer than the mesh and its label file.
fn up_to_date(bundle: &Path, item: &Item) -> bool {
    let mtime = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let Some(b) = mtime(bundle) else { return false };
    let newer = |p: &Path| mtime(p).is_some_and(|t: SystemTime| t <= b);
    newer(&item.mesh) && item.labels.as_deref().is_none_or(newer)
}
