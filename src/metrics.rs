//! Segmentation metrics (DESIGN.md section 6), accumulated mesh by mesh.
//!
//! * `area_accuracy`: per mesh, the area of the correctly labelled faces over the area of the
//!   labelled faces; averaged over meshes (the MeT paper's metric).
//! * `face_accuracy`: correctly labelled faces over labelled faces, pooled over all meshes.
//! * `iou[c]`: faces of class `c` in both truth and prediction over faces in either, pooled
//!   over all meshes (face counts); `mean_iou` averages the classes that occur in truth or
//!   prediction.
//! * `soft_edge_accuracy`: MeshCNN's segmentation accuracy, per mesh then averaged over the
//!   meshes that have a `.seseg` file. MeshCNN labels edges: an edge is correct when the soft
//!   label of its predicted class is > 0, and edges are weighted by a third of the area of each
//!   adjacent face over the mesh area. We predict faces, so an edge takes its prediction from
//!   its adjacent faces: each adjacent face whose predicted class has soft label > 0 credits
//!   1 / (number of adjacent faces) of the edge. With the prediction of a face constant on its
//!   edges this is exactly MeshCNN's rule when both faces agree.
//! * `confusion[t][p]`: labelled faces of true class `t` predicted as `p`.

use std::collections::HashMap;

/// Running sums over meshes.
#[derive(Debug, Clone)]
pub struct Metrics {
    num_classes: usize,
    meshes: usize,
    area_acc_sum: f64,
    faces: u64,
    faces_correct: u64,
    confusion: Vec<Vec<u64>>,
    soft_edge_sum: f64,
    soft_edge_meshes: usize,
}

/// The figures of a finished accumulation, as `met eval` prints them.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    pub meshes: usize,
    pub faces: u64,
    pub area_accuracy: f64,
    pub face_accuracy: f64,
    /// Per class; `None` for a class absent from both truth and prediction.
    pub iou: Vec<Option<f64>>,
    pub mean_iou: f64,
    /// `None` when no mesh had a `.seseg` file.
    pub soft_edge_accuracy: Option<f64>,
    pub soft_edge_meshes: usize,
    pub confusion: Vec<Vec<u64>>,
}

/// One mesh as the metrics see it. Slices cover the real faces only (F entries).
pub struct MeshPrediction<'a> {
    /// 0-based truth, -1 = unlabelled (skipped).
    pub labels: &'a [i64],
    pub predicted: &'a [u32],
    pub area: &'a [f32],
}

impl Metrics {
    pub fn new(num_classes: usize) -> Self {
        Self {
            num_classes,
            meshes: 0,
            area_acc_sum: 0.0,
            faces: 0,
            faces_correct: 0,
            confusion: vec![vec![0; num_classes]; num_classes],
            soft_edge_sum: 0.0,
            soft_edge_meshes: 0,
        }
    }

    /// Add one mesh. A mesh without labelled faces (or of zero labelled area) adds nothing.
    pub fn add(&mut self, m: &MeshPrediction) {
        let (mut area, mut area_ok) = (0f64, 0f64);
        let mut any = false;
        for ((&t, &p), &a) in m.labels.iter().zip(m.predicted).zip(m.area) {
            if t < 0 || t as usize >= self.num_classes {
                continue;
            }
            any = true;
            let ok = t as u32 == p;
            area += a as f64;
            self.faces += 1;
            if ok {
                area_ok += a as f64;
                self.faces_correct += 1;
            }
            if (p as usize) < self.num_classes {
                self.confusion[t as usize][p as usize] += 1;
            }
        }
        if any && area > 0.0 {
            self.meshes += 1;
            self.area_acc_sum += area_ok / area;
        }
    }

    /// Add one mesh's soft-edge accuracy (from [`soft_edge_accuracy`]).
    pub fn add_soft_edge(&mut self, acc: f64) {
        self.soft_edge_sum += acc;
        self.soft_edge_meshes += 1;
    }

    pub fn area_accuracy(&self) -> f64 {
        if self.meshes == 0 {
            0.0
        } else {
            self.area_acc_sum / self.meshes as f64
        }
    }

    pub fn summary(&self) -> Summary {
        let c = self.num_classes;
        let iou: Vec<Option<f64>> = (0..c)
            .map(|k| {
                let tp = self.confusion[k][k];
                let fn_: u64 = self.confusion[k].iter().sum::<u64>() - tp;
                let fp: u64 = (0..c).map(|t| self.confusion[t][k]).sum::<u64>() - tp;
                let union = tp + fn_ + fp;
                (union > 0).then(|| tp as f64 / union as f64)
            })
            .collect();
        let present: Vec<f64> = iou.iter().flatten().copied().collect();
        Summary {
            meshes: self.meshes,
            faces: self.faces,
            area_accuracy: self.area_accuracy(),
            face_accuracy: if self.faces == 0 {
                0.0
            } else {
                self.faces_correct as f64 / self.faces as f64
            },
            mean_iou: if present.is_empty() {
                0.0
            } else {
                present.iter().sum::<f64>() / present.len() as f64
            },
            iou,
            soft_edge_accuracy: (self.soft_edge_meshes > 0)
                .then(|| self.soft_edge_sum / self.soft_edge_meshes as f64),
            soft_edge_meshes: self.soft_edge_meshes,
            confusion: self.confusion.clone(),
        }
    }
}

