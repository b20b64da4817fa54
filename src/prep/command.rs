//! The `met prep` command: a whole data set (or several side by side), in parallel, with a
//! manifest per set.

use super::manifest::{Failure, Manifest, MANIFEST_FILE, MANIFEST_FORMAT, MANIFEST_VERSION};
use super::{prepare_item, PrepSettings};
use crate::dataset::{Contents, Dataset, Item};
use crate::error::{Error, Result};
use crate::features::standardise::Standardise;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

/// Arguments of `met prep`.
#[derive(Debug, Clone, clap::Args)]
pub struct PrepArgs {
    /// Data set folder (MeshCNN, COSEG or generic layout; detected automatically), or a folder
    /// of several MeshCNN/COSEG sets side by side (each goes to <OUT>/<set>/).
    pub dir: PathBuf,
    /// Output folder: <OUT>/<split>/<stem>.safetensors and <OUT>/manifest.json.
    #[arg(short, long, default_value = "prepared")]
    pub out: PathBuf,
    /// Simplify meshes with more vertices than this.
    #[arg(long, default_value_t = PrepSettings::default().max_vertices)]
    pub max_vertices: usize,
    /// Simplify meshes with more faces than this; also the padded size N of every bundle.
    #[arg(long, default_value_t = PrepSettings::default().max_faces)]
    pub max_faces: usize,
    /// E, the number of Laplacian eigenvectors per face.
    #[arg(long, default_value_t = PrepSettings::default().eigenvectors)]
    pub eigenvectors: usize,
    /// H: also give every face its heat kernel signature at H time scales (columns after the
    /// eigenvectors; 0: none, DESIGN.md's rows). Unchanged when a body bends (other poses),
    /// unlike coordinates; needs --eigenvectors >= 1, whose eigenpairs it sums over.
    #[arg(long, default_value_t = PrepSettings::default().hks, value_name = "H")]
    pub hks: usize,
    /// K: the signature sums over the K smallest eigenpairs instead of the E eigenvectors'
    /// (0: E). More pairs give it finer detail (a hand, a knee) without adding columns.
    #[arg(long, default_value_t = PrepSettings::default().hks_basis, value_name = "K")]
    pub hks_basis: usize,
    /// Also give every face its shape diameter (how thick the solid is under it, from 30 rays
    /// cast inward; one column after the signature's): tells limbs from a torso, a handle
    /// from a body.
    #[arg(long)]
    pub sdf: bool,
    /// How coordinates are centred and scaled: bbox (bounding-box midpoint, half the largest
    /// extent; DESIGN.md) or area (area-weighted centroid, the radius of the sphere of equal
    /// area: a body that sits or spreads its arms keeps its scale).
    #[arg(long, value_enum, default_value_t = Standardise::default(), value_name = "HOW")]
    pub standardise: Standardise,
    /// Lambda: a mesh with V vertices gets round(V / lambda) Ward clusters.
    #[arg(long, default_value_t = PrepSettings::default().lambda)]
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
            hks: self.hks,
            hks_basis: self.hks_basis,
            sdf: usize::from(self.sdf),
            standardise: self.standardise,
        }
    }
}

/// What happened to one item.
enum Outcome {
    Written,
    UpToDate,
    Failed(String),
}

/// Run `met prep`: one data set into `--out`, or each of several side by side into
/// `<out>/<set>/` with its own manifest, and `<out>/sets.json` naming each set's layout.
pub fn run(args: &PrepArgs) -> Result<()> {
    let settings = args.settings();
    settings.check()?;
    if let Some(j) = args.jobs.filter(|&j| j > crate::limits::MAX_JOBS) {
        return Err(Error::invalid(format!(
            "--jobs {j} is over the limit of {}",
            crate::limits::MAX_JOBS
        )));
    }
    match Contents::open(&args.dir)? {
        Contents::One(ds) => prepare_set(args, &ds, &args.out).and_then(|r| r.check()),
        Contents::Several(sets) => run_sets(args, &sets),
    }
}

