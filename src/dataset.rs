//! Data set layouts (DESIGN.md section 2), detected by [`Dataset::open`]:
//!
//! * **MeshCNN**: `train/*.obj`, `test/*.obj`, `seg/<stem>.eseg` (one 1-based label per edge, in
//!   [`meshcnn_edges`] order), `sseg/<stem>.seseg`, optional `classes.txt` (label ids). Face
//!   labels come from edge labels by [`meshcnn_face_labels`]. Split = the folder.
//! * **COSEG** (original release): `shapes/<stem>.off` + `gt/<stem>.seg`, one 1-based label per
//!   face. COSEG has no split: every mesh goes to split `train`. The parent of one such class
//!   folder (e.g. `coseg_original_sample/` holding `chairs/`) is accepted too.
//! * **Generic**: `<split>/<stem>.{obj,ply,off}` (or meshes directly in the root: split `train`)
//!   with `<stem>.txt` (one 0-based label per line) or `<stem>.json` (a JSON array of 0-based
//!   labels) beside each mesh, one label per face of the file in file order; -1 marks an
//!   unlabelled face. Optional `classes.txt` in the root: one class name per line.

use crate::error::{Error, Result};
use crate::mesh::{is_mesh_file, InputMesh};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// MeshCNN's edge order: walk faces in file order, take edges (f0,f1), (f1,f2), (f2,f0), sort
/// each pair; an edge not seen before gets the next id.
/// edges: [num_edges] of sorted vertex pairs
pub fn meshcnn_edges(faces: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut seen = std::collections::HashSet::with_capacity(faces.len() * 2);
    let mut edges = Vec::with_capacity(faces.len() * 3 / 2);
    for f in faces {
        for i in 0..3 {
            let (a, b) = (f[i], f[(i + 1) % 3]);
            let e = [a.min(b), a.max(b)];
            if seen.insert(e) {
                edges.push(e);
            }
        }
    }
    edges
}

/// Face labels from MeshCNN edge labels: the label held by at least two of the face's three
/// edges; if all three differ, the label of edge (f0,f1).
/// `edge_labels`: [num_edges] in [`meshcnn_edges`] order. labels: [F]
pub fn meshcnn_face_labels(faces: &[[u32; 3]], edge_labels: &[i64]) -> Vec<i64> {
    let mut id = std::collections::HashMap::with_capacity(faces.len() * 2);
    for (k, e) in meshcnn_edges(faces).into_iter().enumerate() {
        id.insert(e, k);
    }
    faces
        .iter()
        .map(|f| {
            let l = [0, 1, 2].map(|i| {
                let (a, b) = (f[i], f[(i + 1) % 3]);
                edge_labels[id[&[a.min(b), a.max(b)]]]
            });
            if l[1] == l[2] {
                l[1]
            } else {
                l[0] // l0 == l1, l0 == l2, or all differ: edge (f0,f1) decides
            }
        })
        .collect()
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    MeshCnn,
    Coseg,
    Generic,
}

impl Layout {
    pub fn name(self) -> &'static str {
        match self {
            Layout::MeshCnn => "meshcnn",
            Layout::Coseg => "coseg",
            Layout::Generic => "generic",
        }
    }
}

/// One labelled mesh of a data set.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    pub mesh: PathBuf,
    /// The label file; `None` when it is missing (the item then fails to prepare).
    pub labels: Option<PathBuf>,
    pub split: String,
    pub stem: String,
    /// Mesh path relative to the data set root, `/`-separated.
    pub source: String,
}

/// A data set found on disk.
#[derive(Debug, Clone)]
pub struct Dataset {
    pub root: PathBuf,
    pub layout: Layout,
    /// Class names; index = 0-based label.
    pub classes: Vec<String>,
    /// Raw label ids of MeshCNN classes (index = 0-based label); empty for other layouts.
    class_ids: Vec<i64>,
    /// Sorted by split, then file name.
    pub items: Vec<Item>,
}

const LAYOUTS_EXPECTED: &str = "expected one of: MeshCNN (train/*.obj, test/*.obj, seg/*.eseg), \
COSEG (shapes/*.off + gt/*.seg), generic (<split>/<stem>.obj|ply|off + <stem>.txt|json labels)";

