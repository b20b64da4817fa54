//! `met train`: fit MeT on a prepared data set (DESIGN.md section 6).
//!
//! A run folder holds `last/` (model, optimiser moments, `state.json`; rewritten every epoch),
//! `best/` (the model with the best validation accuracy so far) and `metrics.jsonl` (one line
//! per epoch). Both checkpoints are replaced as whole directories ([`checkpoint::write_dir`]),
//! so a killed run keeps the previous complete one, and `--resume` continues from `last/`.

pub mod optim;
mod state;

pub use state::{EpochMetrics, TrainState};

use crate::augment::{augment, AugmentSettings, Rotation};
use crate::bundle::Bundle;
use crate::checkpoint::{self, DeviceArg, ModelInfo};
use crate::data::{self, PreparedData, Sample};
use crate::error::{Error, Result};
use crate::metrics::{MeshPrediction, Metrics};
use crate::model::{Attention, Batch, Config, MeT, Preset};
use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use optim::{AdamW, AdamWParams, GradAccumulator, Schedule};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use state::{read_history, read_json, write_history};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub const STATE_FILE: &str = "state.json";
pub const OPTIMIZER_FILE: &str = "optimizer.safetensors";
pub const METRICS_FILE: &str = "metrics.jsonl";

/// Arguments of `met train`.
#[derive(Debug, Clone, clap::Args)]
pub struct TrainArgs {
    /// Prepared data folder (the output of `met prep`).
    #[arg(long)]
    pub data: PathBuf,
    /// Run folder; `best/`, `last/` and `metrics.jsonl` are written here.
    #[arg(long)]
    pub out: PathBuf,
    /// Model size preset [default: small].
    #[arg(long, value_enum)]
    pub preset: Option<Preset>,
    /// JSON object of model config fields (d_t, d_p, layers, heads, dropout, max_clusters, ...);
    /// fields left out come from --preset, in_dim and num_classes from the data.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Total number of epochs (with --resume: up to this many in all).
    #[arg(long, default_value_t = 100)]
    pub epochs: usize,
    /// Meshes per optimiser step [default: 12; with --resume: the run's].
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// Meshes per forward pass; gradients accumulate over the micro-batches of a batch
    /// [default: min(2, --batch-size); with --resume: the run's].
    #[arg(long)]
    pub micro_batch: Option<usize>,
    /// AdamW (base) learning rate [default: 5e-5; with --resume: the run's].
    #[arg(long)]
    pub lr: Option<f64>,
    /// AdamW decoupled weight decay [default: 0.01; with --resume: the run's].
    #[arg(long)]
    pub weight_decay: Option<f64>,
    /// Seed of the weight init, the validation split, the shuffling, the augmentation and
    /// dropout [default: 0; with --resume: the run's].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Where to compute.
    #[arg(long, value_enum, default_value_t)]
    pub device: DeviceArg,
    /// Continue the run in --out from its `last/` checkpoint (model and optimiser state).
    #[arg(long)]
    pub resume: bool,
    /// Attention implementation for training [default: compact; with --resume: the run's].
    #[arg(long, value_enum)]
    pub attention: Option<Attention>,
    /// Split of the manifest to train on (6% of it is held out for validation).
    #[arg(long, default_value = "train")]
    pub split: String,
    /// Train on the meshes as prepared (no rotation, scaling, translation, sign flips).
    #[arg(long)]
    pub no_augment: bool,
    /// Random rotation of each training mesh: none, about the up axis (y), a random signed
    /// coordinate axis as up plus a heading (axes), or uniform SO(3).
    #[arg(long, value_enum, default_value_t)]
    pub rotate: Rotation,
    /// No random isotropic scaling (default: uniform in [0.8, 1.2]).
    #[arg(long)]
    pub no_scale: bool,
    /// No random translation (default: each coordinate uniform in [-0.1, 0.1]).
    #[arg(long)]
    pub no_translate: bool,
    /// Keep the sign of every eigenvector column (default: each flipped with probability 1/2).
    #[arg(long)]
    pub no_eigen_flip: bool,
    /// Learning-rate schedule: constant, or linear warmup (5% of the steps) then cosine decay
    /// to 0 at the last step of --epochs.
    #[arg(long, value_enum, default_value_t)]
    pub schedule: Schedule,
    /// Stop after this epoch, as if the run had been interrupted there (the schedule still
    /// runs to --epochs; continue with --resume).
    #[arg(long)]
    pub stop_at: Option<usize>,
}

