//! `met train --groups FILE [--group-cap N]`: draw the training meshes so that a group of many
//! meshes (one person's scans in many poses, one animation sequence) does not outweigh the
//! others. A group of s training meshes counts as min(s, N) meshes: each of its meshes is
//! drawn with weight min(s, N) / s. An epoch is then as many weighted draws, with
//! replacement, as there are training meshes (its steps and schedule stay as without).
//! A mesh drawn twice into one batch gets the same augmentation and dropout there both times
//! (train::step seeds them by run seed, epoch, step and mesh); across batches the draws differ.

use crate::error::{Error, Result};
use rand::distr::weighted::WeightedIndex;
use rand::distr::Distribution;
use rand::seq::SliceRandom;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// The default `--group-cap`: each group counts as one mesh (every group equally often).
pub const DEFAULT_GROUP_CAP: usize = 1;

/// The grouping a run was started with; `state.json` keeps it, so `--resume` draws alike.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Balance {
    /// A group counts as at most this many meshes.
    pub cap: usize,
    /// Group of each mesh by its source (as in the manifest, e.g. `train/faust__tr_reg_000.obj`);
    /// a training mesh not listed is a group of its own.
    pub groups: BTreeMap<String, String>,
}

impl Balance {
    /// `path`: a JSON object of source -> group name. Refuses a cap of 0 and a file none of
    /// whose sources is a training mesh (`training`), which would balance nothing.
    pub fn read(path: &Path, cap: usize, training: &[&str]) -> Result<Self> {
        if cap == 0 {
            return Err(Error::invalid("--group-cap must be at least 1"));
        }
        let bytes = crate::atomic::read_limited(path, crate::atomic::MAX_JSON_BYTES)?;
        let groups: BTreeMap<String, String> = serde_json::from_slice(&bytes).map_err(|e| {
            Error::input(
                path,
                format!("not a JSON object of mesh source -> group name: {e}"),
            )
        })?;
        if !training.iter().any(|s| groups.contains_key(*s)) {
            let example = training.first().copied().unwrap_or("train/<mesh>.obj");
            return Err(Error::input(
                path,
                format!(
                    "names none of the {} training meshes (sources look like `{example}`)",
                    training.len()
                ),
            ));
        }
        Ok(Self { cap, groups })
    }

    /// How many groups `sources` (the training meshes) fall into.
    pub fn group_count(&self, sources: &[&str]) -> usize {
        let groups: std::collections::HashSet<&str> =
            sources.iter().map(|s| self.group(s)).collect();
        groups.len()
    }

    fn group<'s>(&'s self, source: &'s str) -> &'s str {
        self.groups.get(source).map_or(source, String::as_str)
    }

    /// The draw weight of each of `sources` (the training meshes): min(s, cap) / s, s the
    /// number of them in its group.
    pub fn weights(&self, sources: &[&str]) -> Vec<f64> {
        let mut sizes: HashMap<&str, usize> = HashMap::new();
        for s in sources {
            *sizes.entry(self.group(s)).or_default() += 1;
        }
        sources
            .iter()
            .map(|s| {
                let n = sizes[self.group(s)];
                n.min(self.cap) as f64 / n as f64
            })
            .collect()
    }

    /// The weighted draw of a position of `sources` (the training meshes), by [`Self::weights`].
    pub fn draws(&self, sources: &[&str]) -> Result<WeightedIndex<f64>> {
        WeightedIndex::new(self.weights(sources))
            .map_err(|e| Error::invalid(format!("training-mesh weights: {e}")))
    }
}

/// The run's grouping: `--groups FILE` (read against the training meshes' `sources`) with
/// `--group-cap`, or with --resume (`resumed`: the run's grouping, if any) the run's own, which
/// the flags may repeat but not change.
pub fn resolve(
    groups: Option<&Path>,
    group_cap: Option<usize>,
    resumed: Option<Option<&Balance>>,
    sources: &[&str],
) -> Result<Option<Balance>> {
    let run_cap = resumed.flatten().map(|b| b.cap);
    let cap = group_cap.or(run_cap);
    let asked = groups
        .map(|path| Balance::read(path, cap.unwrap_or(DEFAULT_GROUP_CAP), sources))
        .transpose()?;
    let Some(run) = resumed else {
        return Ok(asked);
    };
    let changed =
        asked.as_ref().is_some_and(|a| Some(a) != run) || (group_cap.is_some() && cap != run_cap);
    if changed {
        return Err(Error::invalid(
            "--resume continues with the run's own --groups and --group-cap; drop the flags, \
             or start a new run in another --out",
        ));
    }
    Ok(run.cloned())
}

