//! Model directories: `config.json` (model config, prep settings, class names, attention) and
//! `model.safetensors` (weights under the checkpoint keys of DESIGN.md section 5). A training
//! checkpoint (`runs/NAME/last/`) adds `optimizer.safetensors` and `state.json`.
//!
//! A directory is replaced as a whole: its files are written into a fresh temporary directory
//! beside it, which is then renamed over the old one (the old one is parked as `.NAME.old` for
//! the instant between the two renames, and [`recover`] puts it back if a run died there).
//! A killed run therefore leaves the previous complete checkpoint, never a mix of two.

use crate::bundle::Bundle;
/// `--device` lives in its own module; re-exported here for the commands that load models.
pub use crate::device::DeviceArg;
use crate::error::{Error, Result};
use crate::limits::MAX_WEIGHTS_BYTES;
use crate::model::{Attention, Config, MeT};
use crate::prep::PrepSettings;
use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Value of the `format` key of `config.json`.
pub const FORMAT: &str = "met-model";
pub const VERSION: u32 = 1;
pub const CONFIG_FILE: &str = "config.json";
pub const WEIGHTS_FILE: &str = "model.safetensors";

/// `config.json` of a model directory.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModelInfo {
    /// Always "met-model".
    pub format: String,
    pub version: u32,
    pub model: Config,
    /// How `met predict` must prepare a new mesh (the settings the training data was made with).
    pub prep: PrepSettings,
    /// Class names, index = 0-based label.
    pub classes: Vec<String>,
    /// Attention the model was trained with; eval and predict use it unless told otherwise.
    pub attention: Attention,
    /// Each class's share of a training mesh's labelled area, averaged over the training
    /// split (written by `met train`): `--up auto` weighs it ([`crate::orient::up_score`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class_area: Option<Vec<f64>>,
}

impl ModelInfo {
    pub fn new(
        model: Config,
        prep: PrepSettings,
        classes: Vec<String>,
        attention: Attention,
    ) -> Self {
        Self {
            format: FORMAT.into(),
            version: VERSION,
            model,
            prep,
            classes,
            attention,
            class_area: None,
        }
    }

    /// The class shares `--up auto` weighs under `score` (none for confidence alone); refused
    /// for a model without them.
    pub fn up_shares(&self, score: crate::orient::UpScore) -> Result<Option<&[f64]>> {
        match (score, &self.class_area) {
            (crate::orient::UpScore::Confidence, _) => Ok(None),
            (crate::orient::UpScore::Shares, Some(s)) => Ok(Some(s)),
            (crate::orient::UpScore::Shares, None) => Err(Error::invalid(
                "--up-score shares: the model's config.json has no class_area (models trained \
                 before met train recorded it: add it with `cargo run --example class_area`)",
            )),
        }
    }

    /// The prep settings `met predict` prepares a new mesh with: the model's, with the vertex
    /// limit lowered to `max_clusters * lambda` where that is less, so that round(V / lambda)
    /// Ward clusters fit the cluster embedding (lambda 4 and 1200 vertices would give 300
    /// clusters for 256 rows): a large mesh is simplified a little further instead of refused.
    pub fn predict_prep(&self) -> PrepSettings {
        let mut prep = self.prep;
        let room = (self.model.max_clusters as f64 * prep.lambda).floor();
        if room < prep.max_vertices as f64 {
            prep.max_vertices = (room as usize).max(3);
        }
        prep
    }

