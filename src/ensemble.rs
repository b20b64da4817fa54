//! Ensembles: a directory of trained models whose class probabilities are averaged. Two runs
//! of different recipes disagree on the meshes neither labels well, and their mean beats the
//! better of them on people held out of training (results/run.sh, human_seg).
//!
//! An ensemble directory holds `ensemble.json` and one model directory per member:
//! ```text
//! ensemble.json   {"format": "met-ensemble", "version": 1, "members": ["0", "1"]}
//! 0/              config.json + model.safetensors (a model directory)
//! 1/              ...
//! ```
//! Members are plain model directories inside it (no nesting); they must share classes and
//! prep settings and take the same bundles, so one prepared mesh runs through all of them.
//! The differences allowed are in the columns a member reads: the ensemble is prepared with the
//! most eigenvectors, signature and shape-diameter columns any member reads, and a member
//! prepared with fewer reads the first columns of its bundles. So its columns must be the first
//! of the widest member's: one with fewer eigenvectors reads no signature and no diameter, one
//! with fewer signature columns no diameter.

use crate::checkpoint::{self, LoadedModel, ModelInfo};
use crate::error::{Error, Result};
use candle_core::Device;
use std::path::{Path, PathBuf};

pub const ENSEMBLE_FILE: &str = "ensemble.json";
/// Value of the `format` key of `ensemble.json`.
pub const FORMAT: &str = "met-ensemble";
pub const VERSION: u32 = 1;
/// Most members of an ensemble (each one is a forward pass per mesh).
pub const MAX_MEMBERS: usize = 16;

/// `ensemble.json` of an ensemble directory.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnsembleInfo {
    /// Always "met-ensemble".
    pub format: String,
    pub version: u32,
    /// The members' directory names, inside the ensemble directory.
    pub members: Vec<String>,
}

/// Whether `dir` is an ensemble directory (holds `ensemble.json`).
pub fn is_ensemble(dir: &Path) -> bool {
    dir.join(ENSEMBLE_FILE).is_file()
}

/// Parse and check `ensemble.json` (`path` names it in errors): format, version, 1 to
/// [`MAX_MEMBERS`] members, each a plain name (no path separator, not `.` or `..`), no two
/// alike.
pub fn parse_info(text: &str, path: &Path) -> Result<EnsembleInfo> {
    let bad = |msg: String| Error::input(path, msg);
    let info: EnsembleInfo = serde_json::from_str(text).map_err(|e| {
        bad(format!(
            "not a valid met ensemble: {}",
            crate::error::one_line(e)
        ))
    })?;
    if info.format != FORMAT {
        return Err(bad(format!("format is not `{FORMAT}`")));
    }
    if info.version > VERSION {
        return Err(bad(format!(
            "ensemble version {} is newer than this met",
            info.version
        )));
    }
    if info.members.is_empty() || info.members.len() > MAX_MEMBERS {
        return Err(bad(format!(
            "{} members: an ensemble has 1 to {MAX_MEMBERS}",
            info.members.len()
        )));
    }
    for (i, m) in info.members.iter().enumerate() {
        let plain = Path::new(m).components().count() == 1
            && !m.contains(['/', '\\'])
            && m != "."
            && m != "..";
        if !plain {
            return Err(bad(format!(
                "member `{m}` is not a directory name inside the ensemble"
            )));
        }
        if info.members[..i].contains(m) {
            return Err(bad(format!("member `{m}` is listed twice")));
        }
    }
    Ok(info)
}

/// The member directories of ensemble directory `dir`, in `ensemble.json`'s order.
pub fn member_dirs(dir: &Path) -> Result<Vec<PathBuf>> {
    let path = dir.join(ENSEMBLE_FILE);
    let bytes = crate::atomic::read_limited(&path, crate::atomic::MAX_JSON_BYTES)?;
    crate::atomic::note_input(&path);
    let text = std::str::from_utf8(&bytes)
        .map_err(|_| Error::input(&path, "not a valid met ensemble: not UTF-8 text"))?;
    let info = parse_info(text, &path)?;
    Ok(info.members.iter().map(|m| dir.join(m)).collect())
}

