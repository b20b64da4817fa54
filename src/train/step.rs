//! One optimiser step's gradients, mesh-parallel: the micro-batches of a batch run forward and
//! backward on the workers (parallel.rs), each with its own augmentation and dropout streams
//! seeded from (run seed, epoch, step, mesh), and their gradients are summed in micro-batch
//! order. A step therefore gives the same numbers whatever `--jobs` is and whatever else runs.

use super::optim::GradAccumulator;
use super::teacher::Teacher;
use crate::augment::{augment, AugmentSettings};
use crate::bundle::Bundle;
use crate::data;
use crate::error::Result;
use crate::model::{Attention, Batch, DropoutRng, MeT};
use crate::parallel::Workers;
use candle_core::{Device, Tensor, Var};
use rand::SeedableRng;

/// Everything a step needs besides its meshes.
pub struct Step<'a> {
    pub model: &'a MeT,
    pub vars: &'a [Var],
    pub attention: Attention,
    pub device: &'a Device,
    pub workers: &'a Workers,
    /// Meshes per forward pass.
    pub micro: usize,
    pub augment: Option<&'a AugmentSettings>,
    /// Run seed: with the epoch, the step and the mesh it fixes every random draw.
    pub seed: u64,
    pub epoch: usize,
    /// Label smoothing of the loss (0: none).
    pub label_smoothing: f64,
    /// Distillation targets of the training meshes (`ids` index them).
    pub teacher: Option<&'a Teacher>,
}

/// Summed gradients of one batch, and what the epoch's metrics need.
pub struct StepOutput {
    /// Gradient of each of `Step::vars` (None where no mesh reached the variable).
    pub grads: GradAccumulator,
    /// Sum of the per-mesh losses.
    pub loss_sum: f64,
    /// Meshes with labelled faces (of positive area).
    pub loss_meshes: usize,
    /// predicted: [N] argmax per row of every mesh of the batch, in batch order.
    pub predicted: Vec<Vec<u32>>,
    /// The first non-finite micro-batch loss and the batch positions of its meshes; the
    /// gradients are then incomplete and must not be applied.
    pub bad_loss: Option<(f64, Vec<usize>)>,
}

/// One micro-batch's share of a step.
struct MicroOutput {
    grads: Vec<Option<Tensor>>,
    loss: f64,
    meshes: usize,
    predicted: Vec<Vec<u32>>,
}

/// What the random draws of a mesh are for.
#[derive(Clone, Copy)]
enum Draw {
    Augment = 1,
    Dropout = 2,
}

impl Step<'_> {
    /// Gradients of the mean loss over the labelled meshes of `batch` (bundles as stored;
    /// `ids[j]`, a stable number of `batch[j]` such as its index in the split, seeds its
    /// draws). `step` is the optimiser step the gradients are for.
    pub fn gradients(&self, batch: &[&Bundle], ids: &[usize], step: u64) -> Result<StepOutput> {
        let labelled = batch.iter().filter(|b| b.has_labels()).count().max(1);
        let micro = self.micro.max(1);
        let units: Vec<usize> = (0..batch.len()).step_by(micro).collect();
        let mut out = StepOutput {
            grads: GradAccumulator::new(self.vars.len()),
            loss_sum: 0.0,
            loss_meshes: 0,
            predicted: Vec::with_capacity(batch.len()),
            bad_loss: None,
        };
        let range = |u: usize| units[u]..(units[u] + micro).min(batch.len());
        self.workers.ordered(
            units.len(),
            |u| {
                let r = range(u);
                self.micro_step(&batch[r.clone()], &ids[r], step, labelled)
            },
            |u, m| {
                if out.bad_loss.is_some() {
                    return Ok(());
                }
                if !m.loss.is_finite() {
                    out.bad_loss = Some((m.loss, range(u).collect()));
                    return Ok(());
                }
                out.grads.add(self.vars, m.grads)?;
                out.loss_sum += m.loss;
                out.loss_meshes += m.meshes;
                out.predicted.extend(m.predicted);
                Ok(())
            },
        )?;
        Ok(out)
    }

    /// Forward and backward of one micro-batch; the loss is divided by the batch's
    /// `labelled` meshes so that the summed gradients are those of the batch mean.
    fn micro_step(
        &self,
        meshes: &[&Bundle],
        ids: &[usize],
        step: u64,
        labelled: usize,
    ) -> Result<MicroOutput> {
        let augmented: Vec<Bundle>;
        let refs: Vec<&Bundle> = match self.augment {
            Some(s) => {
                augmented = meshes
                    .iter()
                    .zip(ids)
                    .map(|(&b, &id)| {
                        let mut b = b.clone();
                        let seed = self.mesh_seed(step, id, Draw::Augment);
                        augment(&mut b, s, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
                        b
                    })
                    .collect();
                augmented.iter().collect()
            }
            None => meshes.to_vec(),
        };
        let input = Batch::from_bundles(&refs, self.device)?;
        let targets = data::targets(&refs, self.device)?;
        let seeds: Vec<u64> = ids
            .iter()
            .map(|&id| self.mesh_seed(step, id, Draw::Dropout))
            .collect();
        let rng = DropoutRng::per_mesh(&seeds);
        let logits = self
            .model
            .forward_with(&input, self.attention, Some(&rng))?;
        let loss = self.loss(&logits, &targets, ids)?;
        let value = loss.to_scalar::<f32>()? as f64;
        let predicted = data::argmax_rows(&logits)?;
        if !value.is_finite() {
            return Ok(MicroOutput {
                grads: Vec::new(),
                loss: value,
                meshes: 0,
                predicted,
            });
        }
        let store = (loss / labelled as f64)?.backward()?;
        // Keep the variables' gradients only: dropping the store frees the others now.
        let grads = self
            .vars
            .iter()
            .map(|v| store.get(v.as_tensor()).map(Tensor::detach))
            .collect();
        Ok(MicroOutput {
            grads,
            loss: value,
            meshes: targets.meshes,
            predicted,
        })
    }

    /// loss: [] summed over the micro-batch's meshes: the labels' term (smoothed by
    /// `label_smoothing`), mixed with the teacher's by its weight when there is one.
    /// logits: [B, N, C]
    fn loss(&self, logits: &Tensor, targets: &data::Targets, ids: &[usize]) -> Result<Tensor> {
        let labels = data::smoothed_cross_entropy(logits, targets, self.label_smoothing)?;
        let Some(teacher) = self.teacher else {
            return Ok(labels.sum_all()?);
        };
        let d = &teacher.settings;
        let soft = teacher.targets(ids)?;
        let taught = data::soft_cross_entropy(logits, &soft, &targets.weights, d.temperature)?;
        Ok(((labels * (1.0 - d.weight))? + (taught * d.weight)?)?.sum_all()?)
    }

    /// Seed of one mesh's draws of one kind in one step.
    fn mesh_seed(&self, step: u64, id: usize, draw: Draw) -> u64 {
        [self.epoch as u64, step, id as u64, draw as u64]
            .iter()
            .fold(splitmix(self.seed), |h, &x| splitmix(h ^ x))
    }
}

/// SplitMix64's finaliser: a bijective mix of 64 bits (Steele et al., 2014).
fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