    /// Refuse a bundle the model cannot run on, naming the bundle and the mismatch.
    pub fn check_fits(&self, bundle: &Bundle, path: &Path) -> Result<()> {
        let cfg = &self.model;
        let bad = |msg: String| Err(Error::input(path, msg));
        let m = &bundle.meta;
        let p = &self.prep;
        // The same width can hold other columns (16 eigenvectors and 16 signature entries
        // against 32 eigenvectors): the layout must be the model's too.
        if bundle.feature_dim() != cfg.in_dim || [m.eigenvectors, m.hks, m.sdf] != p.columns() {
            return bad(format!(
                "bundle has 12 + {} + {} + {} feature columns (eigenvectors, signature, shape \
                 diameter) but the model reads 12 + {} + {} + {} (in_dim {}; prepare the data \
                 again with the model's --eigenvectors, --hks and --sdf)",
                m.eigenvectors, m.hks, m.sdf, p.eigenvectors, p.hks, p.sdf, cfg.in_dim
            ));
        }
        // Clusters of another lambda are other cluster ids for the same faces: the model would
        // run, and label worse, with nothing to say why.
        if bundle.meta.lambda != self.prep.lambda {
            return bad(format!(
                "bundle was prepared with --lambda {} but the model with --lambda {} \
                 (prepare the data again with `met prep --lambda {}`)",
                bundle.meta.lambda, self.prep.lambda, self.prep.lambda
            ));
        }
        // Coordinates of another frame: the model would run, on shapes scaled unlike its own.
        if m.standardise != p.standardise {
            return bad(format!(
                "bundle was prepared with --standardise {} but the model with --standardise {} \
                 (prepare the data again with `met prep --standardise {}`)",
                m.standardise.name(),
                p.standardise.name(),
                p.standardise.name()
            ));
        }
        if bundle.meta.num_clusters > cfg.max_clusters {
            return bad(format!(
                "bundle has {} clusters but the model's cluster embedding holds {} (max_clusters)",
                bundle.meta.num_clusters, cfg.max_clusters
            ));
        }
        if let Some(&l) = bundle.labels.iter().find(|&&l| l >= cfg.num_classes as i64) {
            return bad(format!(
                "bundle has label {l} but the model has {} classes",
                cfg.num_classes
            ));
        }
        Ok(())
    }

    /// Refuse a prepared data set whose classes differ from the model's.
    pub fn check_classes(&self, classes: &[String], manifest: &Path) -> Result<()> {
        if classes.len() != self.model.num_classes {
            return Err(Error::input(
                manifest,
                format!(
                    "data set has {} classes ({}) but the model has {} ({})",
                    classes.len(),
                    classes.join(", "),
                    self.model.num_classes,
                    self.classes.join(", ")
                ),
            ));
        }
        Ok(())
    }

    /// Refuse data prepared with another signature basis than the model's. Bundles do not
    /// record the basis (their columns have the same shape whatever it is); only the manifest
    /// at `manifest`, whose settings are `settings`, says it.
    pub fn check_signature_basis(&self, settings: &PrepSettings, manifest: &Path) -> Result<()> {
        let (given, want) = (settings.signature_basis(), self.prep.signature_basis());
        if self.prep.hks > 0 && given != want {
            return Err(Error::input(
                manifest,
                format!(
                    "data was prepared with a signature over {given} eigenpairs but the model \
                     with {want} (prepare the data again with `met prep --hks-basis {want}`)"
                ),
            ));
        }
        Ok(())
    }
}

/// A model loaded for inference: plain tensors, no `Var`s, so forward passes record no graph.
pub struct LoadedModel {
    pub info: ModelInfo,
    /// One model, or an ensemble's members ([`crate::ensemble`]), whose class probabilities
    /// are averaged.
    pub members: Vec<MeT>,
    /// Where the model came from: its directory, or `built-in model NAME`.
    pub origin: String,
}

/// Put back a directory parked by an interrupted [`write_dir`].
pub fn recover(dir: &Path) -> Result<()> {
    let old = parked(dir);
    if !dir.exists() && old.exists() {
        std::fs::rename(&old, dir).map_err(|e| Error::io(dir, e))?;
    }
    Ok(())
}

fn parked(dir: &Path) -> PathBuf {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "dir".into());
    dir.with_file_name(format!(".{name}.old"))
}

/// Replace the directory `dir` as a whole by what `fill` writes into the path it is given.
pub fn write_dir(dir: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
    recover(dir)?;
    let tmp = tempfile::Builder::new()
        .prefix(".met-tmp-")
        .tempdir_in(&parent)
        .map_err(|e| Error::io(&parent, e))?;
    fill(tmp.path())?;
    let old = parked(dir);
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
    }
    if dir.exists() {
        std::fs::rename(dir, &old).map_err(|e| Error::io(dir, e))?;
    }
    let tmp = tmp.keep();
    std::fs::rename(&tmp, dir).map_err(|e| Error::io(dir, e))?;
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
    }
    Ok(())
}

