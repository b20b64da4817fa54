//! `met eval`: score a trained model on a split of a prepared data set with the metrics of
//! DESIGN.md section 6 (see [`crate::metrics`] for their exact definitions). JSON goes to
//! stdout, a readable table to stderr.

use crate::bundle::Bundle;
use crate::data::PreparedData;
use crate::device::DeviceArg;
use crate::error::{Error, Result};
use crate::metrics::{self, MeshPrediction, Metrics, Summary};
use crate::model::{Attention, MeT};
use crate::orient::{Candidate, Up, UpAxis, UpScore};
use crate::parallel::Workers;
use crate::smooth::Smoothing;
use crate::views::Views;
use candle_core::Device;
use std::path::{Path, PathBuf};

/// Arguments of `met eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// Prepared data folder (the output of `met prep`).
    #[arg(long)]
    pub data: PathBuf,
    /// A built-in model's name (`met models` lists them), a model directory, or a run folder
    /// (its `best/` model is used).
    #[arg(long)]
    pub model: String,
    /// Split of the manifest to score.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Attention implementation [default: the one the model was trained with].
    #[arg(long, value_enum)]
    pub attention: Option<Attention>,
    /// Where to compute.
    #[arg(long, value_enum, default_value_t)]
    pub device: DeviceArg,
    /// Meshes per forward pass.
    #[arg(long, default_value_t = 2)]
    pub batch_size: usize,
    /// Turn every mesh at random before scoring, seeded by --turn-seed: by an angle about its
    /// up axis (`--turn` alone; y, or the --up axis, or with --up auto the up axis of each
    /// orientation tried), the check that a model does not depend on the heading of a mesh;
    /// or to a random signed axis as up and then a heading (axes), the check of `--up axes`;
    /// or by a uniform random rotation and then a heading (any), the check of `--up auto`.
    #[arg(long, value_enum, num_args = 0..=1, default_missing_value = "up")]
    pub turn: Option<Turn>,
    /// The up axis of the meshes as prepared: y, z, axes (score each mesh as labelled with
    /// the most confident of the six signed axes as up) or auto (the same over the axes and the
    /// mesh's principal axes), as `met predict --up` does.
    /// [default: the built-in model's (auto for human), else y]
    #[arg(long, value_enum)]
    pub up: Option<UpAxis>,
    /// How --up auto rates each orientation. [default: the built-in model's (shares for
    /// human), else confidence]
    #[arg(long, value_enum)]
    pub up_score: Option<UpScore>,
    /// Seed of the --turn angles (mesh i of the split gets the i-th angle).
    #[arg(long, default_value_t = 0)]
    pub turn_seed: u64,
    #[command(flatten)]
    pub views: crate::views::ViewArgs,
    #[command(flatten)]
    pub smoothing: crate::smooth::SmoothArgs,
    /// Also draw the confusion matrix (rows: truth, columns: predicted) as a PNG (or .svg).
    #[arg(long, value_name = "FILE")]
    pub confusion_png: Option<PathBuf>,
    /// Forward passes run at once, each on one core (default: every core).
    #[arg(short, long)]
    pub jobs: Option<usize>,
}

/// `met eval --turn`: how each mesh is turned before scoring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Turn {
    /// A uniform angle about the up axis (y).
    Up,
    /// A uniform signed coordinate axis to up (y), then a uniform angle about y.
    Axes,
    /// A uniform rotation (any direction up, not only an axis), then a uniform angle about y:
    /// the check of `--up auto` on meshes stood on no axis.
    Any,
}

/// Scores of one mesh.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MeshReport {
    pub source: String,
    pub area_accuracy: Option<f64>,
    pub face_accuracy: Option<f64>,
    pub loss: Option<f64>,
    pub soft_edge_accuracy: Option<f64>,
    /// The way up `--up auto` or `axes` took: a signed axis ("+y", "-z", ...) or, for a
    /// principal axis, a unit vector of the mesh's frame ("[0.707, 0.707, 0.000]").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub up: Option<String>,
}

/// Everything `met eval` prints on stdout.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EvalReport {
    pub model: String,
    pub data: String,
    pub split: String,
    pub attention: Attention,
    pub classes: Vec<String>,
    /// Mean area-weighted cross-entropy over the labelled meshes.
    pub loss: Option<f64>,
    #[serde(flatten)]
    pub summary: Summary,
    pub meshes_per_second: f64,
    pub per_mesh: Vec<MeshReport>,
    /// Meshes whose `.seseg` file did not fit the bundle's edges, with the reason.
    pub soft_edge_skipped: Vec<String>,
}

