//! `met train`: fit MeT on a prepared data set (DESIGN.md section 6).
//!
//! A run folder holds `last/` (model, optimiser moments, `state.json`; rewritten every epoch),
//! `best/` (the model with the best validation accuracy so far), `metrics.jsonl` (one line
//! per epoch) and, with `--keep-epochs`, `epochs/<epoch>/` (each epoch's model). Checkpoints
//! are replaced as whole directories ([`checkpoint::write_dir`]),
//! so a killed run keeps the previous complete one, and `--resume` continues from `last/`.

mod args;
pub mod balance;
pub mod optim;
mod settings;
mod state;
pub mod step;
pub mod teacher;

pub use args::TrainArgs;
pub use state::{parse_history, EpochMetrics, TrainState};

use crate::augment::AugmentSettings;
use crate::bundle::Bundle;
use crate::checkpoint::{self, ModelInfo};
use crate::data::{self, PreparedData, Sample};
use crate::error::{Error, Result};
use crate::metrics::{MeshPrediction, Metrics};
use crate::model::MeT;
use crate::parallel::Workers;
use balance::Balance;
use candle_core::{DType, Device};
use candle_nn::{VarBuilder, VarMap};
use optim::{AdamW, AdamWParams, Schedule};
use rand::distr::weighted::WeightedIndex;
use rand::SeedableRng;
use settings::{
    batching_and_optimiser, check_args, model_config, refuse_changed_settings, run_epochs,
};
use state::{read_history, read_json, write_history};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use step::{Step, StepOutput};
use teacher::{Distillation, Teacher};

pub const STATE_FILE: &str = "state.json";
pub const OPTIMIZER_FILE: &str = "optimizer.safetensors";
pub const METRICS_FILE: &str = "metrics.jsonl";
/// Folder of the per-epoch models `--keep-epochs` writes.
pub const EPOCHS_DIR: &str = "epochs";

/// `epochs/` entry of an epoch: zero-padded, so the folders sort in epoch order.
pub fn epoch_dir_name(epoch: usize) -> String {
    format!("{epoch:03}")
}

/// Run `met train`.
pub fn run(args: &TrainArgs) -> Result<()> {
    let Some(mut run) = Run::set_up(args)? else {
        return Ok(());
    };
    let last_epoch = args.stop_at.map_or(run.epochs, |s| s.min(run.epochs));
    for epoch in run.start_epoch + 1..=last_epoch {
        run.epoch(epoch)?;
    }
    Ok(())
}

/// The meshes of `split`, refused when none has a labelled face (`purpose`: "to train on").
fn labelled_split(data: &PreparedData, split: &str, purpose: &str) -> Result<Vec<Sample>> {
    let samples = data.load_split(split)?;
    if !samples.iter().any(|s| s.bundle.has_labels()) {
        return Err(Error::input(
            data.manifest_path(),
            format!("split `{split}` has no labelled faces {purpose}"),
        ));
    }
    Ok(samples)
}

/// A training run, set up (fresh or resumed) and ready for its next epoch.
struct Run<'a> {
    args: &'a TrainArgs,
    device: Device,
    workers: Workers,
    manifest_path: PathBuf,
    /// The meshes of --split, then those of --val-split.
    samples: Vec<Sample>,
    /// How many of `samples` are --split's.
    split_len: usize,
    val_split: Option<String>,
    info: ModelInfo,
    varmap: VarMap,
    model: MeT,
    /// Reads the variables' storage without recording a graph (validation).
    eval_model: MeT,
    opt: AdamW,
    seed: u64,
    batch_size: usize,
    micro: usize,
    /// The optimiser settings of the run (its base learning rate before the schedule).
    params: AdamWParams,
    train_idx: Vec<usize>,
    val_idx: Vec<usize>,
    /// Sources of the validation meshes.
    validation: Vec<String>,
    augment: Option<AugmentSettings>,
    schedule: Schedule,
    /// Label smoothing of the training loss (0: none).
    label_smoothing: f64,
    /// `--teacher` and its settings (the run's, with --resume).
    distill: Option<Distillation>,
    /// Its targets, made once the training meshes are known.
    teacher: Option<Teacher>,
    /// `--groups` and `--group-cap` (the run's, with --resume).
    balance: Option<Balance>,
    /// The weighted draw of a position of `train_idx` under `balance` (built once).
    draws: Option<WeightedIndex<f64>>,
    history: Vec<EpochMetrics>,
    /// Best score so far (the one in `best/`).
    best: Option<f64>,
    start_epoch: usize,
    /// Epochs of the whole run (`--epochs`, or the resumed run's).
    epochs: usize,
    last_dir: PathBuf,
    best_dir: PathBuf,
}