/// Serialise named tensors to safetensors bytes (sorted by name, so files are reproducible).
pub fn tensors_to_bytes(tensors: &[(String, Tensor)]) -> Result<Vec<u8>> {
    tensors_to_bytes_with(tensors, None)
}

/// [`tensors_to_bytes`] of any safetensors view (a [`Tensor`], or a
/// [`crate::quant::Stored`] tensor), with `metadata`.
pub fn tensors_to_bytes_with<'a, V>(
    tensors: &'a [(String, V)],
    metadata: Option<HashMap<String, String>>,
) -> Result<Vec<u8>>
where
    &'a V: safetensors::View,
{
    let mut sorted: Vec<&(String, V)> = tensors.iter().collect();
    sorted.sort_by(|a, b| a.0.cmp(&b.0));
    let views = sorted.iter().map(|(k, t)| (k.as_str(), t));
    safetensors::serialize(views, metadata)
        .map_err(|e| Error::invalid(format!("safetensors serialisation: {e}")))
}

/// The variables of `varmap` as detached tensors, by checkpoint key.
pub fn varmap_tensors(varmap: &VarMap) -> Vec<(String, Tensor)> {
    let data = varmap.data().lock().unwrap_or_else(|e| e.into_inner());
    data.iter()
        .map(|(k, v)| (k.clone(), v.as_tensor().detach()))
        .collect()
}

/// Write `config.json` and `model.safetensors` into `dir` (a directory being filled by
/// [`write_dir`]; each file is itself written atomically).
pub fn write_model_files(dir: &Path, info: &ModelInfo, varmap: &VarMap) -> Result<()> {
    write_model_bytes(dir, info, &model_bytes(info, &varmap_tensors(varmap))?)
}

/// The bytes of `model.safetensors` for weights held as named tensors (checkpoint keys),
/// with `info`'s model config in the metadata; serialised once, they can fill several
/// directories ([`write_model_bytes`]).
pub fn model_bytes(info: &ModelInfo, tensors: &[(String, Tensor)]) -> Result<Vec<u8>> {
    let config = serde_json::to_string(&info.model).map_err(|e| Error::invalid(e.to_string()))?;
    let metadata = HashMap::from([(CONFIG_KEY.to_string(), config)]);
    tensors_to_bytes_with(tensors, Some(metadata))
}

/// [`write_model_files`] for weights already serialised by [`model_bytes`].
pub fn write_model_bytes(dir: &Path, info: &ModelInfo, weights: &[u8]) -> Result<()> {
    crate::atomic::write_json(&dir.join(CONFIG_FILE), info)?;
    crate::atomic::write_bytes(&dir.join(WEIGHTS_FILE), weights)
}

/// The model directory `path` names: `path` itself when it holds `config.json`, else the
/// `best/` checkpoint of the run folder `path`.
pub fn resolve(path: &Path) -> Result<PathBuf> {
    if !path.exists() {
        return Err(Error::input(path, "model directory not found"));
    }
    if path.join(CONFIG_FILE).exists() {
        return Ok(path.to_path_buf());
    }
    let best = path.join("best");
    recover(&best)?;
    if best.join(CONFIG_FILE).exists() {
        return Ok(best);
    }
    Err(Error::input(
        path,
        format!("not a model directory: no {CONFIG_FILE} (nor best/{CONFIG_FILE})"),
    ))
}

/// Read `config.json` of a model directory (an input of the run from then on).
pub fn read_info(dir: &Path) -> Result<ModelInfo> {
    recover(dir)?;
    if !dir.is_dir() {
        return Err(Error::input(dir, "model directory not found"));
    }
    let path = dir.join(CONFIG_FILE);
    let bytes = crate::atomic::read_limited(&path, crate::atomic::MAX_JSON_BYTES)?;
    crate::atomic::note_input(&path);
    let text = std::str::from_utf8(&bytes)
        .map_err(|_| Error::input(&path, "not a valid met model config: not UTF-8 text"))?;
    parse_info(text, &path)
}

