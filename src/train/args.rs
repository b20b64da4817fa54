//! The flags of `met train` and the settings they resolve to before any file is read.

use super::optim::Schedule;
use super::teacher::{self, Distillation};
use crate::augment::{AugmentSettings, Rotation};
use crate::device::DeviceArg;
use crate::model::{Attention, Preset};
use std::path::PathBuf;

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
    /// A JSON file, or an inline JSON object (e.g. '{"dropout": 0.3}'), of model config fields
    /// (d_t, d_p, layers, heads, dropout, max_clusters, ...); fields left out come from
    /// --preset, in_dim and num_classes from the data.
    #[arg(long, value_name = "FILE|JSON")]
    pub config: Option<PathBuf>,
    /// Total number of epochs, the length of the --schedule [default: 100; with --resume: the
    /// run's]. With --resume, another value trains up to that many in all and stretches or
    /// shortens the schedule from there.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Meshes per optimiser step [default: 12; with --resume: the run's].
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// Meshes per forward pass; gradients accumulate over the micro-batches of a batch, which
    /// run in parallel (see --jobs) [default: 1; with --resume: the run's].
    #[arg(long)]
    pub micro_batch: Option<usize>,
    /// Micro-batches run at once, each on one core [default: every core]. Results do not
    /// depend on it: every mesh's random draws follow from --seed, and gradients are summed
    /// in batch order.
    #[arg(short, long)]
    pub jobs: Option<usize>,
    /// AdamW (base) learning rate [default: 5e-5; with --resume: the run's].
    #[arg(long)]
    pub lr: Option<f64>,
    /// AdamW decoupled weight decay [default: 0.01; with --resume: the run's].
    #[arg(long)]
    pub weight_decay: Option<f64>,
    /// Label smoothing of the training loss: each face's target is 1 - EPS on its label and
    /// EPS spread evenly over the classes, so the model is not pushed to certainty on the
    /// training meshes (train_loss in metrics.jsonl is then the smoothed loss; val_loss stays
    /// the plain one) [default: 0, none; with --resume: the run's].
    #[arg(long, value_name = "EPS", value_parser = parse_label_smoothing)]
    pub label_smoothing: Option<f64>,
    /// Distil a trained model into this run: its class probabilities on each training mesh
    /// (computed once, before the first epoch) become a second target of the loss beside the
    /// labels. A built-in model's name, a model directory or a run folder, as `met eval
    /// --model` [default: none; with --resume: the run's].
    #[arg(long, value_name = "MODEL")]
    pub teacher: Option<String>,
    /// With --teacher: the share W of the loss that is the teacher's term, the labels' term
    /// getting 1 - W [default: 0.5; with --resume: the run's].
    #[arg(long, value_name = "W", value_parser = parse_distill)]
    pub distill: Option<f64>,
    /// With --teacher: the temperature T of the teacher's term, -T^2 sum_c q_c log p_c with
    /// both softmaxes at T; above 1 it weighs the teacher's runner-up classes more [default:
    /// 2; with --resume: the run's].
    #[arg(long, value_name = "T", value_parser = parse_temperature)]
    pub distill_temperature: Option<f64>,
    /// Seed of the weight init, the validation split, the shuffling, the augmentation and
    /// dropout [default: 0; with --resume: the run's].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Where to compute.
    #[arg(long, value_enum, default_value_t)]
    pub device: DeviceArg,
    /// Continue the run in --out from its `last/` checkpoint (model and optimiser state). The
    /// run keeps its seed, schedule and augmentation: flags asking for others are refused.
    #[arg(long)]
    pub resume: bool,
    /// Attention implementation for training [default: compact; with --resume: the run's].
    #[arg(long, value_enum)]
    pub attention: Option<Attention>,
    /// Split of the manifest to train on (6% of it is held out for validation, unless
    /// --val-split names the validation meshes).
    #[arg(long, default_value = "train")]
    pub split: String,
    /// Validate on this split of the manifest instead of a 6% hold-out of --split (e.g. a
    /// family of shapes kept out of training, to choose a recipe for shapes unlike the
    /// training set's) [default: none; with --resume: the run's].
    #[arg(long, value_name = "SPLIT")]
    pub val_split: Option<String>,
    /// Draw the training meshes by group: FILE is a JSON object of mesh source (as in the
    /// manifest, e.g. "train/faust__tr_reg_000.obj") -> group name (e.g. the person), and a
    /// group of s training meshes counts as min(s, --group-cap) meshes, so many scans of one
    /// person do not outweigh people with few. Each epoch is then as many weighted draws, with
    /// replacement, as there are training meshes; a mesh not listed is a group of its own
    /// [default: none, every mesh once an epoch; with --resume: the run's].
    #[arg(long, value_name = "FILE")]
    pub groups: Option<PathBuf>,
    /// With --groups: the most meshes a group counts as [default: 1, every group equally
    /// often; with --resume: the run's].
    #[arg(long, value_name = "N", requires = "groups")]
    pub group_cap: Option<usize>,
    /// Train on the meshes as prepared (no rotation, scaling, translation, sign flips).
    #[arg(long)]
    pub no_augment: bool,
    /// Random rotation of each training mesh: none, about the up axis (y), a random signed
    /// coordinate axis as up plus a heading (axes), or uniform SO(3) [default: up].
    #[arg(long, value_enum)]
    pub rotate: Option<Rotation>,
    /// No random isotropic scaling (default: uniform in [0.8, 1.2]).
    #[arg(long)]
    pub no_scale: bool,
    /// No random translation (default: each coordinate uniform in [-0.1, 0.1]).
    #[arg(long)]
    pub no_translate: bool,
    /// Random anisotropic scaling: each axis scaled by its own factor in [1 - S, 1 + S]
    /// (default 0: none), for data whose shapes come in other proportions than the training
    /// set's (e.g. people of other builds).
    #[arg(long, value_name = "S", value_parser = parse_stretch)]
    pub stretch: Option<f32>,
    /// Random smooth bending: three plane waves of displacement, each straining the mesh by
    /// at most W (default 0: none), for data whose parts sit otherwise than the training
    /// set's (e.g. people in other poses).
    #[arg(long, value_name = "W", value_parser = parse_warp)]
    pub warp: Option<f32>,
    /// Random tilt: the up axis turned to a direction within DEG degrees of it, uniform over
    /// that cap (default 0: none), for data that does not stand exactly on an axis.
    #[arg(long, value_name = "DEG", value_parser = parse_tilt)]
    pub tilt: Option<f32>,
    /// Random vertex noise: every vertex moved by a Gaussian offset of J x the mesh's mean
    /// edge length per coordinate (default 0: none), for meshes tessellated or scanned
    /// otherwise than the training set's.
    #[arg(long, value_name = "J", value_parser = parse_jitter)]
    pub jitter: Option<f32>,
    /// Mirror each training mesh (x -> -x, after its rotation) with probability 1/2: a mirror
    /// image holds the same parts, so the model sees poses and builds of both hands (default:
    /// off).
    #[arg(long)]
    pub mirror: bool,
    /// Keep the sign of every eigenvector column (default: each flipped with probability 1/2).
    #[arg(long)]
    pub no_eigen_flip: bool,
    /// Learning-rate schedule: constant, or linear warmup (5% of the steps) then cosine decay
    /// to 0 at the last step of --epochs [default: constant].
    #[arg(long, value_enum)]
    pub schedule: Option<Schedule>,
    /// Stop after this epoch, as if the run had been interrupted there (the schedule still
    /// runs to --epochs; continue with --resume).
    #[arg(long)]
    pub stop_at: Option<usize>,
    /// Also keep each epoch's model in `epochs/<epoch>/` (config.json + model.safetensors,
    /// 8.5 MB at `small`), e.g. to average the weights of several epochs
    /// (examples/average_checkpoints).
    #[arg(long)]
    pub keep_epochs: bool,
}

