//! The COCO-80 label space of a real neural detector (Mask R-CNN / detectron2 contiguous ids
//! 0..80) and its mapping to the agent's [`Category`] set.

use th_types::Category;

/// Number of COCO "thing" classes in detectron2's contiguous id space.
pub const COCO_NUM_CLASSES: usize = 80;

/// COCO-80 → [`Category`] (released L3MVN `constants.py`, `arguments.py`, L3MVN `constants.py` `coco_categories`).
///
/// | COCO id | COCO name     | Category    |
/// |---------|---------------|-------------|
/// | 56      | chair         | chair       |
/// | 57      | couch         | sofa        |
/// | 58      | potted plant  | plant       |
/// | 59      | bed           | bed         |
/// | 60      | dining table  | table       |
/// | 61      | toilet        | toilet      |
/// | 62      | tv            | tv_monitor  |
/// | 71      | sink          | sink        |
///
/// Every other class is ignored. The released code also keeps oven 69, refrigerator 72, book 73,
/// clock 74, vase 75, cup 41 and bottle 39 in spare channels that nothing reads; this crate's
/// 12 categories have no slot for them, so they are dropped. Cabinet, bathtub, chest of drawers
/// and shelf have no COCO class: a COCO detector never outputs them.
pub const COCO_TO_CATEGORY: [(u16, Category); 8] = [
    (56, Category::Chair),
    (57, Category::Sofa),
    (58, Category::Plant),
    (59, Category::Bed),
    (60, Category::Table),
    (61, Category::Toilet),
    (62, Category::TvMonitor),
    (71, Category::Sink),
];

/// The category of a COCO-80 class id, `None` for classes the agent ignores (or ids ≥ 80).
pub fn coco_to_category(coco_id: u16) -> Option<Category> {
    COCO_TO_CATEGORY
        .iter()
        .find(|(id, _)| *id == coco_id)
        .map(|&(_, c)| c)
}

/// The COCO class name of a contiguous id (for logs and reports), `None` for ids ≥ 80.
pub fn coco_name(coco_id: u16) -> Option<&'static str> {
    COCO_NAMES.get(coco_id as usize).copied()
}

/// COCO-80 class names in detectron2's contiguous order.
pub const COCO_NAMES: [&str; COCO_NUM_CLASSES] = [
    "person",
    "bicycle",
    "car",
    "motorcycle",
    "airplane",
    "bus",
    "train",
    "truck",
    "boat",
    "traffic light",
    "fire hydrant",
    "stop sign",
    "parking meter",
    "bench",
    "bird",
    "cat",
    "dog",
    "horse",
    "sheep",
    "cow",
    "elephant",
    "bear",
    "zebra",
    "giraffe",
    "backpack",
    "umbrella",
    "handbag",
    "tie",
    "suitcase",
    "frisbee",
    "skis",
    "snowboard",
    "sports ball",
    "kite",
    "baseball bat",
    "baseball glove",
    "skateboard",
    "surfboard",
    "tennis racket",
    "bottle",
    "wine glass",
    "cup",
    "fork",
    "knife",
    "spoon",
    "bowl",
    "banana",
    "apple",
    "sandwich",
    "orange",
    "broccoli",
    "carrot",
    "hot dog",
    "pizza",
    "donut",
    "cake",
    "chair",
    "couch",
    "potted plant",
    "bed",
    "dining table",
    "toilet",
    "tv",
    "laptop",
    "mouse",
    "remote",
    "keyboard",
    "cell phone",
    "microwave",
    "oven",
    "toaster",
    "sink",
    "refrigerator",
    "book",
    "clock",
    "vase",
    "scissors",
    "teddy bear",
    "hair drier",
    "toothbrush",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_names() {
        for (id, cat) in COCO_TO_CATEGORY {
            let name = coco_name(id).unwrap_or("?");
            // The COCO name must be an alias the Category parser accepts (dining table → table).
            let parsed = Category::from_name(name.trim_start_matches("dining "));
            assert_eq!(parsed, Some(cat), "coco {id} {name}");
        }
        assert_eq!(coco_to_category(56), Some(Category::Chair));
        assert_eq!(coco_to_category(62), Some(Category::TvMonitor));
        assert_eq!(coco_to_category(0), None);
        assert_eq!(coco_to_category(75), None);
        assert_eq!(coco_to_category(500), None);
        assert_eq!(coco_name(79), Some("toothbrush"));
        assert_eq!(coco_name(80), None);
    }
}