/// What one prepared set came to.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetReport {
    /// The set's folder name (empty for a single set).
    pub name: String,
    pub layout: String,
    pub meshes: usize,
    pub prepared: usize,
    pub up_to_date: usize,
    pub failed: usize,
    pub manifest: PathBuf,
    /// Why the whole set could not be prepared (its meshes are then not counted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl SetReport {
    fn check(&self) -> Result<()> {
        if self.failed > 0 {
            return Err(Error::invalid(format!(
                "{} of {} meshes failed (listed in {})",
                self.failed,
                self.meshes,
                self.manifest.display()
            )));
        }
        Ok(())
    }
}

/// `<out>/sets.json`: the sets of a folder of several.
pub const SETS_FILE: &str = "sets.json";

fn run_sets(args: &PrepArgs, sets: &[(String, PathBuf)]) -> Result<()> {
    let start = Instant::now();
    let names: Vec<&str> = sets.iter().map(|(n, _)| n.as_str()).collect();
    crate::error::print_line(&format!(
        "met prep: {} holds {} data sets: {}",
        args.dir.display(),
        sets.len(),
        names.join(", ")
    ))?;
    let mut reports = Vec::with_capacity(sets.len());
    for (name, dir) in sets {
        let out = args.out.join(name);
        let report = Dataset::open(dir)
            .and_then(|ds| prepare_set(args, &ds, &out))
            .unwrap_or_else(|e| {
                eprintln!("met: {e}");
                SetReport {
                    name: String::new(),
                    layout: "-".into(),
                    meshes: 0,
                    prepared: 0,
                    up_to_date: 0,
                    failed: 0,
                    manifest: out.join(MANIFEST_FILE),
                    error: Some(e.to_string()),
                }
            });
        reports.push(SetReport {
            name: name.clone(),
            ..report
        });
    }
    let sets_path = args.out.join(SETS_FILE);
    crate::atomic::write_json(&sets_path, &reports)?;
    let sum = |f: fn(&SetReport) -> usize| reports.iter().map(f).sum::<usize>();
    let broken = reports.iter().filter(|r| r.error.is_some()).count();
    let layouts: Vec<String> = reports
        .iter()
        .map(|r| format!("{} ({})", r.name, r.layout))
        .collect();
    crate::error::print_line(&format!(
        "met prep: {} sets [{}]: {} meshes, {} prepared, {} up to date, {} failed, {} sets \
         unreadable, {:.1} s -> {}",
        reports.len(),
        layouts.join(", "),
        sum(|r| r.meshes),
        sum(|r| r.prepared),
        sum(|r| r.up_to_date),
        sum(|r| r.failed),
        broken,
        start.elapsed().as_secs_f64(),
        sets_path.display()
    ))?;
    if broken > 0 || sum(|r| r.failed) > 0 {
        return Err(Error::invalid(format!(
            "{} failed meshes and {broken} unreadable sets (listed in {})",
            sum(|r| r.failed),
            sets_path.display()
        )));
    }
    Ok(())
}

