//! Colours of structure and furniture: a plausible base colour per class and part, jittered per
//! house and per instance, with texture-noise amplitudes by surface type.

use crate::mesh::Material;
use crate::procgen::furniture::Tone;
use crate::scene::RoomKind;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use th_types::ObjectClass;

const WOODS: [[u8; 3]; 4] = [[139, 94, 60], [166, 124, 82], [104, 72, 48], [190, 160, 118]];
const FABRICS: [[u8; 3]; 6] = [
    [88, 98, 122],
    [128, 58, 58],
    [78, 112, 90],
    [152, 142, 130],
    [62, 62, 72],
    [170, 150, 90],
];
const PAINTS: [[u8; 3]; 4] = [[236, 232, 222], [222, 228, 232], [238, 226, 206], [214, 222, 210]];
const TILES: [[u8; 3]; 3] = [[200, 200, 196], [186, 178, 162], [160, 170, 176]];

fn jitter(c: [u8; 3], amount: i32, rng: &mut ChaCha8Rng) -> [u8; 3] {
    let g = rng.gen_range(-amount..=amount);
    c.map(|v| (v as i32 + g + rng.gen_range(-amount / 3..=amount / 3)).clamp(0, 255) as u8)
}

fn pick(list: &[[u8; 3]], rng: &mut ChaCha8Rng) -> [u8; 3] {
    list[rng.gen_range(0..list.len())]
}

/// Wall paint of a house.
pub fn wall(rng: &mut ChaCha8Rng) -> Material {
    Material {
        albedo: jitter(pick(&PAINTS, rng), 6, rng),
        noise: 0.04,
    }
}

/// Ceiling.
pub fn ceiling() -> Material {
    Material {
        albedo: [245, 245, 242],
        noise: 0.02,
    }
}

/// Floor of a room: tiles in kitchens and bathrooms, wood elsewhere.
pub fn floor(kind: RoomKind, rng: &mut ChaCha8Rng) -> Material {
    match kind {
        RoomKind::Kitchen | RoomKind::Bathroom => Material {
            albedo: jitter(pick(&TILES, rng), 8, rng),
            noise: 0.10,
        },
        _ => Material {
            albedo: jitter(pick(&WOODS, rng), 10, rng),
            noise: 0.18,
        },
    }
}

/// Door lintel.
pub fn door_frame(rng: &mut ChaCha8Rng) -> Material {
    Material {
        albedo: jitter([200, 196, 188], 6, rng),
        noise: 0.03,
    }
}

/// The per-instance colours of an object, by tone.
pub struct Palette {
    pub main: Material,
    pub accent: Material,
}

impl Palette {
    pub fn for_class(class: ObjectClass, rng: &mut ChaCha8Rng) -> Palette {
        use ObjectClass as O;
        let (main, mn, accent, an) = match class {
            O::Sofa | O::Armchair => {
                let f = pick(&FABRICS, rng);
                (f, 0.10, f.map(|v| v.saturating_add(18)), 0.10)
            }
            O::Bed => (pick(&WOODS, rng), 0.12, pick(&FABRICS, rng), 0.08),
            O::Chair => (pick(&WOODS, rng), 0.12, pick(&FABRICS, rng), 0.08),
            O::PottedPlant | O::Shrub => ([70, 130, 60], 0.25, [172, 92, 60], 0.08),
            O::Vase => (
                pick(&[[60, 90, 150], [190, 180, 160], [150, 60, 50]], rng),
                0.05,
                [0, 0, 0],
                0.0,
            ),
            O::Toilet | O::Sink | O::Bathtub => ([238, 238, 240], 0.03, [220, 220, 224], 0.03),
            O::Tv => ([28, 28, 32], 0.02, [40, 40, 44], 0.02),
            O::Picture => ([50, 40, 34], 0.04, pick(&FABRICS, rng), 0.20),
            O::Rug => (pick(&FABRICS, rng), 0.30, [0, 0, 0], 0.0),
            O::Step => ([150, 150, 150], 0.10, [0, 0, 0], 0.0),
            _ => {
                let w = pick(&WOODS, rng);
                (w, 0.12, w.map(|v| v.saturating_sub(20)), 0.12)
            }
        };
        Palette {
            main: Material {
                albedo: jitter(main, 10, rng),
                noise: mn,
            },
            accent: Material {
                albedo: jitter(accent, 10, rng),
                noise: an,
            },
        }
    }

    /// The material of a part tone.
    pub fn tone(&self, t: Tone) -> Material {
        match t {
            Tone::Main => self.main,
            Tone::Accent => self.accent,
            Tone::Dark => Material {
                albedo: [36, 32, 30],
                noise: 0.03,
            },
            Tone::Light => Material {
                albedo: [236, 234, 228],
                noise: 0.04,
            },
            Tone::Leaf => Material {
                albedo: [self.main.albedo[0], self.main.albedo[1], self.main.albedo[2]],
                noise: 0.30,
            },
        }
    }
}