impl TrainArgs {
    /// The augmentation these flags ask for; None when nothing would change a mesh.
    pub fn augment_settings(&self) -> Option<AugmentSettings> {
        if self.no_augment {
            return None;
        }
        let d = AugmentSettings::default();
        let s = AugmentSettings {
            rotate: self.rotate,
            min_scale: if self.no_scale { 1.0 } else { d.min_scale },
            max_scale: if self.no_scale { 1.0 } else { d.max_scale },
            translate: if self.no_translate { 0.0 } else { d.translate },
            flip_eigenvectors: !self.no_eigen_flip,
        };
        (!s.is_identity()).then_some(s)
    }
}

const DEFAULT_MICRO_BATCH: usize = 2;
const DEFAULT_BATCH_SIZE: usize = 12;

/// Batch sizes and optimiser settings: the flags, else (with --resume) the run's, else the
/// defaults. Returns (batch size, micro-batch, AdamW parameters).
fn batching_and_optimiser(
    args: &TrainArgs,
    resumed: Option<&TrainState>,
) -> Result<(usize, usize, AdamWParams)> {
    let batch = args
        .batch_size
        .or(resumed.map(|s| s.batch_size))
        .unwrap_or(DEFAULT_BATCH_SIZE);
    if batch == 0 {
        return Err(Error::invalid("--batch-size must be at least 1"));
    }
    let micro = args
        .micro_batch
        .or(resumed.map(|s| s.micro_batch))
        .unwrap_or(DEFAULT_MICRO_BATCH.min(batch));
    if micro == 0 {
        return Err(Error::invalid("--micro-batch must be at least 1"));
    }
    if micro > batch {
        return Err(Error::invalid(format!(
            "--micro-batch {micro} is larger than --batch-size {batch}"
        )));
    }
    let base = resumed.map_or_else(AdamWParams::default, |s| s.optimizer);
    let params = AdamWParams {
        lr: args.lr.unwrap_or(base.lr),
        weight_decay: args.weight_decay.unwrap_or(base.weight_decay),
        ..base
    };
    Ok((batch, micro, params))
}