/// Load what `--model DIR` names: an ensemble directory, else a model directory or run folder
/// ([`checkpoint::load`]).
pub fn load(path: &Path, device: &Device) -> Result<LoadedModel> {
    if !is_ensemble(path) {
        return checkpoint::load(path, device);
    }
    let members = member_dirs(path)?
        .iter()
        .map(|m| {
            if is_ensemble(m) {
                return Err(Error::input(m, "an ensemble member cannot be an ensemble"));
            }
            checkpoint::load(m, device)
        })
        .collect::<Result<Vec<_>>>()?;
    combine(
        members,
        &path.join(ENSEMBLE_FILE),
        path.display().to_string(),
    )
}

/// One model of `members` (at least one), averaging their class probabilities: the first
/// member's config, with `class_area` the members' mean, and the prep settings and `in_dim`
/// of the member with the most `--hks` columns. Refuses members that differ in classes, prep
/// settings (but for `hks`) or the bundles they take (`path` names the ensemble in errors).
pub fn combine(members: Vec<LoadedModel>, path: &Path, origin: String) -> Result<LoadedModel> {
    let mut members = members.into_iter();
    let Some(first) = members.next() else {
        return Err(Error::input(path, "an ensemble needs at least one member"));
    };
    let LoadedModel {
        mut info,
        members: mut models,
        ..
    } = first;
    let mut shares = info.class_area.clone();
    let mut summed = 1.0;
    for (i, m) in members.enumerate() {
        check_compatible(&info, &m.info).map_err(|why| {
            Error::input(
                path,
                format!("member {} does not fit member 1: {why}", i + 2),
            )
        })?;
        shares = shares
            .zip(m.info.class_area.as_ref())
            .map(|(s, o)| s.iter().zip(o).map(|(a, b)| a + b).collect());
        summed += 1.0;
        take_widest_prep(&mut info, &m.info);
        models.extend(m.members);
    }
    info.class_area = shares.map(|s| s.iter().map(|x| x / summed).collect());
    Ok(LoadedModel {
        info,
        members: models,
        origin,
    })
}

/// Give `info` (an ensemble's) the prep settings and `in_dim` of `member` where it reads more
/// columns (compared in their order: eigenvectors, then signature, then diameter): the
/// ensemble's bundles carry the most any member reads.
pub fn take_widest_prep(info: &mut ModelInfo, member: &ModelInfo) {
    if member.prep.columns() > info.prep.columns() {
        info.prep = member.prep;
        info.model.in_dim = member.model.in_dim;
    }
}

/// Why model `b` cannot run beside `a` on the same prepared meshes (Ok when it can).
fn check_compatible(a: &ModelInfo, b: &ModelInfo) -> std::result::Result<(), String> {
    if a.classes != b.classes {
        return Err(format!(
            "classes {} against {}",
            b.classes.join(", "),
            a.classes.join(", ")
        ));
    }
    // A member without a signature runs beside one with it, whatever its basis, and beside
    // one with more columns: it reads the first columns of the other's bundles.
    let but_columns = |i: &ModelInfo| crate::prep::PrepSettings {
        eigenvectors: 0,
        hks: 0,
        hks_basis: 0,
        sdf: 0,
        ..i.prep
    };
    if a.prep.hks > 0 && b.prep.hks > 0 && a.prep.signature_basis() != b.prep.signature_basis() {
        return Err("another --hks-basis (config.json `prep`)".into());
    }
    let (ca, cb) = (a.prep.columns(), b.prep.columns());
    let (narrow, wide) = if ca <= cb { (ca, cb) } else { (cb, ca) };
    if !is_first_of(narrow, wide) {
        let [e, h, s] = narrow;
        let [we, wh, ws] = wide;
        return Err(format!(
            "columns 12 + {e} + {h} + {s} (eigenvectors, signature, shape diameter) are not the \
             first of 12 + {we} + {wh} + {ws} (config.json `prep`): a member with fewer \
             eigenvectors reads no signature or diameter, one with fewer signature columns no \
             diameter"
        ));
    }
    if but_columns(a) != but_columns(b) {
        return Err("other prep settings (config.json `prep`)".into());
    }
    let (x, y) = (&a.model, &b.model);
    // The same columns but for the eigenvectors', the signature's and the diameter's
    // (in_dim - E - H - S, summed the other way round so that nothing underflows).
    let (sa, sb): (usize, usize) = (ca.iter().sum(), cb.iter().sum());
    if x.in_dim + sb != y.in_dim + sa || x.max_clusters != y.max_clusters {
        return Err(format!(
            "in_dim {} and max_clusters {} against {} and {}",
            y.in_dim, y.max_clusters, x.in_dim, x.max_clusters
        ));
    }
    Ok(())
}