/// Parse and check the text of a model's `config.json`: format, version, class names, and the
/// model config and prep settings within their limits. `path` names the file in errors.
pub fn parse_info(text: &str, path: &Path) -> Result<ModelInfo> {
    let bad = |msg: String| Error::input(path, msg);
    let info: ModelInfo = serde_json::from_str(text).map_err(|e| {
        bad(format!(
            "not a valid met model config: {}",
            crate::error::one_line(e)
        ))
    })?;
    if info.format != FORMAT {
        return Err(bad(format!("format is not `{FORMAT}`")));
    }
    if info.version > VERSION {
        return Err(bad(format!(
            "model version {} is newer than this met",
            info.version
        )));
    }
    info.model.check().map_err(|e| bad(e.to_string()))?;
    info.prep
        .check()
        .map_err(|e| bad(format!("prep settings: {e}")))?;
    if info.classes.len() != info.model.num_classes {
        return Err(bad(format!(
            "{} class names for a model with {} classes",
            info.classes.len(),
            info.model.num_classes
        )));
    }
    if let Some(shares) = &info.class_area {
        let sum: f64 = shares.iter().sum();
        let fine = shares.len() == info.classes.len()
            && shares.iter().all(|x| (0.0..=1.0).contains(x))
            && (sum - 1.0).abs() < 1e-3;
        if !fine {
            return Err(bad(format!(
                "class_area must hold {} shares in [0, 1] summing to 1",
                info.classes.len()
            )));
        }
    }
    Ok(info)
}

/// Each class's share of a mesh's labelled area, averaged over `bundles` (`classes` shares;
/// `None` without a labelled face). The [`ModelInfo::class_area`] of a run.
pub fn class_area(bundles: &[&crate::bundle::Bundle], classes: usize) -> Option<Vec<f64>> {
    let mut mean = vec![0.0f64; classes];
    let mut meshes = 0usize;
    for b in bundles {
        let f = b.num_faces();
        if let Some(shares) = crate::orient::area_shares(&b.labels[..f], &b.area[..f], classes) {
            meshes += 1;
            for (m, x) in mean.iter_mut().zip(&shares) {
                *m += x;
            }
        }
    }
    (meshes > 0).then(|| mean.iter().map(|m| m / meshes as f64).collect())
}

/// Read a safetensors file (header first, at most [`MAX_WEIGHTS_BYTES`]) into named F32
/// tensors on `device`, with a clear error if it is not one.
pub fn read_tensors(path: &Path, device: &Device) -> Result<HashMap<String, Tensor>> {
    let bytes = crate::atomic::read_safetensors(path, MAX_WEIGHTS_BYTES, "safetensors file")?;
    crate::atomic::note_input(path);
    tensors_from_bytes(&bytes, path, device)
}

/// Named tensors of safetensors bytes, as F32; every one must be a float tensor (F32, F16 or
/// BF16) with finite values (NaN weights would label every face 0 without complaint), or a
/// Q8_0 tensor (I8 with its scales, [`crate::quant`]). `path` names the file in errors.
pub fn tensors_from_bytes(
    bytes: &[u8],
    path: &Path,
    device: &Device,
) -> Result<HashMap<String, Tensor>> {
    use crate::quant::SCALE_SUFFIX;
    use safetensors::Dtype as D;
    let bad = |msg: String| Error::input(path, msg);
    let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| {
        bad(format!(
            "not a valid safetensors file: {}",
            crate::error::one_line(e)
        ))
    })?;
    let views: HashMap<String, safetensors::tensor::TensorView> =
        st.tensors().into_iter().collect();
    let float = |name: &str, view: &safetensors::tensor::TensorView| -> Result<Tensor> {
        let dtype = match view.dtype() {
            D::F32 => DType::F32,
            D::F16 => DType::F16,
            D::BF16 => DType::BF16,
            other => {
                return Err(bad(format!(
                    "tensor `{name}` is {other:?}, not a float tensor"
                )))
            }
        };
        Tensor::from_raw_buffer(view.data(), dtype, view.shape(), &Device::Cpu)
            .map_err(|e| bad(format!("cannot read tensor `{name}`: {e}")))
    };
    let mut out = HashMap::new();
    for (name, view) in &views {
        let t = if view.dtype() == D::I8 {
            let scale_name = format!("{name}{SCALE_SUFFIX}");
            let Some(scales) = views.get(&scale_name) else {
                return Err(bad(format!(
                    "tensor `{name}` is I8 without its scales `{scale_name}`"
                )));
            };
            let scales = float(&scale_name, scales)?;
            crate::quant::dequantize(view.data(), view.shape(), &scales, name, path)?
        } else if let Some(of) = name.strip_suffix(SCALE_SUFFIX) {
            if views.get(of).map(|v| v.dtype()) != Some(D::I8) {
                return Err(bad(format!("tensor `{name}` scales no I8 tensor `{of}`")));
            }
            continue;
        } else {
            float(name, view)?
        };
        let read = |e: candle_core::Error| bad(format!("cannot read tensor `{name}`: {e}"));
        // Checked on the host, before it goes to `device`.
        let t = t.to_dtype(DType::F32).map_err(read)?;
        let values = t
            .flatten_all()
            .and_then(|t| t.to_vec1::<f32>())
            .map_err(read)?;
        if values.iter().any(|x| !x.is_finite()) {
            return Err(bad(format!("tensor `{name}` holds NaN or infinite values")));
        }
        let t = t.to_device(device).map_err(read)?;
        out.insert(name.clone(), t);
    }
    Ok(out)
}