/// Run `met train`.
pub fn run(args: &TrainArgs) -> Result<()> {
    if args.epochs == 0 {
        return Err(Error::invalid("--epochs must be at least 1"));
    }
    if let Some(lr) = args.lr.filter(|lr| !(lr.is_finite() && *lr > 0.0)) {
        return Err(Error::invalid(format!(
            "--lr must be a positive number, got {lr}"
        )));
    }
    if let Some(wd) = args
        .weight_decay
        .filter(|wd| !(wd.is_finite() && *wd >= 0.0))
    {
        return Err(Error::invalid(format!(
            "--weight-decay must be a non-negative number, got {wd}"
        )));
    }
    if args.resume && (args.preset.is_some() || args.config.is_some()) {
        return Err(Error::invalid(
            "--resume continues with the run's own model config; drop --preset/--config",
        ));
    }
    let device = args.device.device()?;
    let data = PreparedData::open(&args.data)?;
    let samples = data.load_split(&args.split)?;
    if !samples.iter().any(|s| has_labels(&s.bundle)) {
        return Err(Error::input(
            data.manifest_path(),
            format!("split `{}` has no labelled faces to train on", args.split),
        ));
    }
    let last_dir = args.out.join("last");
    let best_dir = args.out.join("best");
    checkpoint::recover(&last_dir)?;
    checkpoint::recover(&best_dir)?;

    // Model config and the state to continue from.
    let resumed: Option<TrainState> = if args.resume {
        if !last_dir.join(checkpoint::CONFIG_FILE).exists() {
            return Err(Error::input(&last_dir, "no checkpoint to resume from"));
        }
        Some(read_json(&last_dir.join(STATE_FILE))?)
    } else {
        if last_dir.exists() || best_dir.exists() {
            return Err(Error::input(
                &args.out,
                "already holds a training run; pass --resume to continue it or choose another --out",
            ));
        }
        None
    };
    let (batch_size, micro, params) = batching_and_optimiser(args, resumed.as_ref())?;
    let info = match &resumed {
        Some(_) => {
            let mut info = checkpoint::read_info(&last_dir)?;
            if let Some(a) = args.attention {
                info.attention = a;
            }
            info
        }
        None => {
            let first = &samples[0].bundle;
            let cfg = model_config(args, first.feature_dim(), data.manifest.classes.len())?;
            ModelInfo::new(
                cfg,
                data.manifest.settings,
                data.manifest.classes.clone(),
                args.attention.unwrap_or_default(),
            )
        }
    };
    info.check_classes(&data.manifest.classes, &data.manifest_path())?;
    for s in &samples {
        info.check_fits(&s.bundle, &s.path)?;
    }

    let varmap = VarMap::new();
    let model = MeT::new(
        &info.model,
        VarBuilder::from_varmap(&varmap, DType::F32, &device),
    )?;
    let mut opt = AdamW::new(&varmap, params)?;
    let seed = match &resumed {
        Some(st) => {
            let w = last_dir.join(checkpoint::WEIGHTS_FILE);
            checkpoint::assign_varmap(&varmap, &checkpoint::read_tensors(&w, &device)?, &w)?;
            let o = last_dir.join(OPTIMIZER_FILE);
            opt.load_state(&checkpoint::read_tensors(&o, &device)?, st.step, &o)?;
            st.seed
        }
        None => {
            let seed = args.seed.unwrap_or(0);
            crate::model::seeded_init(&varmap, seed)?;
            seed
        }
    };

    // Validation hold-out: 6% of the training split, by seed.
    let val_idx = data::validation_indices(samples.len(), seed);
    let validation: Vec<String> = val_idx
        .iter()
        .map(|&i| samples[i].bundle.meta.source.clone())
        .collect();
    if let Some(st) = &resumed {
        if st.validation != validation {
            return Err(Error::input(
                data.manifest_path(),
                "the training split changed since this run started (validation meshes differ)",
            ));
        }
    }
    let train_idx: Vec<usize> = (0..samples.len())
        .filter(|i| val_idx.binary_search(i).is_err())
        .collect();
    // A resumed run keeps its own augmentation and schedule.
    let (augment_settings, schedule) = match &resumed {
        Some(st) => (st.augment, st.schedule),
        None => (args.augment_settings(), args.schedule),
    };
    let steps_per_epoch = train_idx.len().div_ceil(batch_size) as u64;
    let lr_at = |step: u64| schedule.lr(params.lr, step, steps_per_epoch * args.epochs as u64);

    let metrics_path = args.out.join(METRICS_FILE);
    let start_epoch = resumed.as_ref().map_or(0, |s| s.epoch);
    let mut history = read_history(&metrics_path, start_epoch)?;
    let mut best = match &resumed {
        Some(_) if best_dir.join(STATE_FILE).exists() => {
            read_json::<TrainState>(&best_dir.join(STATE_FILE))?.val_accuracy
        }
        _ => None,
    };
    if start_epoch >= args.epochs {
        eprintln!(
            "met: {} already has {start_epoch} epochs (--epochs {}); nothing to do",
            args.out.display(),
            args.epochs
        );
        return Ok(());
    }
    eprintln!(
        "met: training on {} meshes ({} held out for validation), {} classes, {} parameters, \
         epochs {}..={}, batch {} (micro {micro}), {:?} attention",
        train_idx.len(),
        val_idx.len(),
        info.classes.len(),
        count_params(&varmap),
        start_epoch + 1,
        args.epochs,
        batch_size,
        info.attention
    );

    let ctx = Context {
        samples: &samples,
        info: &info,
        device: &device,
        micro,
        lr_at: &lr_at,
    };
    let last_epoch = args.stop_at.map_or(args.epochs, |s| s.min(args.epochs));
    for epoch in start_epoch + 1..=last_epoch {
        let t0 = Instant::now();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(epoch as u64);
        let mut order = train_idx.clone();
        order.shuffle(&mut rng);
        // Dropout masks of each epoch follow from (seed, epoch), so a resumed run repeats them.
        model.set_dropout_seed(rand::Rng::random(&mut rng))?;
        let (train_loss, train_acc) = ctx.train_epoch(
            &model,
            &mut opt,
            &order,
            batch_size,
            augment_settings.as_ref(),
            &mut rng,
            epoch,
            &last_dir,
        )?;
        let train_secs = t0.elapsed().as_secs_f64();

        let (val_loss, val_acc) = if val_idx.is_empty() {
            (None, None)
        } else {
            // Validation on detached copies of the weights (same storage): no graph is recorded.
            let eval_model = MeT::new(&info.model, crate::model::detached(&varmap, &device))?;
            let bundles: Vec<&Bundle> = val_idx.iter().map(|&i| &samples[i].bundle).collect();
            let mut m = Metrics::new(info.classes.len());
            let mut loss = 0.0;
            let mut n = 0usize;
            for out in crate::eval::infer(&eval_model, &bundles, micro, info.attention, &device)? {
                let b = bundles[out.index];
                let f = b.num_faces();
                m.add(&MeshPrediction {
                    labels: &b.labels[..f],
                    predicted: &out.predicted[..f],
                    area: &b.area[..f],
                });
                if let Some(l) = out.loss {
                    loss += l;
                    n += 1;
                }
            }
            (Some(loss / n.max(1) as f64), Some(m.area_accuracy()))
        };
        if let Some(v) = val_loss.filter(|v| !v.is_finite()) {
            return Err(Error::invalid(format!(
                "validation loss became {v} at epoch {epoch}; stopping ({})",
                kept_note(&last_dir)
            )));
        }

        let score = val_acc.or(Some(train_acc));
        let improved = match (score, best) {
            (Some(s), Some(b)) => s > b,
            (Some(_), None) => true,
            _ => false,
        };
        if improved {
            best = score;
        }
        let state = TrainState {
            epoch,
            step: opt.step,
            seed,
            val_accuracy: score,
            best_val_accuracy: best,
            validation: validation.clone(),
            optimizer: params,
            batch_size,
            micro_batch: micro,
            augment: augment_settings,
            schedule,
        };
        let line = EpochMetrics {
            epoch,
            step: opt.step,
            train_loss,
            train_accuracy: train_acc,
            val_loss,
            val_accuracy: val_acc,
            seconds: t0.elapsed().as_secs_f64(),
            meshes_per_second: train_idx.len() as f64 / train_secs.max(1e-9),
        };
        // metrics.jsonl first: a kill before `last/` is replaced re-runs this epoch and
        // `read_history` drops the line again.
        history.push(line.clone());
        write_history(&metrics_path, &history)?;
        checkpoint::write_dir(&last_dir, |d| {
            checkpoint::write_model_files(d, &info, &varmap)?;
            let opt_bytes = checkpoint::tensors_to_bytes(&opt.state_tensors())?;
            crate::atomic::write_bytes(&d.join(OPTIMIZER_FILE), &opt_bytes)?;
            crate::atomic::write_json(&d.join(STATE_FILE), &state)
        })?;
        if improved {
            checkpoint::write_dir(&best_dir, |d| {
                checkpoint::write_model_files(d, &info, &varmap)?;
                crate::atomic::write_json(&d.join(STATE_FILE), &state)
            })?;
        }
        eprintln!(
            "epoch {epoch}/{}: train loss {:.4} acc {:.2}% | val loss {} acc {} | {:.1} s, {:.2} meshes/s{}",
            args.epochs,
            line.train_loss,
            100.0 * line.train_accuracy,
            val_loss.map_or("-".into(), |v| format!("{v:.4}")),
            val_acc.map_or("-".into(), |v| format!("{:.2}%", 100.0 * v)),
            line.seconds,
            line.meshes_per_second,
            if improved { " (best)" } else { "" }
        );
    }
    Ok(())
}