/// What a folder given to `met prep` holds: one data set, or several side by side (MeshCNN's
/// download: `coseg_aliens/ coseg_chairs/ coseg_vases/`; the original COSEG release: `chairs/
/// vases/ tele-aliens/`), each a MeshCNN or COSEG folder of its own.
#[derive(Debug, Clone)]
pub enum Contents {
    One(Dataset),
    /// (set name = folder name, its folder), sorted by name.
    Several(Vec<(String, PathBuf)>),
}

impl Contents {
    /// Detect what `root` holds. Several sets: two or more MeshCNN or COSEG subfolders, or a
    /// single MeshCNN one (a single COSEG subfolder is that set, as [`Dataset::open`] reads it).
    pub fn open(root: &Path) -> Result<Self> {
        if !root.is_dir() {
            return Err(Error::input(root, "not a folder"));
        }
        if Layout::of_root(root).is_some() {
            return Dataset::open(root).map(Contents::One);
        }
        let sets: Vec<(String, PathBuf, Layout)> = subdirs(root)?
            .into_iter()
            .filter_map(|d| Layout::of_root(&d).map(|l| (file_name(&d), d, l)))
            .collect();
        match sets.as_slice() {
            [] | [(_, _, Layout::Coseg)] => Dataset::open(root).map(Contents::One),
            _ => Ok(Contents::Several(
                sets.into_iter().map(|(n, d, _)| (n, d)).collect(),
            )),
        }
    }
}

impl Layout {
    /// The layout of a folder that is itself a MeshCNN or COSEG data set root.
    pub fn of_root(dir: &Path) -> Option<Layout> {
        if dir.join("seg").is_dir() && (dir.join("train").is_dir() || dir.join("test").is_dir()) {
            Some(Layout::MeshCnn)
        } else if dir.join("shapes").is_dir() && dir.join("gt").is_dir() {
            Some(Layout::Coseg)
        } else {
            None
        }
    }
}

impl Dataset {
    /// Detect the layout of `root` and list its meshes.
    pub fn open(root: &Path) -> Result<Self> {
        if !root.is_dir() {
            return Err(Error::input(root, "not a folder"));
        }
        match Layout::of_root(root) {
            Some(Layout::MeshCnn) => return Self::open_meshcnn(root),
            Some(_) => return Self::open_coseg(root, root),
            None => {}
        }
        let coseg_sets: Vec<PathBuf> = subdirs(root)?
            .into_iter()
            .filter(|d| Layout::of_root(d) == Some(Layout::Coseg))
            .collect();
        match coseg_sets.len() {
            0 => {}
            1 => return Self::open_coseg(root, &coseg_sets[0]),
            _ => {
                let names: Vec<String> = coseg_sets.iter().map(|d| file_name(d)).collect();
                return Err(Error::input(
                    root,
                    format!(
                        "holds several COSEG sets ({}): `met prep` prepares each into its own \
                         folder; `Dataset::open` reads one",
                        names.join(", ")
                    ),
                ));
            }
        }
        let ds = Self::open_generic(root)?;
        if ds.items.iter().any(|i| i.labels.is_some()) {
            return Ok(ds);
        }
        Err(Error::input(
            root,
            format!("no labelled meshes found; {LAYOUTS_EXPECTED}"),
        ))
    }

    fn open_meshcnn(root: &Path) -> Result<Self> {
        let mut items = Vec::new();
        for split in ["train", "test"] {
            let dir = root.join(split);
            if !dir.is_dir() {
                continue;
            }
            for mesh in files(&dir, |p| has_ext(p, "obj"))? {
                let stem = file_stem(&mesh);
                let eseg = root.join("seg").join(format!("{stem}.eseg"));
                items.push(Item {
                    labels: eseg.is_file().then_some(eseg),
                    source: format!("{split}/{}", file_name(&mesh)),
                    split: split.into(),
                    stem,
                    mesh,
                });
            }
        }
        let classes_txt = root.join("classes.txt");
        let class_ids: Vec<i64> = if classes_txt.is_file() {
            read_ints(&classes_txt)?
        } else {
            let mut ids = BTreeSet::new();
            for item in &items {
                // An unreadable label file fails its own mesh later, not the whole data set.
                if let Some(Ok(l)) = item.labels.as_deref().map(read_ints) {
                    ids.extend(l);
                }
            }
            ids.into_iter().collect()
        };
        Ok(Self {
            root: root.to_path_buf(),
            layout: Layout::MeshCnn,
            classes: class_ids.iter().map(|c| c.to_string()).collect(),
            class_ids,
            items,
        })
    }