/// Score `args.model` on `args.split` of `args.data`.
pub fn evaluate(args: &EvalArgs) -> Result<EvalReport> {
    if args.batch_size == 0 {
        return Err(Error::invalid("--batch-size must be at least 1"));
    }
    let usage = crate::builtin::default_usage(&args.model);
    let views = usage.views.with_flags(&args.views)?;
    let smooth = usage.smooth.with_flags(&args.smoothing)?;
    let device = args.device.device()?;
    let workers = Workers::new(args.jobs, &device)?;
    let loaded = crate::builtin::load_model(&args.model, &device)?;
    let members = &loaded.members;
    let info = &loaded.info;
    let data = PreparedData::open(&args.data)?;
    info.check_classes(&data.manifest.classes, &data.manifest_path())?;
    info.check_signature_basis(&data.manifest.settings, &data.manifest_path())?;
    let mut samples = data.load_split(&args.split)?;
    for s in &samples {
        info.check_fits(&s.bundle, &s.path)?;
    }
    // Heading angles of --turn, one per mesh; they turn each mesh about its up axis, so they
    // are applied after the mesh is stood up (for --up auto: after each candidate's turn).
    let mut headings = Vec::new();
    if let Some(turn) = args.turn {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.turn_seed);
        for s in &mut samples {
            match turn {
                Turn::Up => {}
                Turn::Axes => {
                    let up = Up::ALL[rng.random_range(0..Up::ALL.len())];
                    crate::augment::rotate(&mut s.bundle, &up.to_y_up());
                }
                Turn::Any => {
                    let r = crate::augment::random_rotation(&mut rng);
                    crate::augment::rotate(&mut s.bundle, &r);
                }
            }
            headings.push(rng.random_range(0.0..std::f64::consts::TAU));
        }
    }
    let up = args.up.unwrap_or(usage.up);
    if let Some(up) = up.fixed().filter(|u| *u != Up::PosY) {
        for s in &mut samples {
            crate::augment::rotate(&mut s.bundle, &up.to_y_up());
        }
    }
    if up.fixed().is_some() {
        for (s, &angle) in samples.iter_mut().zip(&headings) {
            crate::augment::turn_about_up(&mut s.bundle, angle);
        }
    }
    let attention = args.attention.unwrap_or(info.attention);
    let bundles: Vec<&Bundle> = samples.iter().map(|s| &s.bundle).collect();
    let t0 = std::time::Instant::now();
    let how = Scoring {
        micro: args.batch_size,
        attention,
        views,
        smooth,
    };
    let (scores, found) = if up.fixed().is_none() {
        let auto = AutoUp {
            up,
            headings: &headings,
            class_area: info.up_shares(args.up_score.unwrap_or(usage.up_score))?,
        };
        score_auto_up(members, &bundles, &auto, &how, &device, &workers)?
    } else {
        let s = score_with(members, &bundles, &how, &device, &workers)?;
        (s, Vec::new())
    };
    let secs = t0.elapsed().as_secs_f64();

    let mut all = scores.metrics;
    let mut per_mesh = Vec::with_capacity(samples.len());
    let mut skipped = Vec::new();
    for out in &scores.per_mesh {
        let s = &samples[out.index];
        let b = &s.bundle;
        let f = b.num_faces();
        let pred = MeshPrediction {
            labels: &b.labels[..f],
            predicted: &out.predicted[..f],
            area: &b.area[..f],
        };
        let mut one = Metrics::new(info.classes.len());
        one.add(&pred);
        let one = one.summary();
        let soft = data.seseg_path(&s.stem());
        let soft_acc = if soft.exists() {
            let rows = metrics::read_seseg(&soft)?;
            let faces = bundle_faces(b);
            match metrics::soft_edge_accuracy(&faces, &out.predicted[..f], &b.area[..f], &rows) {
                Ok(a) => {
                    all.add_soft_edge(a);
                    Some(a)
                }
                Err(why) => {
                    skipped.push(format!("{}: {why}", soft.display()));
                    None
                }
            }
        } else {
            None
        };
        per_mesh.push(MeshReport {
            source: b.meta.source.clone(),
            area_accuracy: (one.meshes > 0).then_some(one.area_accuracy),
            face_accuracy: (one.faces > 0).then_some(one.face_accuracy),
            loss: out.loss,
            soft_edge_accuracy: soft_acc,
            up: found.get(out.index).map(Candidate::name),
        });
    }
    Ok(EvalReport {
        model: loaded.origin.clone(),
        data: data.dir.display().to_string(),
        split: args.split.clone(),
        attention,
        classes: info.classes.clone(),
        loss: scores.loss,
        summary: all.summary(),
        meshes_per_second: samples.len() as f64 / secs.max(1e-9),
        per_mesh,
        soft_edge_skipped: skipped,
    })
}

