//! The `met` binary: a thin clap front over the library. Each subcommand's flags and doc
//! comments (which are its `--help`) live beside its implementation in `met::<subcommand>`.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Segment 3D triangle meshes into semantic parts with MeT, the graph transformer of
/// Vecchio et al.
#[derive(Parser)]
#[command(name = "met", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Turn a folder of labelled meshes into safetensors bundles and a manifest.
    Prep(met::prep::PrepArgs),
    /// Show what a bundle holds: shapes, faces, clusters, label histogram.
    Inspect(met::inspect::InspectArgs),
    /// Train a MeT model on prepared bundles.
    Train(met::train::TrainArgs),
    /// Score a trained model on prepared bundles.
    Eval(met::eval::EvalArgs),
    /// Label every face of meshes (OBJ, PLY, OFF, STL, glTF) with a built-in or trained model.
    Predict(met::predict::PredictArgs),
    /// Draw a training run's loss and accuracy curves (PNG or SVG).
    Plot(met::plot::PlotArgs),
    /// List the built-in models: classes, training data, preset, test accuracy.
    Models(met::builtin::ModelsArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    // No output of this command may overwrite a file it read (met::atomic).
    met::atomic::protect_inputs();
    if matches!(
        cli.command,
        Command::Train(_) | Command::Eval(_) | Command::Predict(_)
    ) {
        // Process-wide allocator settings for candle's per-op buffers (met::model::alloc).
        met::model::alloc::tune_malloc();
    }
    let result = match &cli.command {
        Command::Prep(a) => met::prep::run(a),
        Command::Inspect(a) => met::inspect::run(a),
        Command::Train(a) => met::train::run(a),
        Command::Eval(a) => met::eval::run(a),
        Command::Predict(a) => met::predict::run(a),
        Command::Plot(a) => met::plot::run(a),
        Command::Models(a) => met::builtin::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // `met eval ... | head`: the reader has what it wanted.
        Err(e) if e.is_closed_stdout() => ExitCode::SUCCESS,
        Err(e) => {
            // Once, on one line, with its causes; no backtrace for user errors.
            eprintln!("met: {}", met::error::report(&e));
            ExitCode::FAILURE
        }
    }
}

/// A flag or argument clap refused, on one line like every other error (clap's own text spans
/// several: the problem, the usage, a hint to try --help), exit status 2 as clap's. --help,
/// --version and a bare `met` print clap's full text as usual.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        e.exit();
    }
    let text = e.render().to_string();
    let mut line = String::new();
    let parts = text.lines().map(str::trim);
    for part in parts.filter(|l| !l.is_empty() && !l.starts_with("For more information")) {
        if !line.is_empty() {
            line.push_str(if line.ends_with(':') { " " } else { "; " });
        }
        line.push_str(part);
    }
    eprintln!("met: {}", line.strip_prefix("error: ").unwrap_or(&line));
    ExitCode::from(2)
}