/// Load a model directory (or a run folder's `best/`, see [`resolve`]) for inference.
pub fn load(path: &Path, device: &Device) -> Result<LoadedModel> {
    let dir = resolve(path)?;
    let info = read_info(&dir)?;
    let weights = dir.join(WEIGHTS_FILE);
    let bytes = crate::atomic::read_safetensors(&weights, MAX_WEIGHTS_BYTES, "safetensors file")?;
    crate::atomic::note_input(&weights);
    model_from_bytes(info, &bytes, &weights, dir.display().to_string(), device)
}

/// The model of `config.json` (`info`) with the weights of `model.safetensors` (`bytes`):
/// checks the config the weights were saved with, if they say ([`CONFIG_KEY`]), then
/// [`tensors_from_bytes`] and [`from_tensors`]. `path` names the weights file in errors.
pub fn model_from_bytes(
    info: ModelInfo,
    bytes: &[u8],
    path: &Path,
    origin: String,
    device: &Device,
) -> Result<LoadedModel> {
    check_saved_config(&info, bytes, path)?;
    let tensors = tensors_from_bytes(bytes, path, device)?;
    from_tensors(info, tensors, path, origin, device)
}

/// Metadata key of `model.safetensors` holding the model config (JSON) the weights were
/// trained with: fields that do not change any tensor's shape (`heads`) can only be checked
/// against it. Files written before it existed have none and are taken as they are.
pub const CONFIG_KEY: &str = "met_model_config";

fn check_saved_config(info: &ModelInfo, bytes: &[u8], path: &Path) -> Result<()> {
    let bad = |msg: String| Error::input(path, msg);
    let (_, header) = safetensors::SafeTensors::read_metadata(bytes).map_err(|e| {
        bad(format!(
            "not a valid safetensors file: {}",
            crate::error::one_line(e)
        ))
    })?;
    let Some(saved) = header.metadata().as_ref().and_then(|m| m.get(CONFIG_KEY)) else {
        return Ok(());
    };
    // Through `Config` and back, so that a field added since the file was written
    // (`skip_columns`) reads as its default, as it does in config.json.
    let saved: crate::model::Config = serde_json::from_str(saved)
        .map_err(|_| bad(format!("metadata `{CONFIG_KEY}` is not a model config")))?;
    let saved = serde_json::to_value(&saved).map_err(|e| bad(e.to_string()))?;
    let given = serde_json::to_value(&info.model).map_err(|e| bad(e.to_string()))?;
    if let Some(obj) = given.as_object() {
        // Dropout only acts in training: a changed value is no mismatch for inference.
        for (k, v) in obj.iter().filter(|(k, _)| *k != "dropout") {
            if saved.get(k) != Some(v) {
                let was = saved
                    .get(k)
                    .map_or("nothing".to_string(), |s| s.to_string());
                return Err(bad(format!(
                    "the weights were trained with {k} {was}, but config.json says {v}; \
                     config and weights do not belong together"
                )));
            }
        }
    }
    Ok(())
}