/// faces: [F] vertex triples of a bundle (the simplified mesh, in file order when the mesh
/// needed no simplification, as MeshCNN meshes never do).
fn bundle_faces(b: &Bundle) -> Vec<[u32; 3]> {
    b.faces
        .chunks_exact(3)
        .map(|c| [c[0] as u32, c[1] as u32, c[2] as u32])
        .collect()
}

/// Run `met eval`.
pub fn run(args: &EvalArgs) -> Result<()> {
    if let Some(p) = &args.confusion_png {
        crate::output::chart::picture_kind(p)?; // refuse a bad name before the work
    }
    let report = evaluate(args)?;
    eprint!("{}", table(&report));
    if let Some(path) = &args.confusion_png {
        let c = report.classes.len() as u32;
        let size = ((190 + 92 * c).max(640), (110 + 92 * c).max(400));
        let data = Path::new(&report.data)
            .file_name()
            .map(|n| n.to_string_lossy());
        let title = format!(
            "{} on {} ({})",
            report.model,
            data.unwrap_or_default(),
            report.split
        );
        let picture = crate::output::chart::Confusion {
            classes: &report.classes,
            counts: &report.summary.confusion,
            title: &title,
        };
        crate::output::chart::draw(path, size, &picture)?;
    }
    let json = serde_json::to_string_pretty(&report).map_err(|e| Error::invalid(e.to_string()))?;
    crate::error::print(&format!("{json}\n"))
}

/// The readable summary printed on stderr.
pub fn table(r: &EvalReport) -> String {
    use std::fmt::Write;
    let s = &r.summary;
    let pct = |x: f64| format!("{:6.2}%", 100.0 * x);
    let mut t = String::new();
    let _ = writeln!(
        t,
        "met eval: {} on {} split `{}` ({} meshes, {} faces, {:?} attention)",
        r.model, r.data, r.split, s.meshes, s.faces, r.attention
    );
    let _ = writeln!(t, "  area-weighted face accuracy  {}", pct(s.area_accuracy));
    let _ = writeln!(t, "  face accuracy                {}", pct(s.face_accuracy));
    let _ = writeln!(t, "  mean IoU                     {}", pct(s.mean_iou));
    match s.soft_edge_accuracy {
        Some(a) => {
            let _ = writeln!(
                t,
                "  soft-edge accuracy (MeshCNN) {} over {} meshes",
                pct(a),
                s.soft_edge_meshes
            );
        }
        None => {
            let _ = writeln!(
                t,
                "  soft-edge accuracy (MeshCNN)       - (no .seseg files)"
            );
        }
    }
    for w in &r.soft_edge_skipped {
        let _ = writeln!(t, "  skipped soft labels: {w}");
    }
    let width = r.classes.iter().map(|c| c.len()).max().unwrap_or(5).max(5);
    let _ = writeln!(t, "  {:<width$}  IoU", "class");
    for (c, iou) in r.classes.iter().zip(&s.iou) {
        let _ = writeln!(t, "  {c:<width$}  {}", iou.map_or("     -".into(), pct));
    }
    let _ = writeln!(t, "  confusion (rows: truth, columns: predicted; faces)");
    let _ = write!(t, "  {:<width$}", "");
    for c in &r.classes {
        let _ = write!(t, " {c:>9.9}");
    }
    let _ = writeln!(t);
    for (c, row) in r.classes.iter().zip(&s.confusion) {
        let _ = write!(t, "  {c:<width$}");
        for v in row {
            let _ = write!(t, " {v:>9}");
        }
        let _ = writeln!(t);
    }
    t
}

/// One mesh's output of [`score`].
pub struct Scored {
    /// Index into the bundles given.
    pub index: usize,
    /// predicted: [N] argmax class per row (padding rows included)
    pub predicted: Vec<u32>,
    /// Area-weighted cross-entropy; `None` for a mesh without labels.
    pub loss: Option<f64>,
    /// [`crate::orient::confidence`] of the labelling.
    pub confidence: f64,
}

/// What [`score`] finds over a set of meshes.
pub struct Scores {
    /// One per bundle, in the order given.
    pub per_mesh: Vec<Scored>,
    /// Every mesh's faces (soft-edge accuracy not included).
    pub metrics: Metrics,
    /// Mean loss over the labelled meshes; `None` without any.
    pub loss: Option<f64>,
}

