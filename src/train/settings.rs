//! The run's settings: the flags checked, and merged with a resumed run's state (whose seed,
//! schedule and augmentation a resumed run keeps) or with the defaults.

use super::args::TrainArgs;
use super::optim::AdamWParams;
use super::state::TrainState;
use super::teacher::Distillation;
use super::STATE_FILE;
use crate::error::{Error, Result};
use crate::model::Config;
use std::path::Path;

const DEFAULT_EPOCHS: usize = 100;
const DEFAULT_MICRO_BATCH: usize = 1;
const DEFAULT_BATCH_SIZE: usize = 12;

/// The run's length in epochs: `--epochs`, else the resumed run's, else [`DEFAULT_EPOCHS`].
/// A resumed run from before state.json recorded it needs `--epochs`: taking the default
/// would silently change the length of its schedule.
pub(super) fn run_epochs(
    args: &TrainArgs,
    resumed: Option<&TrainState>,
    last: &Path,
) -> Result<usize> {
    match (args.epochs, resumed) {
        (Some(e), _) => Ok(e),
        (None, None) => Ok(DEFAULT_EPOCHS),
        (None, Some(st)) => st.epochs.ok_or_else(|| {
            Error::input(
                last.join(STATE_FILE),
                "records no epoch count (a run from before met stored it): give --epochs",
            )
        }),
    }
}

/// Check the flags that need no file.
pub(super) fn check_args(args: &TrainArgs) -> Result<()> {
    if args.epochs == Some(0) {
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
    if args.teacher.is_none()
        && !args.resume
        && (args.distill.is_some() || args.distill_temperature.is_some())
    {
        return Err(Error::invalid(
            "--distill and --distill-temperature set the --teacher's term; give --teacher",
        ));
    }
    if args.resume && (args.preset.is_some() || args.config.is_some()) {
        return Err(Error::invalid(
            "--resume continues with the run's own model config; drop --preset/--config",
        ));
    }
    Ok(())
}

/// With --resume the run keeps its own seed, schedule and augmentation: flags asking for
/// others are refused, not ignored (training on with other ones would be another run).
pub(super) fn refuse_changed_settings(args: &TrainArgs, st: &TrainState) -> Result<()> {
    let refuse = |what: &str, run: String| {
        Err(Error::invalid(format!(
            "--resume continues with the run's own {what} ({run}); drop the flag, or start a new run in another --out"
        )))
    };
    if let Some(seed) = args.seed.filter(|s| *s != st.seed) {
        return refuse("seed", format!("{}, not {seed}", st.seed));
    }
    if args.schedule.is_some_and(|s| s != st.schedule) {
        let name =
            clap::ValueEnum::to_possible_value(&st.schedule).map(|v| v.get_name().to_owned());
        return refuse("--schedule", name.unwrap_or_default());
    }
    if let Some(eps) = args.label_smoothing.filter(|e| *e != st.label_smoothing) {
        return refuse(
            "--label-smoothing",
            format!("{}, not {eps}", st.label_smoothing),
        );
    }
    if args.distill_flags_given() {
        // A run without a teacher keeps none: any distillation flag asks for another run.
        let kept = st
            .distill
            .as_ref()
            .is_some_and(|run| asked_distillation(args, run) == *run);
        if !kept {
            let run = st.distill.as_ref().map_or("none".to_owned(), |d| {
                serde_json::to_string(d).unwrap_or_default()
            });
            return refuse("distillation", run);
        }
    }
    if args.augment_flags_given() && args.augment_settings() != st.augment {
        let run = serde_json::to_string(&st.augment).unwrap_or_default();
        return refuse("augmentation", run);
    }
    Ok(())
}

/// The distillation the flags ask for on --resume: the run's, with the flags given in place.
fn asked_distillation(args: &TrainArgs, run: &Distillation) -> Distillation {
    Distillation {
        teacher: args.teacher.clone().unwrap_or_else(|| run.teacher.clone()),
        weight: args.distill.unwrap_or(run.weight),
        temperature: args.distill_temperature.unwrap_or(run.temperature),
    }
}

/// Batch sizes and optimiser settings: the flags, else (with --resume) the run's, else the
/// defaults. Returns (batch size, micro-batch, AdamW parameters).
pub(super) fn batching_and_optimiser(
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

/// The model config: --preset, overlaid with the fields of --config.
pub(super) fn model_config(args: &TrainArgs, in_dim: usize, num_classes: usize) -> Result<Config> {
    let base = args.preset.unwrap_or_default().config(in_dim, num_classes);
    let Some(path) = &args.config else {
        return Ok(base);
    };
    let inline = path.to_str().filter(|t| t.trim_start().starts_with('{'));
    // Errors name the flag for inline JSON, else the file.
    let (text, path) = match inline {
        Some(json) => (json.to_string(), Path::new("--config")),
        None => {
            let bytes = crate::atomic::read_limited(path, crate::atomic::MAX_JSON_BYTES)?;
            let text =
                String::from_utf8(bytes).map_err(|_| Error::input(path, "not UTF-8 text"))?;
            (text, path.as_path())
        }
    };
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
