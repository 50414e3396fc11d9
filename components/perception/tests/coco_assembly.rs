//! COCO-style box detections (+ optional masks) → Segmentation.

use th_perception::{
    build_segmenter_with_model, coco_to_segmentation, coco_to_segmentation_with_depth, Backend, CocoAssembly,
    CocoBox, CocoModel, CocoOutput, PerceptionConfig, PerceptionError,
};
use th_types::{Category, Observation, Segmentation, NO_CATEGORY};

const W: usize = 64;
const H: usize = 48;

fn opts(t: f32) -> CocoAssembly {
    CocoAssembly {
        score_threshold: t,
        use_masks: true,
        depth_cut: None,
    }
}

fn bx(class_id: u16, score: f32, bbox: [f32; 4]) -> CocoBox {
    CocoBox {
        class_id,
        score,
        bbox,
        mask: None,
    }
}

#[test]
fn boxes_fill_and_threshold_and_unmapped_are_ignored() {
    let mut c = CocoOutput::default();
    c.clear(W, H);
    c.boxes.push(bx(56, 0.95, [2.0, 3.0, 12.0, 8.0])); // chair
    c.boxes.push(bx(0, 0.99, [20.0, 20.0, 30.0, 30.0])); // person: ignored
    c.boxes.push(bx(61, 0.5, [40.0, 10.0, 50.0, 20.0])); // toilet below threshold
    c.boxes.push(bx(62, f32::NAN, [40.0, 30.0, 50.0, 40.0])); // NaN score
    c.boxes.push(bx(57, 0.92, [f32::NAN, 0.0, 5.0, 5.0])); // NaN box
    let mut seg = Segmentation::new_boxed();
    let n = coco_to_segmentation(&c, &opts(0.9), &mut seg).unwrap();
    assert_eq!(n, 1);
    let d = seg.detections()[0];
    assert_eq!(
        (d.category, d.bbox, d.pixels),
        (Category::Chair.id(), [2, 3, 12, 8], 50)
    );
    let labelled = seg.category_slice().iter().filter(|&&v| v != NO_CATEGORY).count();
    assert_eq!(labelled, 50);
    // Lower threshold admits the toilet.
    assert_eq!(coco_to_segmentation(&c, &opts(0.4), &mut seg).unwrap(), 2);
}

#[test]
fn masks_and_overlaps_higher_score_wins() {
    let mut c = CocoOutput::default();
    c.clear(W, H);
    let mut mask = vec![0u8; W * H];
    for y in 10..20 {
        for x in 10..15 {
            mask[y * W + x] = 1;
        }
    }
    let k = c.push_mask(&mask).unwrap();
    c.boxes.push(CocoBox {
        class_id: 58, // potted plant
        score: 0.97,
        bbox: [8.0, 8.0, 22.0, 22.0],
        mask: Some(k),
    });
    c.boxes.push(bx(59, 0.91, [0.0, 0.0, 64.0, 48.0])); // bed box covering everything, lower score
    let mut seg = Segmentation::new_boxed();
    assert_eq!(coco_to_segmentation(&c, &opts(0.9), &mut seg).unwrap(), 2);
    let plant = seg.detections()[0];
    assert_eq!(
        (plant.category, plant.pixels, plant.bbox),
        (Category::Plant.id(), 50, [10, 10, 15, 20])
    );
    let bed = seg.detections()[1];
    assert_eq!(
        (bed.category, bed.pixels),
        (Category::Bed.id(), (W * H - 50) as u32)
    );
    assert_eq!(seg.category[15 * W + 12], Category::Plant.id());
    // use_masks = false fills the plant's box instead.
    let no_masks = CocoAssembly {
        use_masks: false,
        ..opts(0.9)
    };
    coco_to_segmentation(&c, &no_masks, &mut seg).unwrap();
    assert_eq!(seg.detections()[0].pixels, 14 * 14);
    // Wrong mask size / dangling index: typed errors.
    assert!(matches!(
        c.push_mask(&[1, 2, 3]),
        Err(PerceptionError::MaskSize { .. })
    ));
    c.boxes[0].mask = Some(9);
    assert!(matches!(
        coco_to_segmentation(&c, &opts(0.9), &mut seg),
        Err(PerceptionError::MissingMask { index: 9, masks: 1 })
    ));
}

struct FakeModel;

impl CocoModel for FakeModel {
    fn detect(
        &mut self,
        _rgb: &[u8],
        w: usize,
        h: usize,
        out: &mut CocoOutput,
    ) -> Result<(), PerceptionError> {
        out.boxes.push(CocoBox {
            class_id: 62,
            score: 0.99,
            bbox: [0.0, 0.0, w as f32 / 2.0, h as f32 / 2.0],
            mask: None,
        });
        Ok(())
    }
}

#[test]
fn coco_segmenter_runs_a_model_without_ground_truth() {
    let cfg = PerceptionConfig {
        backend: Backend::Coco,
        ..PerceptionConfig::default()
    };
    let mut s = build_segmenter_with_model(&cfg, Box::new(FakeModel)).unwrap();
    assert!(!s.needs_ground_truth());
    let mut obs = Observation::new_boxed();
    obs.set_size(W, H).unwrap();
    obs.step = 4;
    let mut seg = Segmentation::new_boxed();
    s.segment(&obs, None, &mut seg).unwrap();
    assert_eq!(seg.step, 4);
    assert_eq!(seg.detections()[0].category, Category::TvMonitor.id());
    assert_eq!(seg.detections()[0].pixels, (W / 2 * H / 2) as u32);
}

#[test]
fn depth_cut_keeps_the_object_and_drops_the_wall_behind() {
    let mut c = CocoOutput::default();
    c.clear(W, H);
    // A chair box of 20x20 px; the chair fills its middle 10x10 at 2 m, the wall is at 4.5 m.
    c.boxes.push(bx(56, 0.6, [10.0, 10.0, 30.0, 30.0]));
    let mut depth = vec![4.5f32; W * H];
    for y in 15..25 {
        for x in 15..25 {
            depth[y * W + x] = 2.0;
        }
    }
    depth[20 * W + 20] = f32::NAN;
    let cut = CocoAssembly {
        depth_cut: Some(th_perception::depth_cut::DepthCut::default()),
        ..opts(0.3)
    };
    let mut seg = Segmentation::new_boxed();
    coco_to_segmentation_with_depth(&c, &cut, Some(&depth), &mut seg).unwrap();
    let chair = Category::Chair.id();
    let n = seg.category_slice().iter().filter(|&&v| v == chair).count();
    assert_eq!(n, 99, "the 10x10 object less its NaN pixel");
    assert_eq!(
        seg.category_slice()[12 * W + 12],
        NO_CATEGORY,
        "wall pixel inside the box"
    );
    // Without depth (or a depth image of the wrong size) the box is filled.
    coco_to_segmentation_with_depth(&c, &cut, Some(&depth[..10]), &mut seg).unwrap();
    assert_eq!(seg.category_slice().iter().filter(|&&v| v == chair).count(), 400);
    // All-invalid depth in the core: the box is filled too.
    let zeros = vec![0.0f32; W * H];
    coco_to_segmentation_with_depth(&c, &cut, Some(&zeros), &mut seg).unwrap();
    assert_eq!(seg.category_slice().iter().filter(|&&v| v == chair).count(), 400);
}
