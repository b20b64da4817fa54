//! Built-in models: the trained models of `models/<name>/` are compiled into the binary
//! (build.rs), with f16 or 8-bit (Q8_0, [`crate::quant`]; `aliens`) weights, but member 1 of
//! `vases`, kept in f32 as the reference of the storage tests in tests/builtin_models.rs. So
//! `met predict mesh.obj -o labels.json` works with nothing but the binary. `--model NAME`
//! picks one, `--model DIR` a trained model directory instead.

use crate::checkpoint::{self, LoadedModel, ModelInfo};
use crate::error::{Error, Result};
pub use crate::quant::Storage;
use candle_core::Device;
use std::path::Path;

/// One embedded model: `card.json` of its `models/<name>/` directory, and the model there (or
/// the members of the ensemble there, [`crate::ensemble`]).
pub struct Builtin {
    pub name: &'static str,
    members: &'static [Member],
    card: &'static str,
}

/// The two files of one embedded model directory.
struct Member {
    /// `models/<name>/` of a single model, `models/<name>/<member>/` of an ensemble's.
    dir: &'static str,
    config: &'static str,
    weights: &'static [u8],
}

include!(concat!(env!("OUT_DIR"), "/builtin_models.rs"));

/// The model `met predict` uses without `--model`: human body parts.
pub const DEFAULT_MODEL: &str = "human";

/// `card.json` of a built-in model: what it was trained on and what it scored.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Card {
    pub name: String,
    /// The MeshCNN data set it was trained on (a folder of ../shared/data in this project).
    pub data_set: String,
    pub description: String,
    pub preset: String,
    pub epochs: usize,
    /// Area-weighted face accuracy on the data set's test split (`met eval`).
    pub test_area_accuracy: f64,
    /// The same with every test mesh turned by a random angle about the up axis.
    pub test_area_accuracy_turned: Option<f64>,
    /// MeshCNN's soft-edge accuracy on the test split.
    pub test_soft_edge_accuracy: Option<f64>,
    /// The command that trained it (see results/run.sh).
    pub train_command: String,
    /// Share of the test split's faces that get the same label from the f16 weights as from
    /// the f32 weights they were made from.
    pub f16_label_agreement: Option<f64>,
    /// The same for the members stored in 8 bits (Q8_0, [`crate::quant`]): share of the test
    /// split's faces that get the same label with them as with their f32 weights.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q8_label_agreement: Option<f64>,
    /// The `--up` of `met predict` and `met eval` with this model when none is given, and
    /// the one its test accuracy was measured with ("auto" for a model whose data set mixes
    /// up axes; absent: y).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<String>,
    /// The `--headings` of `met predict` and `met eval` with this model when none is given,
    /// and the one its test accuracy was measured with (absent: 1, the mesh as given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub headings: Option<usize>,
    /// The `--sign-flips` of `met predict` and `met eval` with this model when none is given,
    /// and the one its test accuracy was measured with (absent: 1, the signs as prepared).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sign_flips: Option<usize>,
    /// The `--stretches` likewise (absent: 1, the height as given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stretches: Option<usize>,
    /// The `--mirror` the model is used with by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mirror: Option<bool>,
    /// The `--up-score` of `met predict` and `met eval` with this model when none is given
    /// ("shares"; absent: confidence).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up_score: Option<String>,
    /// The `--smooth` of `met predict` and `met eval` with this model when none is given
    /// (absent: 0, no smoothing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub smooth: Option<usize>,
    /// The `--smooth-crease` likewise (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub smooth_crease: Option<f64>,
    /// The `--cut` likewise (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cut: Option<f64>,
    /// The `--cut-convex` likewise (absent: 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cut_convex: Option<f64>,
}

/// How `met predict` and `met eval` use a model when the flags leave it open.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Usage {
    /// `--up`
    pub up: crate::orient::UpAxis,
    /// `--headings` and `--sign-flips`
    pub views: crate::views::Views,
    /// `--up-score`
    pub up_score: crate::orient::UpScore,
    /// `--smooth` and `--smooth-crease`
    pub smooth: crate::smooth::Smoothing,
}