    fn open_coseg(root: &Path, set: &Path) -> Result<Self> {
        let prefix = if set == root {
            String::new()
        } else {
            format!("{}/", file_name(set))
        };
        let mut items = Vec::new();
        let mut max_id = 0;
        for mesh in files(&set.join("shapes"), |p| has_ext(p, "off"))? {
            let stem = file_stem(&mesh);
            let seg = set.join("gt").join(format!("{stem}.seg"));
            if let Ok(l) = read_ints(&seg) {
                max_id = max_id.max(l.into_iter().max().unwrap_or(0));
            }
            items.push(Item {
                labels: seg.is_file().then_some(seg),
                source: format!("{prefix}shapes/{}", file_name(&mesh)),
                split: "train".into(),
                stem,
                mesh,
            });
        }
        Ok(Self {
            root: root.to_path_buf(),
            layout: Layout::Coseg,
            classes: (1..=max_id).map(|c| c.to_string()).collect(),
            class_ids: Vec::new(),
            items,
        })
    }

    fn open_generic(root: &Path) -> Result<Self> {
        let mut items = Vec::new();
        let mut dirs = vec![(root.to_path_buf(), "train".to_string(), String::new())];
        for d in subdirs(root)? {
            let name = file_name(&d);
            dirs.push((d, name.clone(), format!("{name}/")));
        }
        let mut max_label = -1;
        for (dir, split, prefix) in dirs {
            for mesh in files(&dir, is_mesh_file)? {
                let stem = file_stem(&mesh);
                let labels = ["txt", "json"]
                    .iter()
                    .map(|e| dir.join(format!("{stem}.{e}")))
                    .find(|p| p.is_file());
                if let Some(Ok(l)) = labels.as_deref().map(read_generic) {
                    max_label = max_label.max(l.into_iter().max().unwrap_or(-1));
                }
                items.push(Item {
                    labels,
                    source: format!("{prefix}{}", file_name(&mesh)),
                    split: split.clone(),
                    stem,
                    mesh,
                });
            }
        }
        let classes_txt = root.join("classes.txt");
        let classes: Vec<String> = if classes_txt.is_file() {
            std::fs::read_to_string(&classes_txt)
                .map_err(|e| Error::io(&classes_txt, e))?
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .map(String::from)
                .collect()
        } else {
            (0..=max_label).map(|c| c.to_string()).collect()
        };
        Ok(Self {
            root: root.to_path_buf(),
            layout: Layout::Generic,
            classes,
            class_ids: Vec::new(),
            items,
        })
    }

    /// 0-based labels of every face of `input` (the mesh read from `item.mesh`), -1 where a
    /// face is unlabelled. labels: [input faces]
    pub fn read_labels(&self, item: &Item, input: &InputMesh) -> Result<Vec<i64>> {
        let path = item
            .labels
            .as_ref()
            .ok_or_else(|| Error::input(&item.mesh, "no label file found for this mesh"))?;
        let nf = input.faces.len();
        let count_err = |n: usize, what: &str| {
            Error::input(
                path,
                format!("{n} labels, but the mesh {} has {nf} {what}", item.source),
            )
        };
        let nc = self.classes.len() as i64;
        let labels: Vec<i64> = match self.layout {
            Layout::MeshCnn => {
                let mut tris = Vec::with_capacity(nf);
                for (i, f) in input.faces.iter().enumerate() {
                    match f.as_slice() {
                        &[a, b, c] => tris.push([a, b, c]),
                        _ => {
                            return Err(Error::input(
                                &item.mesh,
                                format!("face {i} is not a triangle (MeshCNN meshes must be)"),
                            ))
                        }
                    }
                }
                let ids = read_ints(path)?;
                let ne = meshcnn_edges(&tris).len();
                if ids.len() != ne {
                    return Err(Error::input(
                        path,
                        format!(
                            "{} edge labels, but the mesh {} has {ne} edges",
                            ids.len(),
                            item.source
                        ),
                    ));
                }
                let mut edge_labels = Vec::with_capacity(ids.len());
                for (k, id) in ids.iter().enumerate() {
                    let c = self.class_ids.iter().position(|c| c == id).ok_or_else(|| {
                        Error::input(path, format!("line {}: label {id} is not a class", k + 1))
                    })?;
                    edge_labels.push(c as i64);
                }
                meshcnn_face_labels(&tris, &edge_labels)
            }
            Layout::Coseg => {
                let ids = read_ints(path)?;
                if ids.len() != nf {
                    return Err(count_err(ids.len(), "faces"));
                }
                if let Some(k) = ids.iter().position(|&l| l < 1 || l > nc) {
                    return Err(Error::input(
                        path,
                        format!("line {}: label {} outside 1..={nc}", k + 1, ids[k]),
                    ));
                }
                ids.into_iter().map(|l| l - 1).collect()
            }
            Layout::Generic => {
                let ls = read_generic(path)?;
                if ls.len() != nf {
                    return Err(count_err(ls.len(), "faces"));
                }
                if let Some(k) = ls.iter().position(|&l| l < -1 || l >= nc) {
                    return Err(Error::input(
                        path,
                        format!(
                            "label {} of face {k} outside -1..{} ({nc} classes)",
                            ls[k],
                            nc - 1
                        ),
                    ));
                }
                ls
            }
        };
        Ok(labels)
    }
}

