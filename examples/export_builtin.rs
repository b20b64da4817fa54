//! Turn a trained run into a built-in model directory `models/<name>/` (see src/builtin.rs):
//!
//! ```text
//! cargo run --release --example export_builtin -- --run runs/coseg_chairs --name chairs \
//!   --data-set coseg_chairs --description "COSEG chairs" --classes back,seat,legs \
//!   --eval results/coseg_chairs/eval.json --eval-turned results/coseg_chairs/eval_turned.json \
//!   --epochs 25 --preset small --command "met train ..." --out models/chairs
//! ```

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    /// Run folder, model directory or ensemble directory (examples/make_ensemble).
    #[arg(long)]
    run: PathBuf,
    #[arg(long)]
    name: String,
    #[arg(long)]
    data_set: String,
    #[arg(long)]
    description: String,
    /// Readable class names, comma-separated, in label order (default: the data set's ids).
    #[arg(long)]
    classes: Option<String>,
    /// `met eval` JSON on the test split.
    #[arg(long)]
    eval: PathBuf,
    /// `met eval --turn` JSON on the test split.
    #[arg(long)]
    eval_turned: Option<PathBuf>,
    #[arg(long)]
    epochs: usize,
    #[arg(long)]
    preset: String,
    #[arg(long)]
    command: String,
    #[arg(long)]
    out: PathBuf,
    /// The `--up` the model is used with by default (y, z or auto), as its eval ran.
    #[arg(long)]
    up: Option<String>,
    /// The `--headings` the model is used with by default, as its eval ran.
    #[arg(long)]
    headings: Option<usize>,
    /// The `--sign-flips` the model is used with by default, as its eval ran.
    #[arg(long)]
    sign_flips: Option<usize>,
    /// The `--stretches` the model is used with by default, as its eval ran.
    #[arg(long)]
    stretches: Option<usize>,
    /// The model is used with `--mirror` by default, as its eval ran.
    #[arg(long)]
    mirror: bool,
    /// The `--up-score` the model is used with by default, as its eval ran.
    #[arg(long)]
    up_score: Option<String>,
    /// The `--smooth` the model is used with by default, as its eval ran.
    #[arg(long)]
    smooth: Option<usize>,
    /// The `--smooth-crease` the model is used with by default, as its eval ran.
    #[arg(long)]
    smooth_crease: Option<f64>,
    /// The `--cut` the model is used with by default, as its eval ran.
    #[arg(long)]
    cut: Option<f64>,
    /// The `--cut-convex` the model is used with by default, as its eval ran.
    #[arg(long)]
    cut_convex: Option<f64>,
    /// How the weights are stored: f16, or 8 bits (Q8_0) where the shape allows.
    #[arg(long, value_enum, default_value_t = met::builtin::Storage::F16)]
    storage: met::builtin::Storage,
    /// Prepared data set: its test split checks that the stored weights label as the f32 ones.
    #[arg(long)]
    data: PathBuf,
}

fn read(path: &PathBuf) -> anyhow::Result<serde_json::Value> {
    Ok(serde_json::from_str(&std::fs::read_to_string(path)?)?)
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();

    let eval = read(&a.eval)?;
    let turned = a.eval_turned.as_ref().map(read).transpose()?;
    let card = met::builtin::Card {
        name: a.name,
        data_set: a.data_set,
        description: a.description,
        preset: a.preset,
        epochs: a.epochs,
        test_area_accuracy: eval["area_accuracy"]
            .as_f64()
            .ok_or_else(|| anyhow::anyhow!("{}: no area_accuracy", a.eval.display()))?,
        test_area_accuracy_turned: turned.and_then(|t| t["area_accuracy"].as_f64()),
        test_soft_edge_accuracy: eval["soft_edge_accuracy"].as_f64(),
        train_command: a.command,
        f16_label_agreement: None,
        q8_label_agreement: None,
        up: a.up,
        headings: a.headings,
        sign_flips: a.sign_flips,
        stretches: a.stretches,
        mirror: a.mirror.then_some(true),
        up_score: a.up_score,
        smooth: a.smooth,
        smooth_crease: a.smooth_crease,
        cut: a.cut,
        cut_convex: a.cut_convex,
    };
    let classes = a
        .classes
        .map(|c| c.split(',').map(|s| s.trim().to_string()).collect());
    met::builtin::export(&a.run, classes.clone(), &card, a.storage, &a.out)?;
    // Compare the model just written with the f32 one it came from, on the test split.
    let device = candle_core::Device::Cpu;
    let f32_model = met::ensemble::load(&a.run, &device)?;
    let f16_model = met::ensemble::load(&a.out, &device)?;
    let data = met::data::PreparedData::open(&a.data)?;
    let samples = data.load_split("test")?;
    let bundles: Vec<&met::bundle::Bundle> = samples.iter().map(|s| &s.bundle).collect();
    let agreement = met::builtin::label_agreement(&f32_model, &f16_model, &bundles, &device)?;
    let kind = format!("{:?}", a.storage).to_lowercase();
    eprintln!(
        "{kind} labels equal f32 labels on {:.4}% of test faces",
        100.0 * agreement
    );
    anyhow::ensure!(agreement >= 0.999, "{kind} storage changes too many labels");
    let card = match a.storage {
        met::builtin::Storage::F16 => met::builtin::Card {
            f16_label_agreement: Some(agreement),
            ..card
        },
        met::builtin::Storage::Q8 => met::builtin::Card {
            q8_label_agreement: Some(agreement),
            ..card
        },
    };
    met::builtin::export(&a.run, classes, &card, a.storage, &a.out)?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}