/// What an epoch needs besides the model and the optimiser.
struct Context<'a> {
    samples: &'a [Sample],
    info: &'a ModelInfo,
    device: &'a Device,
    micro: usize,
    /// Learning rate of optimiser step `n` (1-based).
    lr_at: &'a dyn Fn(u64) -> f64,
}

impl Context<'_> {
    /// One pass over `order`; returns (mean loss per mesh, area-weighted train accuracy).
    #[allow(clippy::too_many_arguments)]
    fn train_epoch(
        &self,
        model: &MeT,
        opt: &mut AdamW,
        order: &[usize],
        batch_size: usize,
        augment_settings: Option<&AugmentSettings>,
        rng: &mut rand_chacha::ChaCha8Rng,
        epoch: usize,
        last_dir: &Path,
    ) -> Result<(f64, f64)> {
        let steps = order.len().div_ceil(batch_size) as u64;
        let bar = progress_bar(steps, epoch);
        let plain = !std::io::stderr().is_terminal();
        let t0 = Instant::now();
        let mut metrics = Metrics::new(self.info.classes.len());
        let (mut loss_sum, mut loss_meshes, mut seen) = (0f64, 0usize, 0usize);
        for (step, batch) in order.chunks(batch_size).enumerate() {
            let labelled = batch
                .iter()
                .filter(|&&i| has_labels(&self.samples[i].bundle))
                .count();
            if labelled == 0 {
                continue;
            }
            let mut acc = GradAccumulator::new(opt.vars().len());
            for micro in batch.chunks(self.micro) {
                let mut bundles: Vec<Bundle> = micro
                    .iter()
                    .map(|&i| self.samples[i].bundle.clone())
                    .collect();
                if let Some(s) = augment_settings {
                    for b in &mut bundles {
                        augment(b, s, rng);
                    }
                }
                let refs: Vec<&Bundle> = bundles.iter().collect();
                let input = Batch::from_bundles(&refs, self.device)?;
                let targets = data::targets(&refs, self.device)?;
                let logits = model.forward(&input, self.info.attention, true)?;
                let loss = data::weighted_cross_entropy(&logits, &targets)?.sum_all()?;
                let value = loss.to_scalar::<f32>()? as f64;
                if !value.is_finite() {
                    return Err(Error::invalid(format!(
                        "loss became {value} at epoch {epoch}, step {} ({}); stopping ({})",
                        opt.step + 1,
                        micro
                            .iter()
                            .map(|&i| self.samples[i].path.display().to_string())
                            .collect::<Vec<_>>()
                            .join(", "),
                        kept_note(last_dir)
                    )));
                }
                let grads = (loss / labelled as f64)?.backward()?;
                acc.add(opt.vars(), &grads)?;
                drop(grads);
                loss_sum += value;
                loss_meshes += targets.meshes;
                for (row, b) in data::argmax_rows(&logits)?.iter().zip(&refs) {
                    let f = b.num_faces();
                    metrics.add(&MeshPrediction {
                        labels: &b.labels[..f],
                        predicted: &row[..f],
                        area: &b.area[..f],
                    });
                }
            }
            let norm = grad_norm(&acc.grads)?;
            if !norm.is_finite() {
                return Err(Error::invalid(format!(
                    "gradient norm became {norm} (loss finite) at epoch {epoch}, step {}; stopping ({})",
                    opt.step + 1,
                    kept_note(last_dir)
                )));
            }
            opt.params.lr = (self.lr_at)(opt.step + 1);
            opt.apply(&acc.grads)?;
            seen += batch.len();
            let rate = seen as f64 / t0.elapsed().as_secs_f64().max(1e-9);
            let mean = loss_sum / loss_meshes.max(1) as f64;
            bar.set_message(format!("loss {mean:.4} · {rate:.2} meshes/s"));
            bar.inc(1);
            if plain {
                eprintln!(
                    "epoch {epoch} step {}/{steps}: loss {mean:.4}, {rate:.2} meshes/s",
                    step + 1
                );
            }
        }
        bar.finish_and_clear();
        Ok((
            loss_sum / loss_meshes.max(1) as f64,
            metrics.area_accuracy(),
        ))
    }
}