/// The [`Usage`] of `--model arg`: the built-in model's card's, else y up and one heading
/// (the frame models are trained in, the mesh as given).
pub fn default_usage(arg: &str) -> Usage {
    use clap::ValueEnum;
    let card = find(arg).and_then(|b| b.card().ok());
    let up = card
        .as_ref()
        .and_then(|c| c.up.as_deref())
        .and_then(|u| crate::orient::UpAxis::from_str(u, true).ok())
        .unwrap_or_default();
    let up_score = card
        .as_ref()
        .and_then(|c| c.up_score.as_deref())
        .and_then(|u| crate::orient::UpScore::from_str(u, true).ok())
        .unwrap_or_default();
    let views = crate::views::Views {
        headings: card.as_ref().and_then(|c| c.headings).unwrap_or(1),
        sign_flips: card.as_ref().and_then(|c| c.sign_flips).unwrap_or(1),
        stretches: card.as_ref().and_then(|c| c.stretches).unwrap_or(1),
        mirror: card.as_ref().and_then(|c| c.mirror).unwrap_or(false),
    };
    let smooth = crate::smooth::Smoothing {
        steps: card.as_ref().and_then(|c| c.smooth).unwrap_or(0),
        crease: card.as_ref().and_then(|c| c.smooth_crease),
        cut: card.as_ref().and_then(|c| c.cut),
        cut_convex: card.and_then(|c| c.cut_convex),
    };
    Usage {
        up,
        views,
        up_score,
        smooth,
    }
}

/// Every built-in model, sorted by name.
pub fn all() -> &'static [Builtin] {
    BUILTINS
}

/// The built-in model called `name`.
pub fn find(name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.name == name)
}

fn names() -> String {
    let n: Vec<&str> = BUILTINS.iter().map(|b| b.name).collect();
    if n.is_empty() {
        "none in this build".into()
    } else {
        n.join(", ")
    }
}

impl Builtin {
    fn origin(&self) -> String {
        format!("built-in model `{}`", self.name)
    }

    /// The config of the model (of an ensemble: of its first member, whose classes all share,
    /// with the prep settings of the member that reads the most columns, as
    /// [`crate::ensemble::combine`] gives it).
    pub fn info(&self) -> Result<ModelInfo> {
        let Some(first) = self.members.first() else {
            return Err(Error::invalid(format!("{}: no model", self.origin())));
        };
        let mut info = first.info()?;
        for m in &self.members[1..] {
            crate::ensemble::take_widest_prep(&mut info, &m.info()?);
        }
        Ok(info)
    }

    pub fn card(&self) -> Result<Card> {
        serde_json::from_str(self.card).map_err(|e| {
            Error::input(
                Path::new(self.name).join("card.json"),
                format!("not valid: {e}"),
            )
        })
    }

    /// The model (or ensemble) on `device`, its f16 or 8-bit weights widened to f32.
    pub fn load(&self, device: &Device) -> Result<LoadedModel> {
        let members = self
            .members
            .iter()
            .map(|m| m.load(self.origin(), device))
            .collect::<Result<Vec<_>>>()?;
        let path = Path::new(self.name).join(crate::ensemble::ENSEMBLE_FILE);
        crate::ensemble::combine(members, &path, self.origin())
    }
}

impl Member {
    fn info(&self) -> Result<ModelInfo> {
        let path = Path::new(self.dir).join(checkpoint::CONFIG_FILE);
        checkpoint::parse_info(self.config, &path)
    }

    fn load(&self, origin: String, device: &Device) -> Result<LoadedModel> {
        let path = Path::new(self.dir).join(checkpoint::WEIGHTS_FILE);
        checkpoint::model_from_bytes(self.info()?, self.weights, &path, origin, device)
    }
}

/// Load what `--model` names: a built-in model's name, else a model directory or run folder.
/// A built-in name wins over a directory of the same name (write `./human` for the directory).
pub fn load_model(arg: &str, device: &Device) -> Result<LoadedModel> {
    if let Some(b) = find(arg) {
        return b.load(device);
    }
    let path = Path::new(arg);
    // A bare word that names nothing was meant as a built-in name; anything with a path
    // separator is a directory, and a missing one gets the directory error.
    if !path.exists() && path.components().count() == 1 {
        return Err(Error::invalid(format!(
            "unknown model `{arg}`: not a directory, nor a built-in model ({}; `met models` lists them)",
            names()
        )));
    }
    crate::ensemble::load(path, device)
}