/// Whether columns `narrow` (eigenvectors, signature, diameter) are the first of `wide`'s:
/// equal up to the first kind it has fewer of, and none of any kind after that.
fn is_first_of(narrow: [usize; 3], wide: [usize; 3]) -> bool {
    match (0..3).find(|&k| narrow[k] != wide[k]) {
        None => true,
        Some(k) => narrow[k] < wide[k] && narrow[k + 1..].iter().all(|&c| c == 0),
    }
}

/// Write ensemble directory `out` from the model directories (or run folders) `inputs`:
/// each one's config.json and model.safetensors copied to `out/<k>/` (k = 0, 1, ...), then
/// `ensemble.json`. The members are loaded first, so a set that does not fit is refused before
/// anything is written.
pub fn write(inputs: &[PathBuf], out: &Path) -> Result<()> {
    if inputs.is_empty() || inputs.len() > MAX_MEMBERS {
        return Err(Error::invalid(format!(
            "{} models: an ensemble has 1 to {MAX_MEMBERS}",
            inputs.len()
        )));
    }
    let dirs = inputs
        .iter()
        .map(|p| checkpoint::resolve(p))
        .collect::<Result<Vec<_>>>()?;
    let loaded = dirs
        .iter()
        .map(|d| checkpoint::load(d, &Device::Cpu))
        .collect::<Result<Vec<_>>>()?;
    combine(loaded, &out.join(ENSEMBLE_FILE), out.display().to_string())?;
    if out.join(checkpoint::CONFIG_FILE).exists() || is_ensemble(out) {
        return Err(Error::input(
            out,
            "is a model directory already; write the ensemble to a new one",
        ));
    }
    let mut names = Vec::new();
    for (k, dir) in dirs.iter().enumerate() {
        let member = out.join(k.to_string());
        if member.exists() && dirs.iter().any(|d| same_dir(d, &member)) {
            return Err(Error::input(&member, "is one of the input models"));
        }
        std::fs::create_dir_all(&member).map_err(|e| Error::io(&member, e))?;
        let files = [
            (checkpoint::CONFIG_FILE, crate::atomic::MAX_JSON_BYTES),
            (checkpoint::WEIGHTS_FILE, crate::limits::MAX_WEIGHTS_BYTES),
        ];
        for (f, limit) in files {
            let bytes = crate::atomic::read_limited(&dir.join(f), limit)?;
            crate::atomic::write_bytes(&member.join(f), &bytes)?;
        }
        names.push(k.to_string());
    }
    let info = EnsembleInfo {
        format: FORMAT.into(),
        version: VERSION,
        members: names,
    };
    crate::atomic::write_json(&out.join(ENSEMBLE_FILE), &info)
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Attention, Config};
    use crate::prep::PrepSettings;

    /// A one-layer model directory at `dir` with two `classes`, its weights the init plus
    /// `offset`, the first class holding `0.5 + offset` of the training area.
    fn model_dir(dir: &Path, classes: [&str; 2], offset: f64) {
        let cfg = Config::small(14, classes.len());
        let mut info = ModelInfo::new(
            cfg,
            PrepSettings::default(),
            classes.iter().map(|c| c.to_string()).collect(),
            Attention::Dense,
        );
        info.model.layers = 1;
        info.class_area = Some(vec![0.5 + offset, 0.5 - offset]);
        checkpoint::testing::write_offset_model(dir, &info, offset);
    }

    /// A one-layer model directory at `dir` with classes x and y, prepared with `prep` (its
    /// in_dim follows), its weights the init plus `offset`.
    fn prep_model_dir(dir: &Path, prep: PrepSettings, offset: f64) {
        let width = crate::features::feature_width(prep.eigenvectors, prep.hks, prep.sdf);
        let mut info = ModelInfo::new(
            Config::small(width, 2),
            prep,
            vec!["x".into(), "y".into()],
            Attention::Dense,
        );
        info.model.layers = 1;
        checkpoint::testing::write_offset_model(dir, &info, offset);
    }

    /// probabilities: [faces][classes] of `model` on the strip bundle.
    fn probabilities(model: &LoadedModel) -> Vec<Vec<f32>> {
        probabilities_on(model, &crate::bundle::tests::strip_bundle())
    }

    /// probabilities: [faces][classes] of `model` on `bundle`.
    fn probabilities_on(model: &LoadedModel, bundle: &crate::bundle::Bundle) -> Vec<Vec<f32>> {
        let logits = crate::views::mean_logits(
            &model.members,
            &[bundle],
            Attention::Dense,
            crate::views::Views::default(),
            &Device::Cpu,
        )
        .unwrap();
        candle_nn::ops::softmax_last_dim(&logits)
            .unwrap()
            .squeeze(0)
            .unwrap()
            .to_vec2()
            .unwrap()
    }

    #[test]
    fn an_ensemble_labels_with_the_mean_of_its_members_probabilities() {
        let tmp = tempfile::tempdir().unwrap();
        let (a, b, out) = (
            tmp.path().join("a"),
            tmp.path().join("b"),
            tmp.path().join("ens"),
        );
        model_dir(&a, ["x", "y"], 0.0);
        model_dir(&b, ["x", "y"], 0.1);
        write(&[a.clone(), b.clone()], &out).unwrap();
        let dev = Device::Cpu;
        let ensemble = load(&out, &dev).unwrap();
        assert_eq!(ensemble.members.len(), 2);
        let (pa, pb) = (
            probabilities(&checkpoint::load(&a, &dev).unwrap()),
            probabilities(&checkpoint::load(&b, &dev).unwrap()),
        );
        assert_ne!(
            pa, pb,
            "the members must differ for the check to mean anything"
        );
        assert_mean_of(&probabilities(&ensemble), &pa, &pb);
        // `--up-score shares` weighs the members' mean class shares.
        let shares = ensemble.info.class_area.as_ref().unwrap();
        assert!((shares[0] - 0.55).abs() < 1e-12 && (shares[1] - 0.45).abs() < 1e-12);
        // A plain model directory still loads as one member.
        assert_eq!(load(&a, &dev).unwrap().members.len(), 1);
        // The ensemble is no place to write another.
        let e = write(std::slice::from_ref(&a), &out)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a model directory already"), "{e}");
    }

    /// A member prepared with `--hks 1` beside one without: the ensemble takes bundles with
    /// the signature column, and the other member reads the columns before it; so does a
    /// member of fewer eigenvectors beside one of more.
    #[test]
    fn a_member_of_fewer_columns_reads_the_columns_before_the_others() {
        let tmp = tempfile::tempdir().unwrap();
        let (a, b, out) = (
            tmp.path().join("a"),
            tmp.path().join("b"),
            tmp.path().join("ens"),
        );
        let prep = PrepSettings {
            eigenvectors: 2,
            ..PrepSettings::default()
        };
        let with_hks = PrepSettings { hks: 1, ..prep };
        prep_model_dir(&a, prep, 0.0);
        prep_model_dir(&b, with_hks, 0.1);
        write(&[a.clone(), b.clone()], &out).unwrap();
        let dev = Device::Cpu;
        let ensemble = load(&out, &dev).unwrap();
        assert_eq!(
            (ensemble.info.prep.hks, ensemble.info.model.in_dim),
            (1, 15)
        );
        // The strip with a signature column, and without it.
        let plain = crate::bundle::tests::strip_bundle();
        let mut signed = plain.clone();
        signed.meta.hks = 1;
        signed.features = plain
            .features
            .chunks_exact(14)
            .enumerate()
            .flat_map(|(i, row)| {
                let h = if i < plain.meta.num_faces {
                    0.3 + i as f32
                } else {
                    0.0
                };
                row.iter().copied().chain([h])
            })
            .collect();
        let pa = probabilities_on(&checkpoint::load(&a, &dev).unwrap(), &plain);
        let pb = probabilities_on(&checkpoint::load(&b, &dev).unwrap(), &signed);
        assert_mean_of(&probabilities_on(&ensemble, &signed), &pa, &pb);
        // A member of more eigenvectors: the one of fewer, without a signature, reads the
        // first of them; with a signature it cannot (its columns follow its eigenvectors).
        let c = tmp.path().join("c");
        let more = PrepSettings {
            eigenvectors: 3,
            ..prep
        };
        prep_model_dir(&c, more, 0.2);
        let wider = load_written(&[a.clone(), c.clone()], &tmp.path().join("ens2"));
        assert_eq!((wider.info.prep, wider.info.model.in_dim), (more, 15));
        // The strip with a third eigenvector (the signature's values will do).
        let mut three = signed.clone();
        (three.meta.eigenvectors, three.meta.hks) = (3, 0);
        let pc = probabilities_on(&checkpoint::load(&c, &dev).unwrap(), &three);
        assert_mean_of(&probabilities_on(&wider, &three), &pa, &pc);
        let e = write(&[b.clone(), c], &tmp.path().join("ens2b"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("12 + 2 + 1 + 0") && e.contains("not the first of 12 + 3 + 0 + 0"),
            "{e}"
        );
        let other_lambda = tmp.path().join("l");
        prep_model_dir(
            &other_lambda,
            PrepSettings {
                lambda: 4.0,
                ..prep
            },
            0.0,
        );
        let e = write(&[a.clone(), other_lambda], &tmp.path().join("ens2c"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("other prep settings"), "{e}");
        // A member without a signature runs beside one with a finer one; two signatures of
        // other bases cannot share the ensemble's columns.
        let finer = PrepSettings {
            hks_basis: 4,
            ..with_hks
        };
        let d = tmp.path().join("d");
        prep_model_dir(&d, finer, 0.2);
        let both = load_written(&[a.clone(), d.clone()], &tmp.path().join("ens3"));
        assert_eq!(both.info.prep, finer);
        let e = write(&[b.clone(), d], &tmp.path().join("ens4"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("another --hks-basis"), "{e}");
        // A basis of E written out is the default basis: the same signature.
        let spelled = PrepSettings {
            hks_basis: prep.eigenvectors,
            ..with_hks
        };
        let f = tmp.path().join("f");
        prep_model_dir(&f, spelled, 0.3);
        write(&[b.clone(), f], &tmp.path().join("ens5")).unwrap();
        // A shape-diameter column after the signature: a member with the signature alone
        // reads the columns before it, one with the diameter alone cannot.
        let with_sdf = PrepSettings { sdf: 1, ..with_hks };
        let g = tmp.path().join("g");
        prep_model_dir(&g, with_sdf, 0.4);
        let both = load_written(&[b, g.clone()], &tmp.path().join("ens6"));
        assert_eq!((both.info.prep, both.info.model.in_dim), (with_sdf, 16));
        let sdf_alone = tmp.path().join("s");
        prep_model_dir(&sdf_alone, PrepSettings { sdf: 1, ..prep }, 0.0);
        let e = write(&[g, sdf_alone], &tmp.path().join("ens7"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("12 + 2 + 0 + 1") && e.contains("first of 12 + 2 + 1 + 1"),
            "{e}"
        );
    }

    /// Each of `mean`'s probabilities is the mean of `x`'s and `y`'s.
    fn assert_mean_of(mean: &[Vec<f32>], x: &[Vec<f32>], y: &[Vec<f32>]) {
        for ((e, x), y) in mean.iter().zip(x).zip(y) {
            for ((e, x), y) in e.iter().zip(x).zip(y) {
                assert!((e - (x + y) / 2.0).abs() < 1e-6, "{e} vs mean of {x}, {y}");
            }
        }
    }

    fn load_written(inputs: &[PathBuf], out: &Path) -> LoadedModel {
        write(inputs, out).unwrap();
        load(out, &Device::Cpu).unwrap()
    }

    #[test]
    fn members_of_other_classes_are_refused_before_anything_is_written() {
        let tmp = tempfile::tempdir().unwrap();
        let (a, b, out) = (
            tmp.path().join("a"),
            tmp.path().join("b"),
            tmp.path().join("ens"),
        );
        model_dir(&a, ["x", "y"], 0.0);
        model_dir(&b, ["x", "z"], 0.0);
        let e = write(&[a, b], &out).unwrap_err().to_string();
        assert!(
            e.contains("member 2 does not fit member 1: classes x, z"),
            "{e}"
        );
        assert!(!out.exists());
        assert!(write(&[], &out).is_err());
    }

    #[test]
    fn ensemble_json_names_only_member_directories_inside_it() {
        let path = Path::new("e/ensemble.json");
        let json = |members: &str| {
            format!(r#"{{"format": "met-ensemble", "version": 1, "members": {members}}}"#)
        };
        assert_eq!(
            parse_info(&json(r#"["0", "1"]"#), path).unwrap().members,
            ["0", "1"]
        );
        for (members, says) in [
            (r#"[]"#, "0 members"),
            (r#"["../x"]"#, "not a directory name inside"),
            (r#"["/abs"]"#, "not a directory name inside"),
            (r#"[".."]"#, "not a directory name inside"),
            (r#"["a", "a"]"#, "listed twice"),
        ] {
            let e = parse_info(&json(members), path).unwrap_err().to_string();
            assert!(
                e.contains("e/ensemble.json") && e.contains(says),
                "{members}: {e}"
            );
        }
        let many: Vec<String> = (0..=MAX_MEMBERS).map(|k| format!("\"{k}\"")).collect();
        let e = parse_info(&json(&format!("[{}]", many.join(","))), path).unwrap_err();
        assert!(e.to_string().contains("an ensemble has 1 to"), "{e}");
        let e = parse_info(r#"{"format": "x", "version": 1, "members": ["0"]}"#, path);
        assert!(e.unwrap_err().to_string().contains("format is not"));
    }

    #[test]
    fn an_ensemble_member_that_is_an_ensemble_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let (a, inner, outer) = (
            tmp.path().join("a"),
            tmp.path().join("outer/0"),
            tmp.path().join("outer"),
        );
        model_dir(&a, ["x", "y"], 0.0);
        write(std::slice::from_ref(&a), &inner).unwrap();
        let info = EnsembleInfo {
            format: FORMAT.into(),
            version: VERSION,
            members: vec!["0".into()],
        };
        crate::atomic::write_json(&outer.join(ENSEMBLE_FILE), &info).unwrap();
        let e = load(&outer, &Device::Cpu).err().unwrap().to_string();
        assert!(e.contains("cannot be an ensemble"), "{e}");
    }
}