impl<'a> Run<'a> {
    /// Check the flags and the data, build or restore the model; None when `--epochs` are
    /// already done.
    fn set_up(args: &'a TrainArgs) -> Result<Option<Self>> {
        check_args(args)?;
        let device = args.device.device()?;
        let workers = Workers::new(args.jobs, &device)?;
        let data = PreparedData::open(&args.data)?;
        let (last_dir, best_dir) = (args.out.join("last"), args.out.join("best"));
        let resumed = resume_state(args, &last_dir, &best_dir)?;
        if let Some(st) = &resumed {
            refuse_changed_settings(args, st)?;
        }
        let val_split = args
            .val_split
            .clone()
            .or_else(|| resumed.as_ref().and_then(|st| st.val_split.clone()));
        let mut samples = labelled_split(&data, &args.split, "to train on")?;
        let split_len = samples.len();
        if let Some(v) = &val_split {
            if *v == args.split {
                return Err(Error::invalid(format!(
                    "--val-split {v} is the training split; name another split of the manifest"
                )));
            }
            samples.extend(labelled_split(&data, v, "to validate on")?);
        }
        let (batch_size, micro, params) = batching_and_optimiser(args, resumed.as_ref())?;
        let epochs = run_epochs(args, resumed.as_ref(), &last_dir)?;
        let mut info = model_info(args, resumed.is_some(), &last_dir, &data, &samples)?;
        if info.class_area.is_none() {
            let split: Vec<&Bundle> = samples[..split_len].iter().map(|s| &s.bundle).collect();
            info.class_area = checkpoint::class_area(&split, info.classes.len());
        }
        let varmap = VarMap::new();
        let model = MeT::new(
            &info.model,
            VarBuilder::from_varmap(&varmap, DType::F32, &device),
        )?;
        let eval_model = MeT::new(&info.model, crate::model::detached(&varmap, &device))?;
        let opt = AdamW::new(&varmap, params)?;
        let mut run = Self {
            args,
            device,
            workers,
            manifest_path: data.manifest_path(),
            samples,
            split_len,
            val_split,
            info,
            varmap,
            model,
            eval_model,
            opt,
            seed: args.seed.unwrap_or(0),
            batch_size,
            micro,
            params,
            train_idx: Vec::new(),
            val_idx: Vec::new(),
            validation: Vec::new(),
            augment: args.augment_settings(),
            schedule: args.schedule.unwrap_or_default(),
            label_smoothing: args.label_smoothing.unwrap_or(0.0),
            distill: args.distillation(),
            teacher: None,
            balance: None,
            draws: None,
            history: Vec::new(),
            best: None,
            start_epoch: 0,
            epochs,
            last_dir,
            best_dir,
        };
        match &resumed {
            Some(st) => run.restore(st)?,
            None => crate::model::seeded_init(&run.varmap, run.seed)?,
        }
        run.split(resumed.as_ref())?;
        run.set_balance(resumed.as_ref())?;
        if run.start_epoch >= run.epochs {
            eprintln!(
                "met: {} already has {} epochs (--epochs {}); nothing to do",
                args.out.display(),
                run.start_epoch,
                run.epochs
            );
            return Ok(None);
        }
        // Before the announcement: a teacher that does not fit is refused in one line.
        run.teacher = run
            .distill
            .clone()
            .map(|d| run.label_teacher(d))
            .transpose()?;
        run.announce();
        Ok(Some(run))
    }