/// Arguments of `met models`.
#[derive(Debug, Clone, clap::Args)]
pub struct ModelsArgs {
    /// Print the model cards as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Run `met models`: list the built-in models.
pub fn run(args: &ModelsArgs) -> Result<()> {
    let mut rows = Vec::new();
    for b in BUILTINS {
        rows.push((b.card()?, b.info()?));
    }
    if args.json {
        let cards: Vec<serde_json::Value> = rows
            .iter()
            .map(|(c, i)| {
                let mut v = serde_json::to_value(c).unwrap_or_default();
                v["classes"] = serde_json::json!(i.classes);
                v["default"] = serde_json::json!(c.name == DEFAULT_MODEL);
                v["prep"] = serde_json::to_value(i.prep).unwrap_or_default();
                v
            })
            .collect();
        let text = serde_json::to_string_pretty(&cards).map_err(Error::invalid)?;
        return print(&(text + "\n"));
    }
    let mut out = String::new();
    for (c, i) in &rows {
        let pct = |v: Option<f64>| v.map_or("-".into(), |v| format!("{:.2}%", 100.0 * v));
        out.push_str(&format!(
            "{}{}\n  {} (trained on {}, {} preset, {} epochs)\n  classes: {}\n  test accuracy {} (turned about the up axis {}), soft-edge {}{}{}\n",
            c.name,
            if c.name == DEFAULT_MODEL { " (default)" } else { "" },
            c.description,
            c.data_set,
            c.preset,
            c.epochs,
            i.classes.join(", "),
            pct(Some(c.test_area_accuracy)),
            pct(c.test_area_accuracy_turned),
            pct(c.test_soft_edge_accuracy),
            usage_line(c),
            prep_line(&i.prep),
        ));
    }
    if rows.is_empty() {
        out.push_str("no built-in models in this build\n");
    }
    print(&out)
}

/// `met models`' line of a card's non-default `--up`, `--headings`, `--sign-flips`,
/// `--up-score`, `--smooth` and `--smooth-crease` flags ("" for none).
fn usage_line(c: &Card) -> String {
    let mut flags = Vec::new();
    if let Some(u) = &c.up {
        flags.push(format!("--up {u}"));
    }
    if let Some(k) = c.headings.filter(|&k| k != 1) {
        flags.push(format!("--headings {k}"));
    }
    if let Some(k) = c.sign_flips.filter(|&k| k != 1) {
        flags.push(format!("--sign-flips {k}"));
    }
    if let Some(k) = c.stretches.filter(|&k| k != 1) {
        flags.push(format!("--stretches {k}"));
    }
    if c.mirror == Some(true) {
        flags.push("--mirror".into());
    }
    if let Some(u) = &c.up_score {
        flags.push(format!("--up-score {u}"));
    }
    if let Some(k) = c.smooth.filter(|&k| k != 0) {
        flags.push(format!("--smooth {k}"));
    }
    if let Some(s) = c.smooth_crease {
        flags.push(format!("--smooth-crease {s}"));
    }
    if let Some(w) = c.cut {
        flags.push(format!("--cut {w}"));
    }
    if let Some(f) = c.cut_convex {
        flags.push(format!("--cut-convex {f}"));
    }
    if flags.is_empty() {
        String::new()
    } else {
        format!("\n  default {}", flags.join(" "))
    }
}

/// `met models`' line of the `met prep` flags a model's data needs where they are not the
/// defaults ("" for none): what `met eval --model NAME` must be given (it refuses others).
fn prep_line(prep: &crate::prep::PrepSettings) -> String {
    let d = crate::prep::PrepSettings::default();
    let mut flags = Vec::new();
    if prep.max_vertices != d.max_vertices {
        flags.push(format!("--max-vertices {}", prep.max_vertices));
    }
    if prep.max_faces != d.max_faces {
        flags.push(format!("--max-faces {}", prep.max_faces));
    }
    if prep.eigenvectors != d.eigenvectors {
        flags.push(format!("--eigenvectors {}", prep.eigenvectors));
    }
    if prep.hks != d.hks {
        flags.push(format!("--hks {}", prep.hks));
    }
    if prep.hks_basis != d.hks_basis {
        flags.push(format!("--hks-basis {}", prep.hks_basis));
    }
    if prep.lambda != d.lambda {
        flags.push(format!("--lambda {}", prep.lambda));
    }
    if prep.standardise != d.standardise {
        flags.push(format!("--standardise {}", prep.standardise.name()));
    }
    if flags.is_empty() {
        String::new()
    } else {
        format!("\n  data: met prep {}", flags.join(" "))
    }
}

/// Write to stdout; a reader that closed the pipe early (`met models | head`) is not an error.
fn print(text: &str) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r.map_err(|e| Error::io("<stdout>", e)),
    }
}