/// Prepare one data set into `out` (bundles and manifest.json); failed meshes are listed in
/// the manifest and counted in the report, not returned as an error.
fn prepare_set(args: &PrepArgs, ds: &Dataset, out: &Path) -> Result<SetReport> {
    let settings = args.settings();
    let start = Instant::now();
    if ds.items.is_empty() {
        return Err(Error::input(&ds.root, "data set holds no meshes"));
    }
    let root = std::fs::canonicalize(&ds.root).map_err(|e| Error::io(&ds.root, e))?;
    let manifest_path = out.join(MANIFEST_FILE);
    // Bundles from an earlier run count as up to date only if made with the same settings
    // and the same class list.
    let reuse = !args.force
        && Manifest::load(&manifest_path).is_ok_and(|m| {
            m.settings == settings && m.classes == ds.classes && m.layout == ds.layout.name()
        });
    // The manifest vouches for the bundles beside it. Before any bundle is rewritten with
    // other settings it goes, so that a run killed half-way leaves no manifest to trust a mix
    // of old and new bundles by (the rerun then prepares everything again).
    if !reuse && manifest_path.exists() {
        std::fs::remove_file(&manifest_path).map_err(|e| Error::io(&manifest_path, e))?;
    }
    // Temporary files of a run that was killed (this command owns `out` while it runs).
    crate::atomic::remove_stale_temps(out)?;
    let splits: std::collections::BTreeSet<&str> =
        ds.items.iter().map(|i| i.split.as_str()).collect();
    for split in splits {
        crate::atomic::remove_stale_temps(&out.join(split))?;
    }
    let outcomes = prepare_items(args, ds, out, reuse)?;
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
                let list = splits.entry(item.split.clone()).or_default();
                list.push(bundle_rel(item));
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
    crate::error::print_line(&format!(
        "met prep: {} layout, {} meshes ({}): {written} prepared, {kept} up to date, {} failed, \
         {:.1} s -> {}",
        ds.layout.name(),
        ds.items.len(),
        per_split.join(", "),
        manifest.failed.len(),
        start.elapsed().as_secs_f64(),
        manifest_path.display()
    ))?;
    Ok(SetReport {
        name: String::new(),
        layout: ds.layout.name().into(),
        meshes: ds.items.len(),
        prepared: written,
        up_to_date: kept,
        failed: manifest.failed.len(),
        manifest: manifest_path,
        error: None,
    })
}

/// `<split>/<stem>.safetensors`, relative to the output folder.
fn bundle_rel(item: &Item) -> String {
    format!("{}/{}.safetensors", item.split, item.stem)
}

/// Prepare (or keep, when `reuse` and up to date) every item of `ds` in parallel.
fn prepare_items(args: &PrepArgs, ds: &Dataset, out: &Path, reuse: bool) -> Result<Vec<Outcome>> {
    let settings = args.settings();
    let mut first_of: BTreeMap<String, &Item> = BTreeMap::new();
    for item in &ds.items {
        first_of.entry(bundle_rel(item)).or_insert(item);
    }
    let pb = progress(ds.items.len());
    let one = |item: &Item| {
        let rel = bundle_rel(item);
        let o = if !std::ptr::eq(first_of[&rel], item) {
            Outcome::Failed(format!(
                "{}: same bundle name {rel} as {}",
                item.mesh.display(),
                first_of[&rel].source
            ))
        } else {
            let path = out.join(&rel);
            if reuse && up_to_date(&path, item) {
                Outcome::UpToDate
            } else {
                match prepare_item(ds, item, &settings).and_then(|p| p.bundle.save(&path)) {
                    Ok(()) => Outcome::Written,
                    Err(e) => Outcome::Failed(e.to_string()),
                }
            }
        };
        if let Outcome::Failed(msg) = &o {
            pb.suspend(|| eprintln!("met: {msg}"));
        }
        pb.inc(1);
        o
    };
    let outcomes = with_jobs(args.jobs, || -> Vec<Outcome> {
        ds.items.par_iter().map(one).collect()
    })?;
    pb.finish_and_clear();
    Ok(outcomes)
}

/// `work` on `jobs` rayon threads (None: the global pool, every core); also used by
/// `met predict DIR`.
pub(crate) fn with_jobs<T: Send>(
    jobs: Option<usize>,
    work: impl FnOnce() -> T + Send,
) -> Result<T> {
    match jobs {
        Some(j) => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(j.max(1))
            .build()
            .map_err(|e| Error::invalid(format!("thread pool: {e}")))?
            .install(work)),
        None => Ok(work()),
    }
}

/// A progress bar on a terminal, nothing otherwise (also used by `met predict DIR`).
pub(crate) fn progress(n: usize) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(n as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} meshes  {elapsed_precise} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    pb
}

/// The bundle exists and is newer than the mesh and its label file.
fn up_to_date(bundle: &Path, item: &Item) -> bool {
    let mtime = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let Some(b) = mtime(bundle) else { return false };
    let newer = |p: &Path| mtime(p).is_some_and(|t: SystemTime| t <= b);
    newer(&item.mesh) && item.labels.as_deref().is_none_or(newer)
}