/// How [`score_with`] runs the model.
#[derive(Debug, Clone, Copy)]
pub struct Scoring {
    /// Meshes per forward pass.
    pub micro: usize,
    pub attention: Attention,
    /// The views of each mesh whose class probabilities are averaged.
    pub views: Views,
    /// Smoothing of the probabilities over each mesh ([`crate::smooth`]).
    pub smooth: Smoothing,
}

/// Run `model` in eval mode over `bundles`: `micro` meshes per forward pass, the passes spread
/// over `workers`. Used by the validation of `met train`.
pub fn score(
    model: &MeT,
    bundles: &[&Bundle],
    micro: usize,
    attention: Attention,
    device: &Device,
    workers: &Workers,
) -> Result<Scores> {
    let how = Scoring {
        micro,
        attention,
        views: Views::default(),
        smooth: Smoothing::default(),
    };
    score_with(std::slice::from_ref(model), bundles, &how, device, workers)
}

/// [`score`] with every setting of `met eval`, for one model or an ensemble's `members`.
pub fn score_with(
    members: &[MeT],
    bundles: &[&Bundle],
    how: &Scoring,
    device: &Device,
    workers: &Workers,
) -> Result<Scores> {
    let micro = how.micro.max(1);
    let chunks: Vec<&[&Bundle]> = bundles.chunks(micro).collect();
    let num_classes = num_classes(members)?;
    let mut scores = Scores {
        per_mesh: Vec::with_capacity(bundles.len()),
        metrics: Metrics::new(num_classes),
        loss: None,
    };
    let (mut loss_sum, mut loss_n) = (0.0, 0usize);
    workers.ordered(
        chunks.len(),
        |c| score_chunk(members, chunks[c], how, device),
        |c, rows| {
            for (j, row) in rows.into_iter().enumerate() {
                let (predicted, loss, confidence) = row;
                let index = c * micro + j;
                let b = bundles[index];
                let f = b.num_faces();
                scores.metrics.add(&MeshPrediction {
                    labels: &b.labels[..f],
                    predicted: &predicted[..f],
                    area: &b.area[..f],
                });
                if let Some(l) = loss {
                    loss_sum += l;
                    loss_n += 1;
                }
                scores.per_mesh.push(Scored {
                    index,
                    predicted,
                    loss,
                    confidence,
                });
            }
            Ok(())
        },
    )?;
    scores.loss = (loss_n > 0).then(|| loss_sum / loss_n as f64);
    Ok(scores)
}

/// The classes of the first of `members`, which an ensemble's members share.
fn num_classes(members: &[MeT]) -> Result<usize> {
    members
        .first()
        .map(|m| m.config().num_classes)
        .ok_or_else(|| Error::invalid("an ensemble without members"))
}

/// logits: [B, N, C] of `chunk` -> (the log of its class probabilities smoothed over each
/// mesh, the same with the cut's labels imposed); both are `logits` itself when nothing
/// smooths. The loss is read off the first: the cut swaps probabilities only so that the labels
/// read off them are its own.
fn smoothed_logits(
    logits: candle_core::Tensor,
    chunk: &[&Bundle],
    how: &Smoothing,
) -> Result<(candle_core::Tensor, candle_core::Tensor)> {
    if !crate::smooth::is_active(how) {
        return Ok((logits.clone(), logits));
    }
    let mut probs = candle_nn::ops::softmax_last_dim(&logits)?.to_vec3::<f32>()?;
    crate::smooth::diffuse_each(&mut probs, chunk, how);
    let smoothed = log_of(&probs, &logits)?;
    if how.cut.is_none() {
        return Ok((smoothed.clone(), smoothed));
    }
    crate::smooth::cut_each(&mut probs, chunk, how);
    Ok((smoothed, log_of(&probs, &logits)?))
}

/// probs [B][N][C] as a tensor of their logs, of `like`'s shape and device.
fn log_of(probs: &[Vec<Vec<f32>>], like: &candle_core::Tensor) -> Result<candle_core::Tensor> {
    let flat: Vec<f32> = probs.iter().flatten().flatten().copied().collect();
    let t = candle_core::Tensor::from_vec(flat, like.shape(), like.device())?;
    // A probability that underflowed to 0 would give an infinite loss.
    Ok(t.maximum(1e-30f64)?.log()?)
}

/// One mesh of a chunk: (predicted rows, loss of a labelled mesh, confidence).
type ChunkRow = (Vec<u32>, Option<f64>, f64);

