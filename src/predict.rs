//! `met predict`: label every face of any mesh (DESIGN.md section 7). The mesh is prepared with
//! the prep settings stored in the model's `config.json` (cleaned, simplified when larger than
//! the model's input or than its cluster embedding has room for, featurised:
//! [`crate::checkpoint::ModelInfo::predict_prep`]), labelled by the model, and the labels are carried back to
//! every INPUT face through the prep's face map.
//!
//! One mesh: `-o` is labels.json and each of `--glb --obj --ply --png --format` names a file (or,
//! given bare, is written beside labels.json). Several meshes or a folder: `-o` is a folder that
//! gets `<stem>.labels.json` and the asked-for files of every mesh, labelled in parallel with the
//! model loaded once, and `summary.json`; one failed mesh fails the command (exit status 1)
//! after every other mesh is written.

use crate::bundle::Bundle;
use crate::checkpoint::LoadedModel;
use crate::device::DeviceArg;
use crate::error::{Error, Result};
use crate::mesh::InputMesh;
use crate::model::Attention;
pub use crate::orient::UpAxis;
use crate::orient::{Candidate, Up};
use crate::output::{self, txt::TextFormat, ColorMode, Labelled, LegendEntry};
use crate::smooth::Smoothing;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Arguments of `met predict`.
#[derive(Debug, Clone, clap::Args)]
pub struct PredictArgs {
    /// Meshes to label (OBJ, PLY, OFF, STL, glTF/GLB; any size, triangles or polygons), or
    /// folders of them.
    #[arg(required = true, value_name = "MESH|DIR")]
    pub meshes: Vec<PathBuf>,
    /// A built-in model's name (`met models` lists them), a model directory, or a run folder
    /// (its `best/` model is used).
    #[arg(long, default_value = crate::builtin::DEFAULT_MODEL)]
    pub model: String,
    /// The up axis of the mesh file: z turns a Z-up file (most STL/CAD exports) to the y-up
    /// frame the built-in models were trained in before labelling it; axes labels the mesh
    /// with each of the six signed axes as up and keeps the one the model is most sure of (six
    /// forward passes; labels.json names the axis it chose); auto also tries both ends of each
    /// principal axis of the surface that is not along a file axis (a tilted mesh: up to six
    /// passes more).
    /// [default: the built-in model's (auto for human), else y]
    #[arg(long, value_enum)]
    pub up: Option<UpAxis>,
    /// How --up auto rates each orientation: confidence, or shares (confidence less the
    /// distance of the class shares of the mesh's area from the training meshes'). [default:
    /// the built-in model's (shares for human), else confidence]
    #[arg(long, value_enum)]
    pub up_score: Option<crate::orient::UpScore>,
    #[command(flatten)]
    pub views: crate::views::ViewArgs,
    #[command(flatten)]
    pub smoothing: crate::smooth::SmoothArgs,
    /// One mesh: where to write labels.json (one 0-based label per input face, the class
    /// names and colours). Several meshes or a folder: the output folder.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Also write the labelled mesh as GLB, one material per class (Blender, three.js, web
    /// viewers). FILE only for a single mesh; bare, beside labels.json.
    #[arg(long, value_name = "FILE", num_args = 0..=1)]
    pub glb: Option<Option<PathBuf>>,
    /// Also write OBJ + MTL, a `usemtl` per class, faces in input order.
    #[arg(long, value_name = "FILE", num_args = 0..=1)]
    pub obj: Option<Option<PathBuf>>,
    /// Also write a PLY with the class colours (see --colors).
    #[arg(long, value_name = "FILE", num_args = 0..=1)]
    pub ply: Option<Option<PathBuf>>,
    /// Where the PLY carries the colours: on the faces, or on (split) vertices for viewers
    /// that read only vertex colours.
    #[arg(long, value_enum, default_value_t)]
    pub colors: ColorMode,
    /// Also render a PNG: four views in the class colours, with a legend.
    #[arg(long, value_name = "FILE", num_args = 0..=1)]
    pub png: Option<Option<PathBuf>>,
    /// Also write one label per input face per line: txt 0-based, seg 1-based (COSEG),
    /// beside labels.json as <stem>.txt / <stem>.seg.
    #[arg(long, value_enum)]
    pub format: Option<TextFormat>,
    /// Add per-face class probabilities to labels.json (after --smooth; with --cut, a face
    /// whose cut label is not its most probable class has those two probabilities swapped, so
    /// that the largest is always its label's).
    #[arg(long)]
    pub probabilities: bool,
    /// Attention implementation [default: the one the model was trained with].
    #[arg(long, value_enum)]
    pub attention: Option<Attention>,
    /// Where to compute.
    #[arg(long, value_enum, default_value_t)]
    pub device: DeviceArg,
    /// Meshes labelled at once with several meshes (default: every core).
    #[arg(short, long)]
    pub jobs: Option<usize>,
}