/// One epoch's order of the training meshes `train_idx`: shuffled, or with `draws` (of a
/// position of `train_idx`, [`Balance::draws`]), `train_idx.len()` draws with replacement.
pub fn epoch_order(
    train_idx: &[usize],
    draws: Option<&WeightedIndex<f64>>,
    rng: &mut impl rand::Rng,
) -> Vec<usize> {
    let Some(draws) = draws else {
        let mut order = train_idx.to_vec();
        order.shuffle(rng);
        return order;
    };
    (0..train_idx.len())
        .map(|_| train_idx[draws.sample(rng)])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn balance(cap: usize, pairs: &[(&str, &str)]) -> Balance {
        let groups = pairs
            .iter()
            .map(|(s, g)| (s.to_string(), g.to_string()))
            .collect();
        Balance { cap, groups }
    }

    #[test]
    fn a_group_counts_as_at_most_cap_meshes_and_unlisted_meshes_stand_alone() {
        // Group a: 4 meshes, group b: 2, mesh e unlisted.
        let b = balance(
            2,
            &[
                ("a1", "a"),
                ("a2", "a"),
                ("a3", "a"),
                ("a4", "a"),
                ("b1", "b"),
                ("b2", "b"),
            ],
        );
        let w = b.weights(&["a1", "a2", "a3", "a4", "b1", "b2", "e"]);
        assert_eq!(w, vec![0.5, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0]);
        let w1 = balance(
            1,
            &b.groups
                .iter()
                .map(|(s, g)| (s.as_str(), g.as_str()))
                .collect::<Vec<_>>(),
        )
        .weights(&["a1", "a2", "a3", "a4", "b1", "b2", "e"]);
        assert_eq!(w1, vec![0.25, 0.25, 0.25, 0.25, 0.5, 0.5, 1.0]);
    }

    #[test]
    fn weighted_epochs_draw_each_group_in_proportion_to_its_weight() {
        let idx: Vec<usize> = (10..18).collect();
        // Six meshes of one group at weight 1/6 each, two alone at 1: shares 1/3, 1/3, 1/3.
        let w = [
            1.0 / 6.0,
            1.0 / 6.0,
            1.0 / 6.0,
            1.0 / 6.0,
            1.0 / 6.0,
            1.0 / 6.0,
            1.0,
            1.0,
        ];
        let draws = WeightedIndex::new(w).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut counts = [0usize; 3];
        for _ in 0..3000 {
            let order = epoch_order(&idx, Some(&draws), &mut rng);
            assert_eq!(order.len(), idx.len());
            for i in order {
                counts[match i {
                    16 => 1,
                    17 => 2,
                    _ => 0,
                }] += 1;
            }
        }
        let total = (3000 * idx.len()) as f64;
        for c in counts {
            assert!((c as f64 / total - 1.0 / 3.0).abs() < 0.01, "{counts:?}");
        }
    }

    #[test]
    fn without_weights_an_epoch_is_a_shuffle_as_before() {
        let idx: Vec<usize> = (0..20).collect();
        let mut a = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut b = a.clone();
        let mut expected = idx.clone();
        expected.shuffle(&mut b);
        assert_eq!(epoch_order(&idx, None, &mut a), expected);
    }

    #[test]
    fn a_file_that_names_no_training_mesh_or_a_zero_cap_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("groups.json");
        std::fs::write(&path, r#"{"train/x.obj": "p"}"#).unwrap();
        let err = Balance::read(&path, 1, &["train/y.obj"])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("groups.json") && err.contains("names none"),
            "{err}"
        );
        assert!(Balance::read(&path, 0, &["train/x.obj"]).is_err());
        std::fs::write(&path, r#"["train/x.obj"]"#).unwrap();
        let err = Balance::read(&path, 1, &["train/x.obj"])
            .unwrap_err()
            .to_string();
        assert!(err.contains("JSON object"), "{err}");
        std::fs::write(&path, r#"{"train/x.obj": "p"}"#).unwrap();
        let b = Balance::read(&path, 3, &["train/x.obj"]).unwrap();
        assert_eq!((b.cap, b.groups.len()), (3, 1));
    }
}