/// Parse a whole model directory from the bytes of its two files (what [`load`] reads; the
/// fuzz target's entry point). `dir` names the directory in errors.
pub fn from_bytes(
    config: &[u8],
    weights: &[u8],
    dir: &Path,
    device: &Device,
) -> Result<LoadedModel> {
    let path = dir.join(CONFIG_FILE);
    let text = std::str::from_utf8(config)
        .map_err(|_| Error::input(&path, "not a valid met model config: not UTF-8 text"))?;
    let info = parse_info(text, &path)?;
    let weights_path = dir.join(WEIGHTS_FILE);
    model_from_bytes(
        info,
        weights,
        &weights_path,
        dir.display().to_string(),
        device,
    )
}

/// A model for inference from its config and weights (any float dtype; computed in f32).
/// Each tensor the model asks for must be there with its shape, and each one there must be
/// asked for (weights for 4 layers under a config of 2 would otherwise run 2 of them and say
/// nothing). `path` names the weights in errors; `origin` says where the model came from.
pub fn from_tensors(
    info: ModelInfo,
    tensors: HashMap<String, Tensor>,
    path: &Path,
    origin: String,
    device: &Device,
) -> Result<LoadedModel> {
    let tensors = tensors
        .into_iter()
        .map(|(k, t)| Ok((k, t.to_dtype(DType::F32)?)))
        .collect::<Result<HashMap<_, _>>>()?;
    let names: Vec<String> = tensors.keys().cloned().collect();
    let backend = Recording {
        tensors,
        used: Default::default(),
    };
    let used = backend.used.clone();
    let vb = VarBuilder::from_backend(Box::new(backend), DType::F32, device.clone());
    let model = MeT::new(&info.model, vb).map_err(|e| {
        Error::input(
            path,
            format!("weights do not fit config.json: {}", Error::from(e)),
        )
    })?;
    let used = used.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(extra) = names.iter().find(|n| !used.contains(*n)) {
        return Err(Error::input(
            path,
            format!(
                "tensor `{extra}` is not part of the model config.json describes ({} layers, \
                 d_t {}, d_p {}); config and weights do not belong together",
                info.model.layers, info.model.d_t, info.model.d_p
            ),
        ));
    }
    drop(used);
    Ok(LoadedModel {
        info,
        members: vec![model],
        origin,
    })
}

/// A tensor store that records which names the model asked for.
struct Recording {
    tensors: HashMap<String, Tensor>,
    used: std::sync::Arc<std::sync::Mutex<std::collections::HashSet<String>>>,
}

impl candle_nn::var_builder::SimpleBackend for Recording {
    fn get(
        &self,
        s: candle_core::Shape,
        name: &str,
        h: candle_nn::Init,
        dtype: DType,
        dev: &Device,
    ) -> candle_core::Result<Tensor> {
        self.used
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(name.to_string());
        candle_nn::var_builder::SimpleBackend::get(&self.tensors, s, name, h, dtype, dev)
    }

    fn get_unchecked(&self, name: &str, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        self.used
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(name.to_string());
        self.tensors.get_unchecked(name, dtype, dev)
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.tensors.contains_key(name)
    }
}

/// Overwrite the variables of `varmap` (already created by `MeT::new`) with saved tensors;
/// every variable must be present with its shape. `path` names the file in errors.
pub fn assign_varmap(
    varmap: &VarMap,
    tensors: &HashMap<String, Tensor>,
    path: &Path,
) -> Result<()> {
    let data = varmap.data().lock().unwrap_or_else(|e| e.into_inner());
    for (name, var) in data.iter() {
        let t = tensors
            .get(name)
            .ok_or_else(|| Error::input(path, format!("tensor `{name}` missing")))?;
        if t.dims() != var.dims() {
            return Err(Error::input(
                path,
                format!(
                    "tensor `{name}` has shape {:?}, the model needs {:?}",
                    t.dims(),
                    var.dims()
                ),
            ));
        }
        var.set(&t.to_dtype(var.dtype())?)?;
    }
    Ok(())
}

/// Model directories for the tests of the modules that read them (average, ensemble).
#[cfg(test)]
pub(crate) mod testing {
    use super::*;