impl TrainArgs {
    /// The augmentation these flags ask for; None when nothing would change a mesh.
    pub fn augment_settings(&self) -> Option<AugmentSettings> {
        if self.no_augment {
            return None;
        }
        let d = AugmentSettings::default();
        let s = AugmentSettings {
            rotate: self.rotate.unwrap_or_default(),
            min_scale: if self.no_scale { 1.0 } else { d.min_scale },
            max_scale: if self.no_scale { 1.0 } else { d.max_scale },
            translate: if self.no_translate { 0.0 } else { d.translate },
            flip_eigenvectors: !self.no_eigen_flip,
            stretch: self.stretch.unwrap_or(0.0),
            warp: self.warp.unwrap_or(0.0),
            tilt: self.tilt.unwrap_or(0.0),
            jitter: self.jitter.unwrap_or(0.0),
            mirror: self.mirror,
        };
        (!s.is_identity()).then_some(s)
    }

    /// The distillation these flags ask for (none without --teacher).
    pub fn distillation(&self) -> Option<Distillation> {
        Some(Distillation {
            teacher: self.teacher.clone()?,
            weight: self.distill.unwrap_or(teacher::DEFAULT_WEIGHT),
            temperature: self
                .distill_temperature
                .unwrap_or(teacher::DEFAULT_TEMPERATURE),
        })
    }