/// One integer per line (blank lines ignored; extra columns are an error).
pub fn read_ints(path: &Path) -> Result<Vec<i64>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_ints(&text).map_err(|m| Error::input(path, m))
}

fn parse_ints(text: &str) -> std::result::Result<Vec<i64>, String> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let v = l
                .trim()
                .parse::<i64>()
                .map_err(|_| format!("line {}: `{}` is not an integer label", i + 1, l.trim()))?;
            check_label(v).map_err(|m| format!("line {}: {m}", i + 1))
        })
        .collect()
}

/// A label id within -1..MAX_CLASSES: the class list is built from the largest id, so one
/// stray large number would otherwise make a billion classes.
fn check_label(v: i64) -> std::result::Result<i64, String> {
    use crate::limits::MAX_CLASSES;
    if (-1..MAX_CLASSES as i64).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "label {v} outside -1..{MAX_CLASSES} (the most classes accepted)"
        ))
    }
}

/// Generic label file: `.json` holds a JSON array of integers, anything else one per line.
fn read_generic(path: &Path) -> Result<Vec<i64>> {
    if has_ext(path, "json") {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let labels = serde_json::from_str::<Vec<i64>>(&text)
            .map_err(|e| Error::input(path, format!("expected a JSON array of integers: {e}")))?;
        labels
            .into_iter()
            .enumerate()
            .map(|(i, v)| check_label(v).map_err(|m| Error::input(path, format!("entry {i}: {m}"))))
            .collect()
    } else {
        read_ints(path)
    }
}

fn has_ext(p: &Path, ext: &str) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn file_stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Files of `dir` (not recursive) that pass `keep`, sorted by name.
fn files(dir: &Path, keep: impl Fn(&Path) -> bool) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let p = e.map_err(|e| Error::io(dir, e))?.path();
        if p.is_file() && keep(&p) {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

/// Sub-folders of `dir` not starting with `.`, sorted by name.
fn subdirs(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let p = e.map_err(|e| Error::io(dir, e))?.path();
        if p.is_dir() && !file_name(&p).starts_with('.') {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_edge_order() {
        let e = super::meshcnn_edges(&[[0, 1, 2], [2, 1, 3]]);
        assert_eq!(e, vec![[0, 1], [1, 2], [0, 2], [1, 3], [2, 3]]);
    }

    #[test]
    fn face_label_vote() {
        // Edges: (0,1)=0 (1,2)=1 (0,2)=2 (1,3)=3 (2,3)=4
        let faces = [[0, 1, 2], [2, 1, 3]];
        // Face 0: edges 0,1,2 labelled 5,7,7 -> 7. Face 1: edges 1,3,4 labelled 7,8,9 -> all
        // differ -> label of its edge (f0,f1) = (2,1) = edge 1 -> 7.
        assert_eq!(meshcnn_face_labels(&faces, &[5, 7, 7, 8, 9]), vec![7, 7]);
        // Face 0 with labels 4,4,6 -> 4.
        assert_eq!(meshcnn_face_labels(&faces, &[4, 4, 6, 4, 4]), vec![4, 4]);
    }

    #[test]
    fn ints_errors_name_the_line() {
        assert_eq!(parse_ints("1\n\n2\n").unwrap(), vec![1, 2]);
        assert!(parse_ints("1\nx\n").unwrap_err().contains("line 2"));
    }
}