    /// Continue from `last/`: weights, optimiser moments, and the run's own seed, augmentation,
    /// schedule, history and best score.
    fn restore(&mut self, st: &TrainState) -> Result<()> {
        let w = self.last_dir.join(checkpoint::WEIGHTS_FILE);
        checkpoint::assign_varmap(
            &self.varmap,
            &checkpoint::read_tensors(&w, &self.device)?,
            &w,
        )?;
        let o = self.last_dir.join(OPTIMIZER_FILE);
        let saved = checkpoint::read_tensors(&o, &self.device)?;
        self.opt.load_state(&saved, st.step, &o)?;
        self.seed = st.seed;
        self.augment = st.augment;
        self.schedule = st.schedule;
        self.label_smoothing = st.label_smoothing;
        self.distill = st.distill.clone();
        self.start_epoch = st.epoch;
        self.history = read_history(&self.args.out.join(METRICS_FILE), st.epoch)?;
        let best_state = self.best_dir.join(STATE_FILE);
        if best_state.exists() {
            self.best = read_json::<TrainState>(&best_state)?.val_accuracy;
        }
        Ok(())
    }

    /// The validation meshes (--val-split's, else 6% of the split, by seed) and the training
    /// meshes; a resumed run must find the same validation meshes.
    fn split(&mut self, resumed: Option<&TrainState>) -> Result<()> {
        self.val_idx = if self.val_split.is_some() {
            (self.split_len..self.samples.len()).collect()
        } else {
            data::validation_indices(self.split_len, self.seed)
        };
        self.validation = self
            .val_idx
            .iter()
            .map(|&i| self.samples[i].bundle.meta.source.clone())
            .collect();
        if resumed.is_some_and(|st| st.validation != self.validation) {
            return Err(Error::input(
                &self.manifest_path,
                "the training split changed since this run started (validation meshes differ)",
            ));
        }
        self.train_idx = (0..self.split_len)
            .filter(|i| self.val_idx.binary_search(i).is_err())
            .collect();
        Ok(())
    }

    /// Sources of the training meshes, in `train_idx` order.
    fn training_sources(&self) -> Vec<&str> {
        self.train_idx
            .iter()
            .map(|&i| self.samples[i].bundle.meta.source.as_str())
            .collect()
    }

    /// The run's `--groups` (read now, or the resumed run's) and the draws of the training
    /// meshes under it.
    fn set_balance(&mut self, resumed: Option<&TrainState>) -> Result<()> {
        let sources = self.training_sources();
        let balance = balance::resolve(
            self.args.groups.as_deref(),
            self.args.group_cap,
            resumed.map(|st| st.balance.as_ref()),
            &sources,
        )?;
        let draws = balance.as_ref().map(|b| b.draws(&sources)).transpose()?;
        (self.balance, self.draws) = (balance, draws);
        Ok(())
    }

    /// How the validation meshes relate to the training meshes, for `announce`: a
    /// `--val-split` may list meshes of the training split too (to train on every mesh and keep
    /// `last/`), and then they are not held out.
    fn validation_summary(&self) -> String {
        let training: std::collections::HashSet<&str> =
            self.training_sources().into_iter().collect();
        let shared = self
            .validation
            .iter()
            .filter(|s| training.contains(s.as_str()))
            .count();
        match shared {
            0 => format!("{} held out for validation", self.val_idx.len()),
            n => format!(
                "{} for validation, {n} of them also trained on",
                self.val_idx.len()
            ),
        }
    }

