//! What a run folder records besides the weights: `state.json` of a checkpoint and the lines of
//! `metrics.jsonl`.

use super::balance::Balance;
use super::optim::{AdamWParams, Schedule};
use super::teacher::Distillation;
use crate::augment::AugmentSettings;
use crate::error::{Error, Result};
use std::path::Path;

/// `last/state.json` (and `best/state.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainState {
    /// Epochs completed.
    pub epoch: usize,
    /// Optimiser steps taken.
    pub step: u64,
    pub seed: u64,
    /// Validation accuracy of this checkpoint's epoch (train accuracy without validation set).
    pub val_accuracy: Option<f64>,
    /// Best validation accuracy of the run so far (the one in `best/`).
    pub best_val_accuracy: Option<f64>,
    /// Sources of the meshes held out for validation.
    pub validation: Vec<String>,
    /// The manifest split they came from (`--val-split`); none: a hold-out of the training
    /// split.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_split: Option<String>,
    pub optimizer: AdamWParams,
    pub batch_size: usize,
    pub micro_batch: usize,
    pub augment: Option<AugmentSettings>,
    /// Learning-rate schedule (runs from before schedules were constant).
    #[serde(default)]
    pub schedule: Schedule,
    /// Epochs of the whole run (`--epochs`), which the schedule spans; `--resume` keeps them.
    /// None in runs from before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epochs: Option<usize>,
    /// `--label-smoothing` of the training loss (runs from before it: 0, none).
    #[serde(default)]
    pub label_smoothing: f64,
    /// `--teacher` and its settings (runs from before it, or without: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distill: Option<Distillation>,
    /// `--groups` and `--group-cap` (runs from before them, or without: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub balance: Option<Balance>,
}

/// One line of `metrics.jsonl`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpochMetrics {
    pub epoch: usize,
    pub step: u64,
    pub train_loss: f64,
    pub train_accuracy: f64,
    pub val_loss: Option<f64>,
    pub val_accuracy: Option<f64>,
    /// Wall time of the epoch, validation and checkpoints included.
    pub seconds: f64,
    /// Training meshes per second (forward + backward + update, validation excluded).
    pub meshes_per_second: f64,
}

pub(crate) fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::input(path, format!("not valid: {e}")))
}

/// Lines of `metrics.jsonl` up to and including `epoch` (later ones belong to an epoch whose
/// checkpoint was never written).
pub(crate) fn read_history(path: &Path, epoch: usize) -> Result<Vec<EpochMetrics>> {
    if epoch == 0 || !path.exists() {
        return Ok(Vec::new());
    }
    let mut out = parse_history(path)?;
    out.retain(|m| m.epoch <= epoch);
    Ok(out)
}

/// Every line of a `metrics.jsonl`; a malformed line is an error naming it.
pub fn parse_history(path: &Path) -> Result<Vec<EpochMetrics>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, line)| {
            serde_json::from_str(line)
                .map_err(|e| Error::input(path, format!("line {}: {e}", i + 1)))
        })
        .collect()
}

pub(crate) fn write_history(path: &Path, history: &[EpochMetrics]) -> Result<()> {
    let mut text = String::new();
    for m in history {
        text.push_str(&serde_json::to_string(m).map_err(|e| Error::input(path, e))?);
        text.push('\n');
    }
    crate::atomic::write_bytes(path, text.as_bytes())
}
