//! The two detectors' own output decoders (NanoDet's GFL heads, CenterNet's in-graph top-k) and
//! class-wise non-maximum suppression. Boxes come out in the model's input pixels.

use crate::coco::COCO_NUM_CLASSES;
use crate::detector::engine::OutputTensor;
use crate::error::PerceptionError;

/// A decoded box in model-input pixels (x0, y0, x1, y1), before NMS and rescaling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawBox {
    pub class_id: u16,
    pub score: f32,
    pub bbox: [f32; 4],
}

/// Regression bins per box side of the shipped NanoDet-m (`reg_max` 10: its box heads are
/// `[n², 44]` = 4 sides x 11 bins).
pub const NANODET_BINS: usize = 11;

fn shape_err(what: &str, got: &[usize]) -> PerceptionError {
    PerceptionError::ModelShape {
        what: what.to_string(),
        got: format!("{got:?}"),
    }
}

/// Decodes NanoDet's heads. `outputs` holds, per level, a class tensor `[1, n², 80]` and a
/// box tensor `[1, n², 4 * NANODET_BINS]` in any order; `input` is the square input side.
/// Keeps only `classes` (COCO ids) with score ≥ `min_score`.
/// GFL box decoding (Li et al. 2020, "Generalized Focal Loss", eq. 6): each side's distance is
/// the expectation of the softmax over its bins, times the level's stride.
pub fn decode_nanodet(
    outputs: &[OutputTensor],
    input: usize,
    classes: &[u16],
    min_score: f32,
    out: &mut Vec<RawBox>,
) -> Result<(), PerceptionError> {
    out.clear();
    let cells = |t: &OutputTensor| -> Option<(usize, usize)> {
        match t.shape.as_slice() {
            [1, n, c] | [n, c] if *n > 0 && t.data.len() == n * c => Some((*n, *c)),
            _ => None,
        }
    };
    let mut levels = 0;
    for cls in outputs {
        let Some((n, COCO_NUM_CLASSES)) = cells(cls) else {
            continue;
        };
        let Some(reg) = outputs.iter().find(|r| cells(r) == Some((n, 4 * NANODET_BINS))) else {
            return Err(shape_err(
                "NanoDet box head for a class head of that size",
                &cls.shape,
            ));
        };
        let side = (n as f64).sqrt().round() as usize;
        if side * side != n || side == 0 || !input.is_multiple_of(side) {
            return Err(shape_err(
                "NanoDet level with a square grid dividing the input",
                &cls.shape,
            ));
        }
        levels += 1;
        let stride = (input / side) as f32;
        // The head may or may not end in a sigmoid; raw logits fall outside [0, 1].
        let logits = cls.data.iter().any(|&v| !(0.0..=1.0).contains(&v));
        for cell in 0..n {
            let row = &cls.data[cell * COCO_NUM_CLASSES..(cell + 1) * COCO_NUM_CLASSES];
            for &c in classes {
                let Some(&v) = row.get(c as usize) else { continue };
                let score = if logits { sigmoid(v) } else { v };
                if score.is_nan() || score < min_score {
                    continue;
                }
                let cx = ((cell % side) as f32 + 0.5) * stride;
                let cy = ((cell / side) as f32 + 0.5) * stride;
                let r = &reg.data[cell * 4 * NANODET_BINS..(cell + 1) * 4 * NANODET_BINS];
                let d: [f32; 4] = std::array::from_fn(|k| {
                    gfl_distance(&r[k * NANODET_BINS..(k + 1) * NANODET_BINS]) * stride
                });
                out.push(RawBox {
                    class_id: c,
                    score,
                    bbox: [cx - d[0], cy - d[1], cx + d[2], cy + d[3]],
                });
            }
        }
    }
    if levels == 0 {
        let shapes: Vec<_> = outputs.iter().map(|t| t.shape.clone()).collect();
        return Err(shape_err("NanoDet class heads [1, n², 80]", &shapes.concat()));
    }
    Ok(())
}

fn sigmoid(v: f32) -> f32 {
    1.0 / (1.0 + (-v).exp())
}

/// Expected bin index under the softmax of `bins` (GFL's distribution regression).
fn gfl_distance(bins: &[f32]) -> f32 {
    let m = bins.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if !m.is_finite() {
        return 0.0;
    }
    let (mut z, mut e) = (0.0f32, 0.0f32);
    for (j, &b) in bins.iter().enumerate() {
        let p = (b - m).exp();
        z += p;
        e += p * j as f32;
    }
    e / z
}

/// Reads CenterNet's in-graph detections `[1, k, 6]` = x0, y0, x1, y1, score, class (input
/// pixels). Keeps only `classes` with score ≥ `min_score`.
pub fn decode_centernet(
    outputs: &[OutputTensor],
    classes: &[u16],
    min_score: f32,
    out: &mut Vec<RawBox>,
) -> Result<(), PerceptionError> {
    out.clear();
    let Some(det) = outputs
        .iter()
        .find(|t| matches!(t.shape.as_slice(), [1, k, 6] if t.data.len() == k * 6))
    else {
        let shapes: Vec<_> = outputs.iter().map(|t| t.shape.clone()).collect();
        return Err(shape_err("CenterNet detections [1, k, 6]", &shapes.concat()));
    };
    for r in det.data.chunks_exact(6) {
        let (score, class) = (r[4], r[5]);
        if score.is_nan() || score < min_score || !class.is_finite() || class < 0.0 {
            continue;
        }
        let c = class.round() as u16;
        if classes.contains(&c) {
            out.push(RawBox {
                class_id: c,
                score,
                bbox: [r[0], r[1], r[2], r[3]],
            });
        }
    }
    Ok(())
}