    /// The teacher's targets on the training meshes (`--teacher`).
    fn label_teacher(&self, settings: Distillation) -> Result<Teacher> {
        let t0 = Instant::now();
        let loaded = crate::builtin::load_model(&settings.teacher, &self.device)?;
        let teacher = Teacher::label(
            settings,
            &loaded,
            &self.info.classes,
            &self.samples,
            &self.train_idx,
            &self.device,
            &self.workers,
        )?;
        eprintln!(
            "met: teacher {} labelled the {} training meshes in {:.1} s",
            loaded.origin,
            self.train_idx.len(),
            t0.elapsed().as_secs_f64()
        );
        Ok(teacher)
    }

    fn announce(&self) {
        eprintln!(
            "met: training on {} meshes ({}), {} classes, {} parameters, \
             epochs {}..={}, batch {} (micro {}), {:?} attention, {} jobs",
            self.train_idx.len(),
            self.validation_summary(),
            self.info.classes.len(),
            count_params(&self.varmap),
            self.start_epoch + 1,
            self.epochs,
            self.batch_size,
            self.micro,
            self.info.attention,
            self.workers.jobs()
        );
        if let Some(b) = &self.balance {
            let sources = self.training_sources();
            eprintln!(
                "met: drawing the training meshes by group: {} groups, each counting as at most {} meshes",
                b.group_count(&sources),
                b.cap
            );
        }
    }

    fn steps_per_epoch(&self) -> u64 {
        self.train_idx.len().div_ceil(self.batch_size) as u64
    }

    /// Train one epoch, validate, write the checkpoints and the metrics line.
    fn epoch(&mut self, epoch: usize) -> Result<()> {
        let t0 = Instant::now();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(epoch as u64);
        let order = balance::epoch_order(&self.train_idx, self.draws.as_ref(), &mut rng);
        let (train_loss, train_acc) = self.train_epoch(&order, epoch)?;
        let train_secs = t0.elapsed().as_secs_f64();
        let (val_loss, val_acc) = self.validate()?;
        if let Some(v) = val_loss.filter(|v| !v.is_finite()) {
            return Err(Error::invalid(format!(
                "validation loss became {v} at epoch {epoch}; stopping ({})",
                kept_note(&self.last_dir)
            )));
        }
        let score = val_acc.or(Some(train_acc));
        let improved = match (score, self.best) {
            (Some(s), Some(b)) => s > b,
            (Some(_), None) => true,
            _ => false,
        };
        if improved {
            self.best = score;
        }
        let line = EpochMetrics {
            epoch,
            step: self.opt.step,
            train_loss,
            train_accuracy: train_acc,
            val_loss,
            val_accuracy: val_acc,
            seconds: t0.elapsed().as_secs_f64(),
            meshes_per_second: self.train_idx.len() as f64 / train_secs.max(1e-9),
        };
        self.checkpoint(epoch, score, improved, line.clone())?;
        eprintln!(
            "epoch {epoch}/{}: train loss {:.4} acc {:.2}% | val loss {} acc {} | {:.1} s, {:.2} meshes/s{}",
            self.epochs,
            line.train_loss,
            100.0 * line.train_accuracy,
            val_loss.map_or("-".into(), |v| format!("{v:.4}")),
            val_acc.map_or("-".into(), |v| format!("{:.2}%", 100.0 * v)),
            line.seconds,
            line.meshes_per_second,
            if improved { " (best)" } else { "" }
        );
        Ok(())
    }

    /// (mean loss, area accuracy) of the validation meshes, on the current weights.
    fn validate(&self) -> Result<(Option<f64>, Option<f64>)> {
        if self.val_idx.is_empty() {
            return Ok((None, None));
        }
        let bundles: Vec<&Bundle> = self
            .val_idx
            .iter()
            .map(|&i| &self.samples[i].bundle)
            .collect();
        let scores = crate::eval::score(
            &self.eval_model,
            &bundles,
            self.micro,
            self.info.attention,
            &self.device,
            &self.workers,
        )?;
        Ok((
            Some(scores.loss.unwrap_or(0.0)),
            Some(scores.metrics.area_accuracy()),
        ))
    }

