//! Typed errors of the mapping stage.

/// Everything that can go wrong while building or reading the semantic map.
#[derive(Debug, thiserror::Error)]
pub enum MappingError {
    #[error(
        "agent pose is not finite (x={x}, y={y}, yaw={yaw}); check the GPS/compass input before mapping"
    )]
    BadPose { x: f32, y: f32, yaw: f32 },
    #[error("camera tilt {0} deg is not finite or outside [-90, 90]; check the observation's tilt_deg")]
    BadTilt(f32),
    #[error("camera is invalid ({0}); fix the CameraIntrinsics of the observation")]
    BadCamera(String),
    #[error(
        "segmentation is {seg_w}x{seg_h} but the depth frame is {obs_w}x{obs_h}; \
         run perception on the same frame (or pass an empty 0x0 segmentation)"
    )]
    SegmentationSize {
        seg_w: u32,
        seg_h: u32,
        obs_w: usize,
        obs_h: usize,
    },
    #[error("mapping config is invalid: {0}; fix config/mapping.toml")]
    Config(String),
    #[error("category id {0} is out of range (0..{max}); use a th_types::Category id", max = th_types::NUM_CATEGORIES)]
    Category(u8),
    #[error("cell ({row}, {col}) is outside the {rows}x{cols} map")]
    CellOutOfMap {
        row: i64,
        col: i64,
        rows: usize,
        cols: usize,
    },
    #[error("mask is {got_rows}x{got_cols} but the map is {rows}x{cols}; pass a mask of the map's shape")]
    MaskShape {
        got_rows: usize,
        got_cols: usize,
        rows: usize,
        cols: usize,
    },
    #[error(transparent)]
    Capacity(#[from] th_types::CapacityError),
    #[error(
        "could not write the map picture to {path}: {source}; check that the folder exists and is writable"
    )]
    Image {
        path: String,
        #[source]
        source: image::ImageError,
    },
}