/// Every mesh of one chunk.
fn score_chunk(
    members: &[MeT],
    chunk: &[&Bundle],
    how: &Scoring,
    device: &Device,
) -> Result<Vec<ChunkRow>> {
    let logits = crate::views::mean_logits(members, chunk, how.attention, how.views, device)?;
    let (smoothed, logits) = smoothed_logits(logits, chunk, &how.smooth)?;
    let targets = crate::data::targets(chunk, device)?;
    let losses = crate::data::weighted_cross_entropy(&smoothed, &targets)?.to_vec1::<f32>()?;
    let rows = crate::data::argmax_rows(&logits)?;
    // best: [B, N] largest class probability of each row
    let best = candle_nn::ops::softmax_last_dim(&logits)?
        .max(candle_core::D::Minus1)?
        .to_vec2::<f32>()?;
    Ok(rows
        .into_iter()
        .zip(chunk)
        .zip(losses)
        .zip(best)
        .map(|(((row, b), l), p)| {
            let f = b.num_faces();
            let conf = crate::orient::area_mean(&p[..f], &b.area[..f]);
            (row, b.has_labels().then_some(l as f64), conf)
        })
        .collect())
}

/// What `--up auto` needs besides the model and meshes.
pub struct AutoUp<'a> {
    /// Auto or axes: which ways up are tried ([`UpAxis::candidates`]).
    pub up: UpAxis,
    /// Empty, or one angle per mesh: each candidate is turned by it about its up axis after.
    pub headings: &'a [f64],
    /// The model's [`crate::checkpoint::ModelInfo::class_area`] ([`crate::orient::up_score`]).
    pub class_area: Option<&'a [f64]>,
}

/// [`score`] with `--up auto` or `--up axes`: every mesh scored with each of its candidate
/// ways up ([`UpAxis::candidates`]) turned to +y, keeping per mesh the best by
/// [`crate::orient::up_score`]; returns the scores and the way up kept per mesh.
pub fn score_auto_up(
    members: &[MeT],
    bundles: &[&Bundle],
    auto: &AutoUp,
    how: &Scoring,
    device: &Device,
    workers: &Workers,
) -> Result<(Scores, Vec<Candidate>)> {
    // Round k scores the k-th candidate of every mesh that has one (the six axes come first
    // for all), so that only one turned copy of each mesh is held at a time.
    let tried: Vec<Vec<Candidate>> = bundles.iter().map(|b| auto.up.candidates(b)).collect();
    let mut results: Vec<Vec<Scored>> = tried.iter().map(|c| Vec::with_capacity(c.len())).collect();
    let rounds = tried.iter().map(Vec::len).max().unwrap_or(0);
    for k in 0..rounds {
        let meshes: Vec<usize> = (0..bundles.len()).filter(|&i| k < tried[i].len()).collect();
        let turned: Vec<Bundle> = meshes
            .iter()
            .map(|&i| {
                let mut t = crate::augment::turned(bundles[i], &tried[i][k].to_y_up);
                if let Some(&angle) = auto.headings.get(i) {
                    crate::augment::turn_about_up(&mut t, angle);
                }
                t
            })
            .collect();
        let refs: Vec<&Bundle> = turned.iter().collect();
        let round = score_with(members, &refs, how, device, workers)?.per_mesh;
        for out in round {
            results[meshes[out.index]].push(out);
        }
    }
    let mut scores = Scores {
        per_mesh: Vec::with_capacity(bundles.len()),
        metrics: Metrics::new(num_classes(members)?),
        loss: None,
    };
    let (mut loss_sum, mut loss_n, mut found) = (0.0, 0usize, Vec::new());
    for (i, b) in bundles.iter().enumerate() {
        let f = b.num_faces();
        let rated: Vec<f64> = results[i]
            .iter()
            .map(|t| {
                let p = &t.predicted[..f];
                crate::orient::up_score(t.confidence, p, &b.area[..f], auto.class_area)
            })
            .collect();
        let k = crate::orient::most_confident(&rated);
        let mut out = results[i].swap_remove(k);
        out.index = i;
        scores.metrics.add(&MeshPrediction {
            labels: &b.labels[..f],
            predicted: &out.predicted[..f],
            area: &b.area[..f],
        });
        if let Some(l) = out.loss {
            loss_sum += l;
            loss_n += 1;
        }
        found.push(tried[i][k]);
        scores.per_mesh.push(out);
    }
    scores.loss = (loss_n > 0).then(|| loss_sum / loss_n as f64);
    Ok((scores, found))
}