    /// Append the metrics line and replace `last/` (and `best/` when `improved`).
    fn checkpoint(
        &mut self,
        epoch: usize,
        score: Option<f64>,
        improved: bool,
        line: EpochMetrics,
    ) -> Result<()> {
        let state = TrainState {
            epoch,
            step: self.opt.step,
            seed: self.seed,
            val_accuracy: score,
            best_val_accuracy: self.best,
            validation: self.validation.clone(),
            val_split: self.val_split.clone(),
            optimizer: self.params,
            batch_size: self.batch_size,
            micro_batch: self.micro,
            augment: self.augment,
            schedule: self.schedule,
            epochs: Some(self.epochs),
            label_smoothing: self.label_smoothing,
            distill: self.distill.clone(),
            balance: self.balance.clone(),
        };
        // metrics.jsonl first: a kill before `last/` is replaced re-runs this epoch and
        // `read_history` drops the line again.
        self.history.push(line);
        write_history(&self.args.out.join(METRICS_FILE), &self.history)?;
        let (info, opt) = (&self.info, &self.opt);
        // Serialised once for last/, epochs/<epoch>/ and best/.
        let weights = checkpoint::model_bytes(info, &checkpoint::varmap_tensors(&self.varmap))?;
        checkpoint::write_dir(&self.last_dir, |d| {
            checkpoint::write_model_bytes(d, info, &weights)?;
            let opt_bytes = checkpoint::tensors_to_bytes(&opt.state_tensors())?;
            crate::atomic::write_bytes(&d.join(OPTIMIZER_FILE), &opt_bytes)?;
            crate::atomic::write_json(&d.join(STATE_FILE), &state)
        })?;
        if self.args.keep_epochs {
            let dir = self.args.out.join(EPOCHS_DIR).join(epoch_dir_name(epoch));
            checkpoint::write_dir(&dir, |d| checkpoint::write_model_bytes(d, info, &weights))?;
        }
        if improved {
            checkpoint::write_dir(&self.best_dir, |d| {
                checkpoint::write_model_bytes(d, info, &weights)?;
                crate::atomic::write_json(&d.join(STATE_FILE), &state)
            })?;
        }
        Ok(())
    }

    /// One pass over `order`; returns (mean loss per mesh, area-weighted train accuracy).
    fn train_epoch(&mut self, order: &[usize], epoch: usize) -> Result<(f64, f64)> {
        let steps = self.steps_per_epoch();
        let total_steps = steps * self.epochs as u64;
        let bar = progress_bar(steps, epoch);
        let plain = !std::io::stderr().is_terminal();
        let t0 = Instant::now();
        let mut metrics = Metrics::new(self.info.classes.len());
        let (mut loss_sum, mut loss_meshes, mut seen) = (0f64, 0usize, 0usize);
        for (i, batch) in order.chunks(self.batch_size).enumerate() {
            let bundles: Vec<&Bundle> = batch.iter().map(|&j| &self.samples[j].bundle).collect();
            if !bundles.iter().any(|b| b.has_labels()) {
                continue;
            }
            let step = Step {
                model: &self.model,
                vars: self.opt.vars(),
                attention: self.info.attention,
                device: &self.device,
                workers: &self.workers,
                micro: self.micro,
                augment: self.augment.as_ref(),
                seed: self.seed,
                epoch,
                label_smoothing: self.label_smoothing,
                teacher: self.teacher.as_ref(),
            };
            let out = step.gradients(&bundles, batch, self.opt.step + 1)?;
            self.check_step(&out, batch, epoch)?;
            for (row, b) in out.predicted.iter().zip(&bundles) {
                let f = b.num_faces();
                metrics.add(&MeshPrediction {
                    labels: &b.labels[..f],
                    predicted: &row[..f],
                    area: &b.area[..f],
                });
            }
            self.opt.params.lr = self
                .schedule
                .lr(self.params.lr, self.opt.step + 1, total_steps);
            self.opt.apply_on(&out.grads.grads, Some(&self.workers))?;
            loss_sum += out.loss_sum;
            loss_meshes += out.loss_meshes;
            seen += batch.len();
            let rate = seen as f64 / t0.elapsed().as_secs_f64().max(1e-9);
            let mean = loss_sum / loss_meshes.max(1) as f64;
            bar.set_message(format!("loss {mean:.4} · {rate:.2} meshes/s"));
            bar.inc(1);
            if plain {
                eprintln!(
                    "epoch {epoch} step {}/{steps}: loss {mean:.4}, {rate:.2} meshes/s",
                    i + 1
                );
            }
        }
        bar.finish_and_clear();
        Ok((
            loss_sum / loss_meshes.max(1) as f64,
            metrics.area_accuracy(),
        ))
    }