    /// Write model directory `dir` for `info`, every weight its init plus `offset`; returns
    /// the weights written.
    pub(crate) fn write_offset_model(
        dir: &Path,
        info: &ModelInfo,
        offset: f64,
    ) -> Vec<(String, Tensor)> {
        let varmap = VarMap::new();
        MeT::new(
            &info.model,
            VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu),
        )
        .unwrap();
        let tensors: Vec<(String, Tensor)> = varmap_tensors(&varmap)
            .into_iter()
            .map(|(k, t)| (k, (t + offset).unwrap()))
            .collect();
        let weights = model_bytes(info, &tensors).unwrap();
        write_dir(dir, |d| write_model_bytes(d, info, &weights)).unwrap();
        tensors
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Batch;

    fn info() -> ModelInfo {
        let mut cfg = Config::small(14, 2);
        cfg.layers = 1;
        ModelInfo::new(
            cfg,
            PrepSettings {
                eigenvectors: 2,
                ..PrepSettings::default()
            },
            vec!["a".into(), "b".into()],
            Attention::Dense,
        )
    }

    #[test]
    fn save_then_load_gives_identical_logits() {
        let dev = Device::Cpu;
        let info = info();
        let varmap = VarMap::new();
        let model = MeT::new(
            &info.model,
            VarBuilder::from_varmap(&varmap, DType::F32, &dev),
        )
        .unwrap();
        let b = crate::bundle::tests::strip_bundle();
        let batch = Batch::from_bundles(&[&b], &dev).unwrap();
        let want = model.forward(&batch, Attention::Dense, false).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let m = dir.path().join("model");
        write_dir(&m, |d| write_model_files(d, &info, &varmap)).unwrap();
        let loaded = load(&m, &dev).unwrap();
        assert_eq!(loaded.info, info);
        let got = loaded.members[0]
            .forward(&batch, Attention::Dense, false)
            .unwrap();
        assert!(!got.track_op(), "inference recorded a graph");
        assert_eq!(
            got.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            want.flatten_all().unwrap().to_vec1::<f32>().unwrap()
        );
        // A run folder resolves to its best/ model.
        write_dir(&dir.path().join("best"), |d| {
            write_model_files(d, &info, &varmap)
        })
        .unwrap();
        assert_eq!(resolve(dir.path()).unwrap(), dir.path().join("best"));
    }

    #[test]
    fn predict_prep_leaves_room_for_the_clusters() {
        let mut i = info();
        assert_eq!(i.predict_prep(), i.prep); // 1200 / 8 = 150 clusters fit 256
        i.prep.lambda = 4.0;
        let p = i.predict_prep();
        assert_eq!(p.max_vertices, 1024);
        assert!((p.max_vertices as f64 / p.lambda).round() as usize <= i.model.max_clusters);
        assert_eq!(
            PrepSettings {
                max_vertices: 1200,
                ..p
            },
            i.prep
        );
    }

