//! Distillation (Hinton et al., 2015): a trained model's class probabilities on the training
//! meshes become a second target of the loss, e.g. to carry what a model too large to ship
//! learnt into a small one. They are computed once, before the first epoch, on the meshes as
//! stored: augmentation moves vertices but never renumbers faces, so a face's target holds
//! under every draw, and a step pays for no teacher forward pass.

use crate::bundle::Bundle;
use crate::checkpoint::LoadedModel;
use crate::data::Sample;
use crate::error::{Error, Result};
use crate::parallel::Workers;
use crate::views::{mean_logits, Views};
use candle_core::{Device, Tensor};

/// Weight of the teacher's term in the loss when --distill is not given.
pub const DEFAULT_WEIGHT: f64 = 0.5;
/// Temperature of the teacher's term when --distill-temperature is not given.
pub const DEFAULT_TEMPERATURE: f64 = 2.0;
/// Meshes per teacher forward pass.
const TEACHER_MICRO: usize = 2;

/// What `met train --teacher` asks for; kept in state.json so --resume rebuilds the targets.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Distillation {
    /// The teacher as given to --teacher: a built-in model's name, a model directory or a
    /// run folder.
    pub teacher: String,
    /// Share of the loss that is the teacher's term (the labels' term gets 1 - weight).
    pub weight: f64,
    /// Temperature T of both softmaxes of the teacher's term.
    pub temperature: f64,
}

/// The teacher's targets of each training mesh.
pub struct Teacher {
    pub settings: Distillation,
    /// soft[i]: [N, C], the teacher's probabilities at the temperature on mesh i of the run's
    /// samples; None for the meshes not trained on.
    soft: Vec<Option<Tensor>>,
}

impl Teacher {
    /// Run `loaded` (the teacher named by `settings`) in eval mode over `samples[i]` for each
    /// `i` of `train_idx`. Refuses a teacher of other classes or input features.
    pub fn label(
        settings: Distillation,
        loaded: &LoadedModel,
        classes: &[String],
        samples: &[Sample],
        train_idx: &[usize],
        device: &Device,
        workers: &Workers,
    ) -> Result<Self> {
        let origin = &loaded.origin;
        if loaded.info.classes.len() != classes.len() {
            return Err(Error::invalid(format!(
                "--teacher {origin}: {} classes, the data {}",
                loaded.info.classes.len(),
                classes.len()
            )));
        }
        for &i in train_idx {
            loaded
                .info
                .check_fits(&samples[i].bundle, &samples[i].path)?;
        }
        let chunks: Vec<&[usize]> = train_idx.chunks(TEACHER_MICRO).collect();
        let mut soft = vec![None; samples.len()];
        let temperature = settings.temperature;
        workers.ordered(
            chunks.len(),
            |c| {
                let chunk: Vec<&Bundle> = chunks[c].iter().map(|&i| &samples[i].bundle).collect();
                let logits = mean_logits(
                    &loaded.members,
                    &chunk,
                    loaded.info.attention,
                    Views::default(),
                    device,
                )?;
                Ok(candle_nn::ops::softmax_last_dim(&(logits / temperature)?)?)
            },
            |c, probs: Tensor| {
                for (j, &i) in chunks[c].iter().enumerate() {
                    soft[i] = Some(probs.get(j)?);
                }
                Ok(())
            },
        )?;
        Ok(Self { settings, soft })
    }

    /// soft: [B, N, C], the targets of the samples `ids` (all trained on, same N).
    pub fn targets(&self, ids: &[usize]) -> Result<Tensor> {
        let rows = ids
            .iter()
            .map(|&i| {
                self.soft.get(i).cloned().flatten().ok_or_else(|| {
                    Error::invalid(format!("mesh {i} has no teacher targets (not trained on)"))
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Tensor::stack(&rows, 0)?)
    }
}