/// `mesh` turned so that the candidate's up direction is y: for a z-up file (x, y, z) ->
/// (x, z, -y), a rotation of -90 degrees about x (no mirror, so face orientation and normals
/// stay right).
pub fn turn_to(mesh: &InputMesh, way: &Candidate) -> InputMesh {
    let mut out = mesh.clone();
    if way.axis != Some(Up::PosY) {
        for v in &mut out.vertices {
            *v = way.apply(*v);
        }
    }
    out
}

fn mesh_name(path: &Path) -> String {
    path.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The content of labels.json.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Labels {
    /// One 0-based class per input face, in file order.
    pub labels: Vec<u32>,
    pub classes: Vec<String>,
    /// The colour of each class in every file `met predict` writes, in class order.
    #[serde(default)]
    pub legend: Vec<LegendEntry>,
    /// probabilities: [input faces][classes], when asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probabilities: Option<Vec<Vec<f32>>>,
    /// The file's direction that `--up auto` found pointing up: a signed axis ("+y", "-z",
    /// ...) or a principal axis of the surface as a unit vector ("[0.707, 0.707, 0.000]").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<String>,
}

/// A loaded model and the settings every mesh is labelled with.
pub struct Predictor {
    loaded: LoadedModel,
    device: candle_core::Device,
    up: UpAxis,
    /// The views of each mesh whose probabilities are averaged.
    views: crate::views::Views,
    smooth: Smoothing,
    /// The class shares `--up auto` weighs (`--up-score shares`).
    class_area: Option<Vec<f64>>,
    attention: Option<Attention>,
    probabilities: bool,
}

impl Predictor {
    /// Load the model of `args`.
    pub fn new(args: &PredictArgs) -> Result<Self> {
        let device = args.device.device()?;
        let usage = crate::builtin::default_usage(&args.model);
        let views = usage.views.with_flags(&args.views)?;
        let smooth = usage.smooth.with_flags(&args.smoothing)?;
        let loaded = crate::builtin::load_model(&args.model, &device)?;
        let up_score = args.up_score.unwrap_or(usage.up_score);
        let class_area = loaded.info.up_shares(up_score)?.map(<[f64]>::to_vec);
        Ok(Self {
            loaded,
            device,
            up: args.up.unwrap_or(usage.up),
            views,
            smooth,
            class_area,
            attention: args.attention,
            probabilities: args.probabilities,
        })
    }

    pub fn classes(&self) -> &[String] {
        &self.loaded.info.classes
    }

    /// Where the model came from (its directory or `built-in model NAME`).
    pub fn origin(&self) -> &str {
        &self.loaded.origin
    }

    /// Label a mesh file; returns the labels and the mesh as read.
    pub fn predict(&self, path: &Path) -> Result<(Labels, InputMesh)> {
        let input = crate::mesh::load(path)?;
        self.predict_mesh(input, path)
    }

    /// Label a loaded mesh; `path` names it in errors.
    pub fn predict_mesh(&self, input: InputMesh, path: &Path) -> Result<(Labels, InputMesh)> {
        let info = &self.loaded.info;
        let mut prepared = crate::prep::prepare_mesh(
            turn_to(
                &input,
                &Candidate::axis(self.up.fixed().unwrap_or(Up::PosY)),
            ),
            None,
            &info.predict_prep(),
            path,
            &mesh_name(path),
            "predict",
        )?;
        // Outputs show the mesh in its own frame.
        prepared.input = input;
        let bundle = &prepared.bundle;
        info.check_fits(bundle, path)?;
        let attention = self.attention.unwrap_or(info.attention);
        let (probs, found) = match self.up.fixed() {
            None => self.most_confident_up(bundle, attention)?,
            Some(_) => (self.probabilities(&[bundle], attention)?.remove(0), None),
        };
        let labels = input_labels(&probs, &prepared, path, self.probabilities)?;
        Ok((
            Labels {
                legend: output::legend(&info.classes),
                classes: info.classes.clone(),
                up: found.map(|c| c.name()),
                ..labels
            },
            prepared.input,
        ))
    }

    /// `--up auto` or `axes`: the probabilities ([N][C]) of `bundle` turned to each candidate
    /// way up ([`UpAxis::candidates`]), in one batch per heading, and the way whose labelling
    /// rates best ([`crate::orient::up_score`]).
    fn most_confident_up(
        &self,
        bundle: &Bundle,
        attention: Attention,
    ) -> Result<(Vec<Vec<f32>>, Option<Candidate>)> {
        let candidates = self.up.candidates(bundle);
        let turned: Vec<Bundle> = candidates
            .iter()
            .map(|c| crate::augment::turned(bundle, &c.to_y_up))
            .collect();
        let refs: Vec<&Bundle> = turned.iter().collect();
        let mut probs = self.probabilities(&refs, attention)?;
        let (f, area) = (bundle.num_faces(), &bundle.area[..bundle.num_faces()]);
        let scores: Vec<f64> = probs
            .iter()
            .map(|p| {
                let predicted: Vec<u32> =
                    p[..f].iter().map(|row| crate::data::argmax(row)).collect();
                let confidence = crate::orient::confidence(&p[..f], area);
                crate::orient::up_score(confidence, &predicted, area, self.class_area.as_deref())
            })
            .collect();
        let best = crate::orient::most_confident(&scores);
        Ok((probs.swap_remove(best), Some(candidates[best])))
    }

    /// probabilities: [bundles][N][C] class probabilities: the mean over the headings and an
    /// ensemble's members (one forward pass each), smoothed over each mesh.
    fn probabilities(
        &self,
        bundles: &[&Bundle],
        attention: Attention,
    ) -> Result<Vec<Vec<Vec<f32>>>> {
        let members = &self.loaded.members;
        let logits =
            crate::views::mean_logits(members, bundles, attention, self.views, &self.device)?;
        let mut probs = candle_nn::ops::softmax_last_dim(&logits)?.to_vec3::<f32>()?;
        crate::smooth::smooth_each(&mut probs, bundles, &self.smooth);
        Ok(probs)
    }
}

/// Labels of the input faces from the per-row probabilities ([N][C]) of a prepared mesh.
fn input_labels(
    probs: &[Vec<f32>],
    prepared: &crate::prep::PreparedMesh,
    path: &Path,
    with_probabilities: bool,
) -> Result<Labels> {
    let f = prepared.bundle.num_faces();
    let best: Vec<u32> = probs[..f].iter().map(|p| crate::data::argmax(p)).collect();
    let n_in = prepared.input.faces.len();
    if prepared.input_to_face.len() != n_in {
        return Err(Error::input(
            path,
            format!(
                "prep mapped {} of {n_in} input faces",
                prepared.input_to_face.len()
            ),
        ));
    }
    let mut labels = Vec::with_capacity(n_in);
    for &j in &prepared.input_to_face {
        let j = j as usize;
        if j >= f {
            return Err(Error::input(
                path,
                format!("prep mapped an input face to face {j} of {f}"),
            ));
        }
        labels.push(best[j]);
    }
    let probabilities = with_probabilities.then(|| {
        prepared
            .input_to_face
            .iter()
            .map(|&j| probs[j as usize].clone())
            .collect()
    });
    Ok(Labels {
        labels,
        classes: Vec::new(),
        legend: Vec::new(),
        probabilities,
        up: None,
    })
}

/// The files written for one mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Targets {
    pub labels: PathBuf,
    pub glb: Option<PathBuf>,
    pub obj: Option<PathBuf>,
    pub ply: Option<(PathBuf, ColorMode)>,
    pub png: Option<PathBuf>,
    pub text: Option<(PathBuf, TextFormat)>,
}