/// MeshCNN's soft-edge accuracy of one mesh (see the module docs).
/// faces: [F] (vertex triples, file order), predicted: [F], area: [F],
/// soft: [edges][classes] in MeshCNN edge order (`dataset::meshcnn_edges`).
/// Errors when the soft labels do not match the mesh's edges.
pub fn soft_edge_accuracy(
    faces: &[[u32; 3]],
    predicted: &[u32],
    area: &[f32],
    soft: &[Vec<f32>],
) -> std::result::Result<f64, String> {
    let edges = crate::dataset::meshcnn_edges(faces);
    if edges.len() != soft.len() {
        return Err(format!(
            "{} soft-label rows for a mesh with {} edges",
            soft.len(),
            edges.len()
        ));
    }
    if predicted.len() < faces.len() || area.len() < faces.len() {
        return Err("fewer predictions than faces".into());
    }
    let id: HashMap<[u32; 2], usize> = edges.iter().enumerate().map(|(i, &e)| (e, i)).collect();
    // Per edge: summed weight (area / 3 of each adjacent face), adjacent faces, credited faces.
    let mut weight = vec![0f64; edges.len()];
    let mut adjacent = vec![0u32; edges.len()];
    let mut credited = vec![0u32; edges.len()];
    let total: f64 = area[..faces.len()].iter().map(|&a| a as f64).sum();
    if total <= 0.0 {
        return Err("mesh has zero area".into());
    }
    for (fi, f) in faces.iter().enumerate() {
        for i in 0..3 {
            let (a, b) = (f[i], f[(i + 1) % 3]);
            let e = id[&[a.min(b), a.max(b)]];
            weight[e] += area[fi] as f64 / 3.0;
            adjacent[e] += 1;
            let p = predicted[fi] as usize;
            if soft[e].get(p).is_some_and(|&s| s > 0.0) {
                credited[e] += 1;
            }
        }
    }
    let correct: f64 = (0..edges.len())
        .map(|e| weight[e] * credited[e] as f64 / adjacent[e].max(1) as f64)
        .sum();
    Ok(correct / total)
}

/// Parse a MeshCNN `.seseg` file: one row per edge, one float column per class.
pub fn read_seseg(path: &std::path::Path) -> crate::Result<Vec<Vec<f32>>> {
    let text = std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, e))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let row = line
            .split_whitespace()
            .map(|x| x.parse::<f32>())
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| crate::Error::input(path, format!("line {}: {e}", i + 1)))?;
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn accuracies_iou_and_confusion_on_hand_made_predictions() {
        let mut m = Metrics::new(3);
        // Mesh 1: areas 1, 1, 2; face 2 wrong => area acc 0.5, faces 2 of 3.
        m.add(&MeshPrediction {
            labels: &[0, 1, 1],
            predicted: &[0, 1, 2],
            area: &[1.0, 1.0, 2.0],
        });
        // Mesh 2: one unlabelled face (ignored), two correct.
        m.add(&MeshPrediction {
            labels: &[0, -1, 0],
            predicted: &[0, 2, 0],
            area: &[1.0, 5.0, 3.0],
        });
        let s = m.summary();
        assert_eq!(s.meshes, 2);
        assert_eq!(s.faces, 5);
        assert!(close(s.area_accuracy, (0.5 + 1.0) / 2.0));
        assert!(close(s.face_accuracy, 4.0 / 5.0));
        assert_eq!(
            s.confusion,
            vec![vec![3, 0, 0], vec![0, 1, 1], vec![0, 0, 0]]
        );
        // class 0: tp 3, union 3; class 1: tp 1, fn 1 => 1/2; class 2: tp 0, fp 1 => 0.
        assert_eq!(s.iou, vec![Some(1.0), Some(0.5), Some(0.0)]);
        assert!(close(s.mean_iou, 0.5));
        assert_eq!(s.soft_edge_accuracy, None);
    }

    #[test]
    fn absent_class_has_no_iou() {
        let mut m = Metrics::new(3);
        m.add(&MeshPrediction {
            labels: &[0, 1],
            predicted: &[0, 1],
            area: &[1.0, 1.0],
        });
        let s = m.summary();
        assert_eq!(s.iou, vec![Some(1.0), Some(1.0), None]);
        assert!(close(s.mean_iou, 1.0));
    }

    #[test]
    fn soft_edge_accuracy_on_a_strip() {
        // Two triangles [0,1,2], [2,1,3]; edges (MeshCNN order) 01, 12, 02, 13, 23.
        let faces = [[0, 1, 2], [2, 1, 3]];
        let area = [1.0f32, 3.0];
        // Edge 12 is shared; the rest belong to one face each.
        let soft = vec![
            vec![1.0, 0.0], // 01 (face 0)
            vec![1.0, 0.0], // 12 (faces 0 and 1): only class 0 is right
            vec![1.0, 0.0], // 02 (face 0)
            vec![0.0, 1.0], // 13 (face 1)
            vec![0.0, 1.0], // 23 (face 1)
        ];
        // Both predict class 0: face 0's edges all right (3 * 1/3), shared edge gets weight
        // 1/3 + 3/3 with both faces credited; face 1's own edges wrong. Total area 4.
        let acc = soft_edge_accuracy(&faces, &[0, 0], &area, &soft).unwrap();
        assert!(close(acc, (1.0 / 3.0 * 2.0 + (1.0 / 3.0 + 1.0)) / 4.0));
        // Face 1 predicts class 1: its own edges right, shared edge half credited.
        let acc = soft_edge_accuracy(&faces, &[0, 1], &area, &soft).unwrap();
        let shared = (1.0 / 3.0 + 1.0) * 0.5;
        assert!(close(acc, (2.0 / 3.0 + shared + 2.0) / 4.0));
        // All right everywhere when soft labels allow both classes.
        let all = vec![vec![1.0, 0.5]; 5];
        assert!(close(
            soft_edge_accuracy(&faces, &[1, 0], &area, &all).unwrap(),
            1.0
        ));
        // Mismatching soft labels are refused.
        assert!(soft_edge_accuracy(&faces, &[0, 0], &area, &soft[..4]).is_err());
    }
}
