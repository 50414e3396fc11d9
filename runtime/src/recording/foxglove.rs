//! Foxglove's `foxglove.RawImage` well-known schema (protobuf), so that Foxglove shows the
//! camera, the depth and the semantic map of a log, and the map view drawn as a picture.

use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};
use th_types::map_view::{
    MAP_BIT_CURRENT, MAP_BIT_EXPLORED, MAP_BIT_OBSTACLE, MAP_BIT_PAST, MAP_CATEGORY_SHIFT,
};
use th_types::{LongTermGoal, MapView, MAP_BITS_FALSE_TARGET, NUM_CATEGORIES, WINDOW_SIZE};

/// `google.protobuf.Timestamp`.
#[derive(Clone, PartialEq, Message)]
pub struct Timestamp {
    #[prost(int64, tag = "1")]
    pub seconds: i64,
    #[prost(int32, tag = "2")]
    pub nanos: i32,
}

/// `foxglove.RawImage` (field numbers of Foxglove's published schema).
#[derive(Clone, PartialEq, Message)]
pub struct RawImage {
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    #[prost(string, tag = "7")]
    pub frame_id: String,
    #[prost(fixed32, tag = "2")]
    pub width: u32,
    #[prost(fixed32, tag = "3")]
    pub height: u32,
    #[prost(string, tag = "4")]
    pub encoding: String,
    #[prost(fixed32, tag = "5")]
    pub step: u32,
    #[prost(bytes = "vec", tag = "6")]
    pub data: Vec<u8>,
}

impl RawImage {
    pub fn new(
        t_ns: u64,
        frame_id: &str,
        width: u32,
        height: u32,
        encoding: &str,
        bpp: u32,
        data: Vec<u8>,
    ) -> Self {
        RawImage {
            timestamp: Some(Timestamp {
                seconds: (t_ns / 1_000_000_000) as i64,
                nanos: (t_ns % 1_000_000_000) as i32,
            }),
            frame_id: frame_id.into(),
            width,
            height,
            encoding: encoding.into(),
            step: width * bpp,
            data,
        }
    }
}

fn field(name: &str, number: i32, ty: Type, type_name: Option<&str>) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.into()),
        number: Some(number),
        label: Some(Label::Optional as i32),
        r#type: Some(ty as i32),
        type_name: type_name.map(Into::into),
        json_name: Some(name.into()),
        ..Default::default()
    }
}

/// The schema data of `foxglove.RawImage`: a serialized `FileDescriptorSet` with the message and
/// its `google.protobuf.Timestamp` dependency.
pub fn raw_image_descriptor() -> Vec<u8> {
    let timestamp = FileDescriptorProto {
        name: Some("google/protobuf/timestamp.proto".into()),
        package: Some("google.protobuf".into()),
        message_type: vec![DescriptorProto {
            name: Some("Timestamp".into()),
            field: vec![
                field("seconds", 1, Type::Int64, None),
                field("nanos", 2, Type::Int32, None),
            ],
            ..Default::default()
        }],
        syntax: Some("proto3".into()),
        ..Default::default()
    };
    let raw = FileDescriptorProto {
        name: Some("foxglove/RawImage.proto".into()),
        package: Some("foxglove".into()),
        dependency: vec!["google/protobuf/timestamp.proto".into()],
        message_type: vec![DescriptorProto {
            name: Some("RawImage".into()),
            field: vec![
                field("timestamp", 1, Type::Message, Some(".google.protobuf.Timestamp")),
                field("frame_id", 7, Type::String, None),
                field("width", 2, Type::Fixed32, None),
                field("height", 3, Type::Fixed32, None),
                field("encoding", 4, Type::String, None),
                field("step", 5, Type::Fixed32, None),
                field("data", 6, Type::Bytes, None),
            ],
            ..Default::default()
        }],
        syntax: Some("proto3".into()),
        ..Default::default()
    };
    FileDescriptorSet {
        file: vec![timestamp, raw],
    }
    .encode_to_vec()
}

/// Colours of the category channels (goal categories first).
const PALETTE: [[u8; 3]; NUM_CATEGORIES] = [
    [230, 25, 75],
    [60, 180, 75],
    [255, 150, 25],
    [0, 130, 200],
    [145, 30, 180],
    [70, 200, 200],
    [240, 50, 230],
    [170, 110, 40],
    [128, 128, 0],
    [0, 0, 128],
    [250, 190, 190],
    [128, 0, 0],
];

/// Draws a map view as rgb8 (`size x size`): unexplored white, explored light grey, obstacles
/// dark grey, categories in colour, false targets black, the path blue, the agent red, and the
/// long-term goal (its region or its cell) green.
pub fn draw_map(map: &MapView, goal: Option<&LongTermGoal>, out: &mut Vec<u8>) -> u32 {
    let s = (map.size as usize).min(WINDOW_SIZE);
    out.clear();
    out.resize(s * s * 3, 255);
    for (i, &c) in map.cells[..s * s].iter().enumerate() {
        let mut px = [255u8, 255, 255];
        if c & MAP_BIT_EXPLORED != 0 {
            px = [225, 225, 225];
        }
        if c & MAP_BIT_OBSTACLE != 0 {
            px = [90, 90, 90];
        }
        for (k, col) in PALETTE.iter().enumerate() {
            if c & (1 << (MAP_CATEGORY_SHIFT + k as u32)) != 0 {
                px = *col;
                break;
            }
        }
        if c & MAP_BITS_FALSE_TARGET != 0 {
            px = [0, 0, 0];
        }
        if c & MAP_BIT_PAST != 0 {
            px = [30, 60, 255];
        }
        if c & MAP_BIT_CURRENT != 0 {
            px = [255, 0, 0];
        }
        out[i * 3..i * 3 + 3].copy_from_slice(&px);
    }
    if let Some(g) = goal.filter(|g| g.episode == map.episode) {
        let mut put = |r: i64, c: i64| {
            let (r, c) = (r - map.origin_row as i64, c - map.origin_col as i64);
            if r >= 0 && c >= 0 && (r as usize) < s && (c as usize) < s {
                let i = (r as usize * s + c as usize) * 3;
                out[i..i + 3].copy_from_slice(&[0, 200, 0]);
            }
        };
        let ms = (g.mask_size as usize).min(WINDOW_SIZE);
        if g.has_mask != 0 {
            for i in 0..ms * ms {
                if g.mask[i / 64] >> (i % 64) & 1 != 0 {
                    put(
                        g.mask_origin_row as i64 + (i / ms) as i64,
                        g.mask_origin_col as i64 + (i % ms) as i64,
                    );
                }
            }
        } else {
            for dr in -2..=2 {
                for dc in -2..=2 {
                    put(g.row as i64 + dr, g.col as i64 + dc);
                }
            }
        }
    }
    s as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_image_round_trips_and_the_descriptor_parses() {
        let img = RawImage::new(1_500_000_000, "camera", 2, 1, "rgb8", 3, vec![1, 2, 3, 4, 5, 6]);
        let back = RawImage::decode(&*img.encode_to_vec()).unwrap();
        assert_eq!(back, img);
        assert_eq!(back.timestamp.unwrap().nanos, 500_000_000);
        let set = FileDescriptorSet::decode(&*raw_image_descriptor()).unwrap();
        let msg = &set.file[1].message_type[0];
        assert_eq!(msg.name(), "RawImage");
        let numbers: Vec<i32> = msg.field.iter().map(|f| f.number()).collect();
        assert_eq!(numbers, [1, 7, 2, 3, 4, 5, 6]);
    }
}