/// Intersection over union of two boxes (x0, y0, x1, y1); 0 for empty boxes.
pub fn iou(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let area = |r: &[f32; 4]| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = iw * ih;
    let union = area(a) + area(b) - inter;
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// Class-wise greedy NMS in place: highest score first, a box is dropped when it overlaps a kept
/// box of its class by more than `iou_threshold`; keeps at most `max_keep`. Non-finite boxes and
/// scores are dropped.
pub fn nms(boxes: &mut Vec<RawBox>, iou_threshold: f32, max_keep: usize) {
    boxes.retain(|b| b.score.is_finite() && b.bbox.iter().all(|v| v.is_finite()));
    boxes.sort_by(|a, b| b.score.total_cmp(&a.score).then(a.class_id.cmp(&b.class_id)));
    let mut kept = 0;
    for i in 0..boxes.len() {
        if kept >= max_keep {
            break;
        }
        let cand = boxes[i];
        let overlaps = boxes[..kept]
            .iter()
            .any(|k| k.class_id == cand.class_id && iou(&k.bbox, &cand.bbox) > iou_threshold);
        if !overlaps {
            boxes[kept] = cand;
            kept += 1;
        }
    }
    boxes.truncate(kept);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(shape: &[usize], data: Vec<f32>) -> OutputTensor {
        OutputTensor {
            name: String::new(),
            shape: shape.to_vec(),
            data,
        }
    }

    #[test]
    fn nanodet_decodes_one_cell_with_gfl_expectation() {
        // One 2x2 level on an 8-px input (stride 4): cell 3 (x=1, y=1) scores chair 0.8.
        let mut cls = vec![0.0; 4 * 80];
        cls[3 * 80 + 56] = 0.8;
        let mut reg = vec![-30.0; 4 * 44];
        // Sides l,t,r,b peak at bins 1, 0, 2, 1 → distances 4, 0, 8, 4 px.
        for (k, bin) in [1usize, 0, 2, 1].iter().enumerate() {
            reg[3 * 44 + k * 11 + bin] = 30.0;
        }
        let outs = [t(&[1, 4, 44], reg), t(&[1, 4, 80], cls)];
        let mut got = Vec::new();
        decode_nanodet(&outs, 8, &[56, 57], 0.3, &mut got).unwrap();
        assert_eq!(got.len(), 1);
        let b = got[0];
        assert_eq!(b.class_id, 56);
        assert!((b.score - 0.8).abs() < 1e-6);
        // Centre (6, 6).
        for (g, w) in b.bbox.iter().zip([2.0, 6.0, 14.0, 10.0]) {
            assert!((g - w).abs() < 1e-3, "{:?}", b.bbox);
        }
    }

    #[test]
    fn nanodet_logits_get_a_sigmoid_and_bad_shapes_are_errors() {
        let mut cls = vec![-10.0; 80];
        cls[61] = 2.0;
        let outs = [t(&[1, 1, 80], cls), t(&[1, 1, 44], vec![0.0; 44])];
        let mut got = Vec::new();
        decode_nanodet(&outs, 32, &[61], 0.5, &mut got).unwrap();
        assert!((got[0].score - sigmoid(2.0)).abs() < 1e-6);
        // Uniform bins: expectation 5 bins x stride 32.
        assert!((got[0].bbox[2] - (16.0 + 160.0)).abs() < 1e-3);
        assert!(decode_nanodet(&outs[..1], 32, &[61], 0.5, &mut got).is_err());
        assert!(decode_nanodet(&[t(&[1, 3, 80], vec![0.0; 240])], 32, &[61], 0.5, &mut got).is_err());
        assert!(decode_nanodet(&[], 32, &[61], 0.5, &mut got).is_err());
    }

    #[test]
    fn centernet_reads_rows_and_skips_nan() {
        let data = vec![
            1.0,
            2.0,
            30.0,
            40.0,
            0.9,
            56.0, //
            0.0,
            0.0,
            1.0,
            1.0,
            f32::NAN,
            56.0, //
            0.0,
            0.0,
            1.0,
            1.0,
            0.9,
            0.0, //
            0.0,
            0.0,
            1.0,
            1.0,
            0.2,
            57.0,
        ];
        let mut got = Vec::new();
        decode_centernet(&[t(&[1, 4, 6], data)], &[56, 57], 0.3, &mut got).unwrap();
        assert_eq!(
            got,
            vec![RawBox {
                class_id: 56,
                score: 0.9,
                bbox: [1.0, 2.0, 30.0, 40.0]
            }]
        );
        assert!(decode_centernet(&[t(&[1, 4, 5], vec![0.0; 20])], &[56], 0.3, &mut got).is_err());
    }

    #[test]
    fn nms_is_class_wise_and_bounded() {
        let b = |c, s, x: f32| RawBox {
            class_id: c,
            score: s,
            bbox: [x, 0.0, x + 10.0, 10.0],
        };
        let mut v = vec![
            b(56, 0.5, 1.0),
            b(56, 0.9, 0.0),
            b(57, 0.8, 0.0),
            b(56, 0.7, 50.0),
            b(56, f32::NAN, 0.0),
        ];
        nms(&mut v, 0.5, 10);
        assert_eq!(v, vec![b(56, 0.9, 0.0), b(57, 0.8, 0.0), b(56, 0.7, 50.0)]);
        nms(&mut v, 0.5, 2);
        assert_eq!(v.len(), 2);
        assert_eq!(iou(&[0.0, 0.0, 0.0, 0.0], &[0.0, 0.0, 0.0, 0.0]), 0.0);
    }
}