fn progress_bar(steps: u64, epoch: usize) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(steps);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{prefix} [{bar:30}] {pos}/{len} steps {msg} ({elapsed}, eta {eta})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(format!("epoch {epoch}"));
    bar
}

/// Euclidean norm of all gradients together.
fn grad_norm(grads: &[Option<Tensor>]) -> Result<f64> {
    let mut sq = 0f64;
    for g in grads.iter().flatten() {
        sq += g
            .sqr()?
            .sum_all()?
            .to_dtype(DType::F64)?
            .to_scalar::<f64>()?;
    }
    Ok(sq.sqrt())
}

pub(crate) fn has_labels(b: &Bundle) -> bool {
    b.labels[..b.num_faces().min(b.n)].iter().any(|&l| l >= 0)
}

/// Where a stopped run's last good checkpoint is, or that it has none yet.
fn kept_note(last_dir: &Path) -> String {
    if last_dir.join(checkpoint::CONFIG_FILE).exists() {
        format!("the last good checkpoint is kept in {}", last_dir.display())
    } else {
        "no checkpoint was written yet".into()
    }
}

fn count_params(varmap: &VarMap) -> usize {
    varmap.all_vars().iter().map(|v| v.elem_count()).sum()
}

/// The model config: --preset, overlaid with the fields of --config.
fn model_config(args: &TrainArgs, in_dim: usize, num_classes: usize) -> Result<Config> {
    let base = args.preset.unwrap_or_default().config(in_dim, num_classes);
    let Some(path) = &args.config else {
        return Ok(base);
    };
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |msg: String| Error::input(path, msg);
    let given: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("not valid JSON: {e}")))?;
    // A model directory's config.json is accepted too: its model config is under "model".
    let given = match given.get("model") {
        Some(m) if m.is_object() && given.get("format").is_some() => m.clone(),
        _ => given,
    };
    let serde_json::Value::Object(given) = given else {
        return Err(bad("must hold a JSON object of model config fields".into()));
    };
    let mut merged = serde_json::to_value(&base).map_err(|e| bad(e.to_string()))?;
    let fields = merged
        .as_object_mut()
        .ok_or_else(|| bad("model config is not an object".into()))?;
    for (k, v) in given {
        if !fields.contains_key(&k) {
            let known: Vec<&str> = fields.keys().map(|s| s.as_str()).collect();
            return Err(bad(format!(
                "unknown model config field `{k}` (fields: {})",
                known.join(", ")
            )));
        }
        fields.insert(k, v);
    }
    let cfg: Config =
        serde_json::from_value(merged).map_err(|e| bad(format!("bad model config: {e}")))?;
    cfg.check().map_err(|e| bad(e.to_string()))?;
    Ok(cfg)
}