    /// Whether any flag of the distillation was given (with --resume: must match the run's).
    pub(super) fn distill_flags_given(&self) -> bool {
        self.teacher.is_some() || self.distill.is_some() || self.distill_temperature.is_some()
    }

    /// Whether any flag of the augmentation was given (with --resume: must match the run's).
    pub(super) fn augment_flags_given(&self) -> bool {
        self.no_augment
            || self.no_scale
            || self.no_translate
            || self.no_eigen_flip
            || self.rotate.is_some()
            || self.stretch.is_some()
            || self.warp.is_some()
            || self.tilt.is_some()
            || self.jitter.is_some()
            || self.mirror
    }
}

/// A number for a flag, if `allowed` holds for it; else `hint` names the range.
fn parse_in<T>(
    s: &str,
    allowed: impl std::ops::RangeBounds<T>,
    hint: &str,
) -> std::result::Result<T, String>
where
    T: std::str::FromStr + PartialOrd + std::fmt::Display,
    T::Err: std::fmt::Display,
{
    let v: T = s.parse().map_err(|e| format!("{e}"))?;
    if allowed.contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v}: give {hint}"))
    }
}

/// `--stretch`: a factor range that keeps every axis's scale positive.
fn parse_stretch(s: &str) -> std::result::Result<f32, String> {
    parse_in(s, 0.0..0.9, "0 (none) to below 0.9")
}

/// `--warp`: a strain that keeps the map one-to-one.
fn parse_warp(s: &str) -> std::result::Result<f32, String> {
    parse_in(s, 0.0..=0.3, "0 (none) to 0.3")
}

/// `--tilt`: degrees off the up axis, at most a right angle.
fn parse_tilt(s: &str) -> std::result::Result<f32, String> {
    parse_in(s, 0.0..=90.0, "0 (none) to 90 degrees")
}

/// `--jitter`: noise well under an edge, so that triangles rarely fold over.
fn parse_jitter(s: &str) -> std::result::Result<f32, String> {
    parse_in(s, 0.0..=0.5, "0 (none) to 0.5 mean edge lengths")
}

/// `--label-smoothing`: a share of the target moved off the label, less than all of it.
fn parse_label_smoothing(s: &str) -> std::result::Result<f64, String> {
    // Parsed as f64, not through f32: 0.1 stays 0.1 in state.json and in a refusal.
    parse_in(s, 0.0..0.5, "0 (none) to below 0.5")
}

/// `--distill`: the teacher's share of the loss, above none and at most all of it.
fn parse_distill(s: &str) -> std::result::Result<f64, String> {
    parse_in(
        s,
        f64::MIN_POSITIVE..=1.0,
        "a share above 0, at most 1 (the teacher's term only)",
    )
}

/// `--distill-temperature`: a softmax temperature in a range that keeps it finite.
fn parse_temperature(s: &str) -> std::result::Result<f64, String> {
    parse_in(s, 0.1..=100.0, "0.1 to 100")
}