    /// Stop on a non-finite loss or gradient norm, naming the meshes; `last/` stays as it was.
    fn check_step(&self, out: &StepOutput, batch: &[usize], epoch: usize) -> Result<()> {
        let step = self.opt.step + 1;
        let kept = kept_note(&self.last_dir);
        if let Some((value, at)) = &out.bad_loss {
            let paths: Vec<String> = at
                .iter()
                .map(|&j| self.samples[batch[j]].path.display().to_string())
                .collect();
            return Err(Error::invalid(format!(
                "loss became {value} at epoch {epoch}, step {step} ({}); stopping ({kept})",
                paths.join(", ")
            )));
        }
        let norm = out.grads.norm()?;
        if !norm.is_finite() {
            return Err(Error::invalid(format!(
                "gradient norm became {norm} (loss finite) at epoch {epoch}, step {step}; \
                 stopping ({kept})"
            )));
        }
        Ok(())
    }
}

/// The saved state of `last/` when resuming; refuses a fresh run into a used folder.
fn resume_state(args: &TrainArgs, last_dir: &Path, best_dir: &Path) -> Result<Option<TrainState>> {
    checkpoint::recover(last_dir)?;
    checkpoint::recover(best_dir)?;
    if args.resume {
        if !last_dir.join(checkpoint::CONFIG_FILE).exists() {
            return Err(Error::input(last_dir, "no checkpoint to resume from"));
        }
        return Ok(Some(read_json(&last_dir.join(STATE_FILE))?));
    }
    if last_dir.exists() || best_dir.exists() {
        return Err(Error::input(
            &args.out,
            "already holds a training run; pass --resume to continue it or choose another --out",
        ));
    }
    Ok(None)
}

/// The model's `config.json`: the checkpoint's when resuming (with --attention applied), else
/// from the flags and the data; checked against every bundle.
fn model_info(
    args: &TrainArgs,
    resumed: bool,
    last_dir: &Path,
    data: &PreparedData,
    samples: &[Sample],
) -> Result<ModelInfo> {
    let info = if resumed {
        let mut info = checkpoint::read_info(last_dir)?;
        if let Some(a) = args.attention {
            info.attention = a;
        }
        info
    } else {
        let first = &samples[0].bundle;
        let cfg = model_config(args, first.feature_dim(), data.manifest.classes.len())?;
        ModelInfo::new(
            cfg,
            data.manifest.settings,
            data.manifest.classes.clone(),
            args.attention.unwrap_or_default(),
        )
    };
    info.check_classes(&data.manifest.classes, &data.manifest_path())?;
    info.check_signature_basis(&data.manifest.settings, &data.manifest_path())?;
    for s in samples {
        info.check_fits(&s.bundle, &s.path)?;
    }
    Ok(info)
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

fn count_params(varmap: &VarMap) -> usize {
    varmap.all_vars().iter().map(|v| v.elem_count()).sum()
}

/// Where a stopped run's last good checkpoint is, or that it has none yet.
fn kept_note(last_dir: &Path) -> String {
    if last_dir.join(checkpoint::CONFIG_FILE).exists() {
        format!("the last good checkpoint is kept in {}", last_dir.display())
    } else {
        "no checkpoint was written yet".into()
    }
}
