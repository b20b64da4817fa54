//! Weight averaging of the checkpoints of one run (stochastic weight averaging, Izmailov et
//! al. 2018): the mean of the models of several epochs of a run usually labels unseen shapes
//! better than any one of them, whose validation score swings by points from epoch to epoch
//! while the learning rate is still high. The models must come from one run: the mean of two
//! independently trained models is not a model of either.

use crate::checkpoint::{self, ModelInfo};
use crate::error::{Error, Result};
use candle_core::{Device, Tensor};
use std::path::{Path, PathBuf};

/// The element-wise mean of the weights of the model directories `dirs` (same model config,
/// classes and checkpoint keys), summed in f64 so the order of the inputs barely matters.
/// The config (class names, prep settings, `class_area`, ...) is the first model's.
pub fn average(dirs: &[PathBuf]) -> Result<(ModelInfo, Vec<(String, Tensor)>)> {
    let first = dirs
        .first()
        .ok_or_else(|| Error::invalid("no model directories to average"))?;
    let info = checkpoint::read_info(first)?;
    let mut keys: Vec<String> = Vec::new();
    let mut sums: Vec<(Vec<usize>, Vec<f64>)> = Vec::new();
    for dir in dirs {
        let other = checkpoint::read_info(dir)?;
        if other.model != info.model || other.classes != info.classes {
            return Err(Error::input(
                dir.join(checkpoint::CONFIG_FILE),
                format!(
                    "model config or classes differ from {}'s: only checkpoints of one run can be averaged",
                    first.display()
                ),
            ));
        }
        let path = dir.join(checkpoint::WEIGHTS_FILE);
        let mut tensors = checkpoint::read_tensors(&path, &Device::Cpu)?;
        if keys.is_empty() {
            keys = tensors.keys().cloned().collect();
            keys.sort();
            sums = keys
                .iter()
                .map(|k| {
                    (
                        tensors[k].dims().to_vec(),
                        vec![0.0; tensors[k].elem_count()],
                    )
                })
                .collect();
        }
        if tensors.len() != keys.len() {
            return Err(Error::input(
                &path,
                "holds other tensors than the first model's",
            ));
        }
        for (key, (shape, sum)) in keys.iter().zip(sums.iter_mut()) {
            let t = tensors
                .remove(key)
                .filter(|t| t.dims() == shape.as_slice())
                .ok_or_else(|| {
                    Error::input(&path, format!("tensor `{key}` missing or of another shape"))
                })?;
            let values = t
                .flatten_all()
                .and_then(|t| t.to_vec1::<f32>())
                .map_err(|e| Error::input(&path, format!("cannot read tensor `{key}`: {e}")))?;
            for (s, v) in sum.iter_mut().zip(values) {
                *s += f64::from(v);
            }
        }
    }
    let n = dirs.len() as f64;
    let tensors = keys
        .into_iter()
        .zip(sums)
        .map(|(key, (shape, sum))| {
            let mean: Vec<f32> = sum.iter().map(|s| (s / n) as f32).collect();
            Tensor::from_vec(mean, shape, &Device::Cpu)
                .map(|t| (key, t))
                .map_err(|e| Error::invalid(e.to_string()))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((info, tensors))
}

/// Write the mean of `dirs` as the model directory `out` (replaced as a whole), refusing to
/// write over one of its inputs.
pub fn write_average(dirs: &[PathBuf], out: &Path) -> Result<()> {
    for dir in dirs {
        if same_path(dir, out) {
            return Err(Error::input(
                out,
                "is one of the models being averaged; choose another --out",
            ));
        }
    }
    let (info, tensors) = average(dirs)?;
    let weights = checkpoint::model_bytes(&info, &tensors)?;
    checkpoint::write_dir(out, |d| checkpoint::write_model_bytes(d, &info, &weights))
}

fn same_path(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Attention, Config};
    use crate::prep::PrepSettings;

    /// A one-layer model directory at `dir` whose every weight is its init plus `offset`.
    fn model_dir(dir: &Path, layers: usize, offset: f64) -> Vec<(String, Vec<f32>)> {
        let mut cfg = Config::small(14, 2);
        cfg.layers = layers;
        let info = ModelInfo::new(
            cfg,
            PrepSettings::default(),
            vec!["a".into(), "b".into()],
            Attention::Compact,
        );
        let tensors = checkpoint::testing::write_offset_model(dir, &info, offset);
        let mut values: Vec<(String, Vec<f32>)> = tensors
            .into_iter()
            .map(|(k, t)| (k, t.flatten_all().unwrap().to_vec1().unwrap()))
            .collect();
        values.sort_by(|a, b| a.0.cmp(&b.0));
        values
    }

    #[test]
    fn the_mean_of_two_checkpoints_is_their_element_wise_mean() {
        let tmp = tempfile::tempdir().unwrap();
        let (a, b, out) = (
            tmp.path().join("a"),
            tmp.path().join("b"),
            tmp.path().join("mean"),
        );
        let wa = model_dir(&a, 1, 0.0);
        let wb = model_dir(&b, 1, 0.5);
        write_average(&[a.clone(), b.clone()], &out).unwrap();
        let got =
            checkpoint::read_tensors(&out.join(checkpoint::WEIGHTS_FILE), &Device::Cpu).unwrap();
        assert_eq!(got.len(), wa.len());
        for ((key, va), (_, vb)) in wa.iter().zip(&wb) {
            let g: Vec<f32> = got[key].flatten_all().unwrap().to_vec1().unwrap();
            for ((g, x), y) in g.iter().zip(va).zip(vb) {
                assert!(
                    (g - (x + y) / 2.0).abs() <= 1e-6,
                    "{key}: {g} vs mean of {x}, {y}"
                );
            }
        }
        // The average loads as a model, with the first model's config.
        let loaded = checkpoint::load(&out, &Device::Cpu).unwrap();
        assert_eq!(loaded.info, checkpoint::read_info(&a).unwrap());
    }

    #[test]
    fn models_of_other_configs_and_an_input_as_output_are_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
        model_dir(&a, 1, 0.0);
        model_dir(&b, 2, 0.0);
        let e = write_average(&[a.clone(), b.clone()], &tmp.path().join("m"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("b/config.json") && e.contains("one run"), "{e}");
        let e = write_average(std::slice::from_ref(&a), &a)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is one of the models being averaged"), "{e}");
        assert!(write_average(&[], &tmp.path().join("m")).is_err());
    }
}