/// Write `models/<name>/` from a trained model directory (or run folder), or from an ensemble
/// directory (each member to `<member>/` under `out`, and ensemble.json): config.json with
/// `classes` renamed to `class_names` when given, the weights as `storage` says (f16: half
/// the size, Q8_0: about a quarter; the labels they give are checked against f32 in
/// tests/builtin_models.rs), and `card`.
pub fn export(
    model: &Path,
    class_names: Option<Vec<String>>,
    card: &Card,
    storage: Storage,
    out: &Path,
) -> Result<()> {
    let ensemble = out.join(crate::ensemble::ENSEMBLE_FILE);
    if crate::ensemble::is_ensemble(model) {
        let mut names = Vec::new();
        for (k, member) in crate::ensemble::member_dirs(model)?.iter().enumerate() {
            export_model(
                member,
                class_names.clone(),
                storage,
                &out.join(k.to_string()),
            )?;
            names.push(k.to_string());
        }
        // A single model exported here before would shadow nothing, but would mislead.
        for f in [checkpoint::CONFIG_FILE, checkpoint::WEIGHTS_FILE] {
            remove_if_there(&out.join(f))?;
        }
        let info = crate::ensemble::EnsembleInfo {
            format: crate::ensemble::FORMAT.into(),
            version: crate::ensemble::VERSION,
            members: names,
        };
        crate::atomic::write_json(&ensemble, &info)?;
    } else {
        export_model(model, class_names, storage, out)?;
        remove_if_there(&ensemble)?;
    }
    crate::atomic::write_json(&out.join("card.json"), card)
}

fn remove_if_there(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::io(path, e)),
        _ => Ok(()),
    }
}

/// [`export`] of one model directory (or run folder) to `out`, without the card.
fn export_model(
    model: &Path,
    class_names: Option<Vec<String>>,
    storage: Storage,
    out: &Path,
) -> Result<()> {
    let dir = checkpoint::resolve(model)?;
    let mut info = checkpoint::read_info(&dir)?;
    if let Some(names) = class_names {
        if names.len() != info.classes.len() {
            return Err(Error::invalid(format!(
                "{} class names for a model with {} classes",
                names.len(),
                info.classes.len()
            )));
        }
        info.classes = names;
    }
    let weights = dir.join(checkpoint::WEIGHTS_FILE);
    let tensors = checkpoint::read_tensors(&weights, &Device::Cpu)?;
    let tensors: Vec<(String, candle_core::Tensor)> = tensors.into_iter().collect();
    let stored = crate::quant::store(&tensors, storage)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    crate::atomic::write_json(&out.join(checkpoint::CONFIG_FILE), &info)?;
    crate::atomic::write_bytes(
        &out.join(checkpoint::WEIGHTS_FILE),
        &checkpoint::tensors_to_bytes_with(&stored, None)?,
    )
}

/// Share of real faces (over all `bundles`) to which models `a` and `b` give the same label:
/// the check that f16 storage does not change what a built-in model says.
pub fn label_agreement(
    a: &LoadedModel,
    b: &LoadedModel,
    bundles: &[&crate::bundle::Bundle],
    device: &Device,
) -> Result<f64> {
    let (mut same, mut total) = (0usize, 0usize);
    for bundle in bundles {
        let label = |m: &LoadedModel| -> Result<Vec<u32>> {
            let views = crate::views::Views::default();
            let logits =
                crate::views::mean_logits(&m.members, &[*bundle], m.info.attention, views, device)?;
            Ok(crate::data::argmax_rows(&logits)?.remove(0))
        };
        let (la, lb) = (label(a)?, label(b)?);
        let f = bundle.num_faces();
        same += la[..f].iter().zip(&lb[..f]).filter(|(x, y)| x == y).count();
        total += f;
    }
    Ok(same as f64 / total.max(1) as f64)
}