impl Targets {
    /// The files of mesh `stem` in `dir` (`<stem>.labels.json`, `<stem>.glb`, ...); the names
    /// given with the flags are refused here (`several` says why).
    fn in_dir(dir: &Path, stem: &str, args: &PredictArgs, several: bool) -> Result<Self> {
        let pick =
            |flag: &str, given: &Option<Option<PathBuf>>, ext: &str| -> Result<Option<PathBuf>> {
                match given {
                    None => Ok(None),
                    Some(None) => Ok(Some(dir.join(format!("{stem}.{ext}")))),
                    Some(Some(p)) if !several => Ok(Some(p.clone())),
                    Some(Some(p)) => Err(Error::invalid(format!(
                        "--{flag} {}: with several meshes give --{flag} without a file name (each \
                     mesh gets <OUT>/<stem>.{ext})",
                        p.display()
                    ))),
                }
            };
        Ok(Self {
            labels: dir.join(format!("{stem}.labels.json")),
            glb: pick("glb", &args.glb, "glb")?,
            obj: pick("obj", &args.obj, "obj")?,
            ply: pick("ply", &args.ply, "ply")?.map(|p| (p, args.colors)),
            png: pick("png", &args.png, "png")?,
            text: args
                .format
                .map(|f| (dir.join(format!("{stem}.{}", f.extension())), f)),
        })
    }