    #[test]
    fn config_that_does_not_fit_is_refused() {
        let b = crate::bundle::tests::strip_bundle(); // E = 2, 2 clusters, labels 0..2
        let p = Path::new("x.safetensors");
        let mut i = info();
        assert!(i.check_fits(&b, p).is_ok());
        i.model.in_dim = 28;
        let e = i.check_fits(&b, p).unwrap_err().to_string();
        assert!(
            e.contains("x.safetensors") && e.contains("in_dim 28"),
            "{e}"
        );
        // The same width of other columns: one eigenvector and a signature column for two
        // eigenvectors, or the last column as a shape diameter.
        let mut i = info();
        (i.prep.eigenvectors, i.prep.hks) = (1, 1);
        let e = i.check_fits(&b, p).unwrap_err().to_string();
        assert!(
            e.contains("12 + 2 + 0 + 0") && e.contains("12 + 1 + 1 + 0"),
            "{e}"
        );
        (i.prep.hks, i.prep.sdf) = (0, 1);
        let e = i.check_fits(&b, p).unwrap_err().to_string();
        assert!(e.contains("reads 12 + 1 + 0 + 1 (in_dim 14"), "{e}");
        let mut i = info();
        i.prep.lambda = b.meta.lambda * 2.0;
        let e = i.check_fits(&b, p).unwrap_err().to_string();
        assert!(
            e.contains("x.safetensors") && e.contains(&format!("--lambda {}", i.prep.lambda)),
            "{e}"
        );
        let mut i = info();
        i.prep.standardise = crate::features::standardise::Standardise::Area;
        let e = i.check_fits(&b, p).unwrap_err().to_string();
        assert!(
            e.contains("x.safetensors") && e.contains("met prep --standardise area"),
            "{e}"
        );
        let mut i = info();
        i.model.max_clusters = 1;
        assert!(i
            .check_fits(&b, p)
            .unwrap_err()
            .to_string()
            .contains("max_clusters"));
        let mut i = info();
        i.model.num_classes = 1;
        i.classes.pop();
        assert!(i
            .check_fits(&b, p)
            .unwrap_err()
            .to_string()
            .contains("label 1"));
        let e = i
            .check_classes(&["a".into(), "b".into()], Path::new("m.json"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("m.json: data set has 2 classes"), "{e}");
    }

    #[test]
    fn data_of_another_signature_basis_is_refused() {
        let mut i = info();
        i.prep.hks = 4;
        let m = Path::new("m.json");
        let spelled = PrepSettings {
            hks_basis: i.prep.eigenvectors,
            ..i.prep
        };
        i.check_signature_basis(&spelled, m).unwrap();
        let finer = PrepSettings {
            hks_basis: 64,
            ..i.prep
        };
        let e = i.check_signature_basis(&finer, m).unwrap_err().to_string();
        assert!(
            e.starts_with("m.json: data was prepared with a signature over 64"),
            "{e}"
        );
        // Without a signature the basis means nothing.
        i.prep.hks = 0;
        i.check_signature_basis(&finer, m).unwrap();
    }

    #[test]
    fn missing_or_corrupt_model_directory_is_a_clear_error() {
        let dev = Device::Cpu;
        let dir = tempfile::tempdir().unwrap();
        let e = load(&dir.path().join("nope"), &dev)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("nope") && e.contains("not found"), "{e}");
        let e = load(dir.path(), &dev).err().unwrap().to_string();
        assert!(e.contains("not a model directory"), "{e}");
        let m = dir.path().join("m");
        std::fs::create_dir(&m).unwrap();
        std::fs::write(m.join(CONFIG_FILE), "{ not json").unwrap();
        let e = load(&m, &dev).err().unwrap().to_string();
        assert!(
            e.contains("config.json") && e.contains("not a valid"),
            "{e}"
        );
        crate::atomic::write_json(&m.join(CONFIG_FILE), &info()).unwrap();
        let e = load(&m, &dev).err().unwrap().to_string();
        assert!(e.contains("model.safetensors"), "{e}");
        std::fs::write(m.join(WEIGHTS_FILE), b"garbage").unwrap();
        let e = load(&m, &dev).err().unwrap().to_string();
        assert!(
            e.contains("model.safetensors") && e.contains("not a valid"),
            "{e}"
        );
        // Valid safetensors with the wrong tensors.
        let t = vec![("x".to_string(), Tensor::zeros(2, DType::F32, &dev).unwrap())];
        std::fs::write(m.join(WEIGHTS_FILE), tensors_to_bytes(&t).unwrap()).unwrap();
        let e = load(&m, &dev).err().unwrap().to_string();
        assert!(
            e.contains("model.safetensors") && e.contains("do not fit"),
            "{e}"
        );
    }

    #[test]
    fn interrupted_swap_is_recovered() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("last");
        write_dir(&d, |p| crate::atomic::write_bytes(&p.join("a"), b"1")).unwrap();
        write_dir(&d, |p| crate::atomic::write_bytes(&p.join("a"), b"2")).unwrap();
        assert_eq!(std::fs::read(d.join("a")).unwrap(), b"2");
        // A fill that fails leaves the old directory.
        let r = write_dir(&d, |_| Err(Error::invalid("killed")));
        assert!(r.is_err());
        assert_eq!(std::fs::read(d.join("a")).unwrap(), b"2");
        // Killed between the two renames: only the parked copy exists.
        std::fs::rename(&d, parked(&d)).unwrap();
        recover(&d).unwrap();
        assert_eq!(std::fs::read(d.join("a")).unwrap(), b"2");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "temporary directories left behind");
    }
}