    /// Refuse two outputs on one file (`-o x.json --ply x.json`, or through a link): the
    /// second would silently replace the first.
    fn check_distinct(&self) -> Result<()> {
        let mut all = vec![self.labels.clone()];
        all.extend(self.glb.clone());
        if let Some(p) = &self.obj {
            all.extend([p.clone(), p.with_extension("mtl")]);
        }
        all.extend(self.ply.as_ref().map(|(p, _)| p.clone()));
        all.extend(self.png.clone());
        all.extend(self.text.as_ref().map(|(p, _)| p.clone()));
        let refs: Vec<&Path> = all.iter().map(PathBuf::as_path).collect();
        crate::atomic::check_distinct(&refs)
    }

    /// A single mesh: labels.json at `-o`, bare flags beside it named after the mesh.
    fn single(args: &PredictArgs, mesh: &Path) -> Result<Self> {
        let dir = match args.output.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let mut t = Self::in_dir(&dir, &file_stem(mesh), args, false)?;
        t.labels = args.output.clone();
        Ok(t)
    }
}

/// Write labels.json and every asked-for file of one labelled mesh; returns the paths written.
pub fn write_outputs(
    t: &Targets,
    labels: &Labels,
    input: &InputMesh,
    up: UpAxis,
    name: &str,
) -> Result<Vec<PathBuf>> {
    t.check_distinct()?;
    let m = Labelled::new(input, &labels.labels, &labels.classes, &t.labels)?;
    crate::atomic::write_json(&t.labels, labels)?;
    let mut written = vec![t.labels.clone()];
    if let Some(p) = &t.glb {
        output::glb::write(p, &m, name)?;
        written.push(p.clone());
    }
    if let Some(p) = &t.obj {
        output::obj::write(p, &m)?;
        written.extend([p.clone(), p.with_extension("mtl")]);
    }
    if let Some((p, colors)) = &t.ply {
        output::ply::write(p, &m, *colors)?;
        written.push(p.clone());
    }
    if let Some(p) = &t.png {
        // The views assume y up; turn the file for the picture only.
        let found = labels.up.as_deref().and_then(Candidate::from_name);
        let fixed = Candidate::axis(up.fixed().unwrap_or(Up::PosY));
        let upright = turn_to(input, &found.unwrap_or(fixed));
        let m = Labelled {
            mesh: &upright,
            ..m
        };
        output::png::write(p, &m, name)?;
        written.push(p.clone());
    }
    if let Some((p, f)) = &t.text {
        output::txt::write(p, &labels.labels, *f)?;
        written.push(p.clone());
    }
    Ok(written)
}

fn file_stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mesh".into())
}

/// Run `met predict`.
pub fn run(args: &PredictArgs) -> Result<()> {
    match args.meshes.as_slice() {
        [one] if !one.is_dir() => run_one(args, one),
        _ => run_many(args),
    }
}

fn run_one(args: &PredictArgs, mesh: &Path) -> Result<()> {
    let t0 = std::time::Instant::now();
    let targets = Targets::single(args, mesh)?;
    let predictor = Predictor::new(args)?;
    let (labels, input) = predictor.predict(mesh)?;
    let written = write_outputs(&targets, &labels, &input, predictor.up, &file_stem(mesh))?;
    eprintln!(
        "met: labelled {} faces of {} in {:.2} s -> {}",
        labels.labels.len(),
        mesh.display(),
        t0.elapsed().as_secs_f64(),
        written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

/// One mesh's line of summary.json.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeshSummary {
    pub mesh: String,
    /// Input faces; absent when the mesh failed.
    pub faces: Option<usize>,
    pub seconds: f64,
    /// histogram: [classes] input faces given each class
    pub histogram: Vec<usize>,
    pub outputs: Vec<String>,
    pub error: Option<String>,
}

/// `<OUT>/summary.json` of a folder run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    pub model: String,
    pub classes: Vec<String>,
    pub legend: Vec<LegendEntry>,
    pub meshes: usize,
    pub failed: usize,
    pub seconds: f64,
    pub per_mesh: Vec<MeshSummary>,
}

pub const SUMMARY_FILE: &str = "summary.json";

/// Label one mesh of a folder run and write its files; a failure is kept in the summary.
fn label_one(predictor: &Predictor, mesh: &Path, t: &Targets, up: UpAxis) -> MeshSummary {
    let start = std::time::Instant::now();
    let result = predictor.predict(mesh).and_then(|(labels, input)| {
        let written = write_outputs(t, &labels, &input, up, &file_stem(mesh))?;
        Ok((labels, written))
    });
    let mut s = MeshSummary {
        mesh: mesh.display().to_string(),
        faces: None,
        seconds: 0.0,
        histogram: Vec::new(),
        outputs: Vec::new(),
        error: None,
    };
    match result {
        Ok((labels, written)) => {
            let mut h = vec![0; predictor.classes().len()];
            for &l in &labels.labels {
                h[l as usize] += 1;
            }
            s.faces = Some(labels.labels.len());
            s.histogram = h;
            s.outputs = written.iter().map(|p| p.display().to_string()).collect();
        }
        Err(e) => s.error = Some(e.to_string()),
    }
    s.seconds = start.elapsed().as_secs_f64();
    s
}

/// The meshes of the inputs: files as given, folders' mesh files sorted by name.
fn collect_meshes(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let rd = std::fs::read_dir(p).map_err(|e| Error::io(p, e))?;
            let mut found: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && crate::mesh::is_mesh_file(f))
                .collect();
            if found.is_empty() {
                return Err(Error::input(
                    p,
                    format!(
                        "no mesh files ({}) in this folder",
                        crate::mesh::EXTENSIONS.join(", ")
                    ),
                ));
            }
            found.sort();
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// Output stems: the file stem, or the whole file name (dots as `_`) where two meshes share one.
fn output_stems(meshes: &[PathBuf]) -> Vec<String> {
    let stems: Vec<String> = meshes.iter().map(|m| file_stem(m)).collect();
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for s in &stems {
        *seen.entry(s).or_default() += 1;
    }
    meshes
        .iter()
        .zip(&stems)
        .map(|(m, s)| {
            if seen[s.as_str()] > 1 {
                mesh_name(m).replace('.', "_")
            } else {
                s.clone()
            }
        })
        .collect()
}

fn run_many(args: &PredictArgs) -> Result<()> {
    use rayon::prelude::*;
    let t0 = std::time::Instant::now();
    let meshes = collect_meshes(&args.meshes)?;
    if args.output.is_file() {
        return Err(Error::input(
            &args.output,
            "is a file: with several meshes or a folder, -o names the output folder",
        ));
    }
    let stems = output_stems(&meshes);
    let targets = stems
        .iter()
        .map(|s| Targets::in_dir(&args.output, s, args, true))
        .collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(&args.output).map_err(|e| Error::io(&args.output, e))?;
    let predictor = Predictor::new(args)?;
    let pb = crate::prep::command::progress(meshes.len());
    let one = |(mesh, t): (&PathBuf, &Targets)| {
        let s = label_one(&predictor, mesh, t, predictor.up);
        if let Some(e) = &s.error {
            pb.suspend(|| eprintln!("met: {e}"));
        }
        pb.inc(1);
        s
    };
    let per_mesh = crate::prep::command::with_jobs(args.jobs, || {
        meshes.par_iter().zip(&targets).map(one).collect::<Vec<_>>()
    })?;
    pb.finish_and_clear();
    let failed = per_mesh.iter().filter(|m| m.error.is_some()).count();
    let summary = Summary {
        model: predictor.origin().to_string(),
        classes: predictor.classes().to_vec(),
        legend: output::legend(predictor.classes()),
        meshes: meshes.len(),
        failed,
        seconds: t0.elapsed().as_secs_f64(),
        per_mesh,
    };
    let path = args.output.join(SUMMARY_FILE);
    crate::atomic::write_json(&path, &summary)?;
    eprintln!(
        "met predict: {} meshes, {} labelled, {failed} failed, {:.1} s -> {}",
        meshes.len(),
        meshes.len() - failed,
        summary.seconds,
        path.display()
    );
    if failed > 0 {
        return Err(Error::invalid(format!(
            "{failed} of {} meshes failed (listed in {})",
            meshes.len(),
            path.display()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_stems_get_their_extension() {
        let m = ["a/x.obj", "b/x.stl", "y.ply"].map(PathBuf::from);
        assert_eq!(output_stems(&m), ["x_obj", "x_stl", "y"]);
    }
}
