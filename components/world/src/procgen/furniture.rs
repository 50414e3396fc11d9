//! Furniture assembled from several boxes, so that thin parts (legs, a tv's neck, a bed frame under
//! a mattress) exist. Sizes follow habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics (procthor asset means) with jitter.
//!
//! Local frame: the object stands on `z = 0`, centred on the origin, width along `x`, depth along
//! `y`, its back at `+y` (the side that goes against a wall), its front at `-y`.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use th_types::ObjectClass;

/// Which colour of the object a part takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tone {
    /// The object's main colour.
    Main,
    /// A second colour (cushions, drawer fronts, pot).
    Accent,
    /// Legs, frames, screens: dark.
    Dark,
    /// Bedding, porcelain: near white.
    Light,
    /// Foliage: green.
    Leaf,
}

/// One box of an object, local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Part {
    pub min: [f32; 3],
    pub max: [f32; 3],
    pub tone: Tone,
}

/// Width x depth x height in metres.
pub type Dims = [f32; 3];

fn part(min: [f32; 3], max: [f32; 3], tone: Tone) -> Part {
    Part { min, max, tone }
}

/// Mean size of a class (w along the wall, d, h), metres. habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics for the goal classes;
/// typical catalogue sizes for the others.
pub fn prior_dims(class: ObjectClass) -> Dims {
    use ObjectClass as O;
    match class {
        O::Chair => [0.50, 0.55, 0.91],
        O::Armchair => [0.97, 0.87, 0.88],
        O::Bed => [1.40, 2.19, 0.99],
        O::Sofa => [2.27, 0.98, 0.96],
        O::Toilet => [0.53, 0.92, 0.99],
        O::Tv => [1.17, 0.30, 0.81],
        O::PottedPlant => [0.37, 0.38, 0.68],
        O::Shrub => [0.75, 0.75, 1.05],
        O::Vase => [0.22, 0.22, 0.45],
        O::Picture => [0.70, 0.03, 0.55],
        O::Table => [1.30, 0.85, 0.75],
        O::LowTable => [1.00, 0.55, 0.22],
        O::Cabinet => [0.80, 0.50, 0.90],
        O::ChestOfDrawers => [1.00, 0.50, 0.85],
        O::Shelf => [0.90, 0.35, 1.80],
        O::Sink => [0.60, 0.50, 0.85],
        O::Bathtub => [1.60, 0.75, 0.55],
        O::Rug => [1.80, 1.20, 0.01],
        O::Step => [0.80, 0.40, 0.15],
        _ => [0.5, 0.5, 0.5],
    }
}

/// Draws a size around the prior: ±12 % per axis; plant height over the prior's 0.13–1.10 m
/// range (habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics), bed width over 0.9–2.0 m, low objects kept under 25 cm.
pub fn sample_dims(class: ObjectClass, rng: &mut ChaCha8Rng) -> Dims {
    let p = prior_dims(class);
    let mut d = p.map(|v| v * rng.gen_range(0.88..1.12));
    match class {
        ObjectClass::PottedPlant => d[2] = rng.gen_range(0.35..1.10),
        ObjectClass::Bed => d[0] = rng.gen_range(0.9..2.0),
        ObjectClass::LowTable => d[2] = rng.gen_range(0.20..0.245),
        ObjectClass::Step => d[2] = rng.gen_range(0.10..0.18),
        ObjectClass::Rug => d[2] = 0.01,
        ObjectClass::Picture | ObjectClass::Tv => d[1] = p[1],
        _ => {}
    }
    d
}

/// Four square legs of side `s` under a `w x d` top, from 0 to `h`.
fn legs(w: f32, d: f32, h: f32, s: f32, out: &mut Vec<Part>) {
    let (x, y) = (w / 2.0, d / 2.0);
    for (sx, sy) in [(-1.0f32, -1.0f32), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let cx = sx * (x - s / 2.0 - 0.01);
        let cy = sy * (y - s / 2.0 - 0.01);
        out.push(part(
            [cx - s / 2.0, cy - s / 2.0, 0.0],
            [cx + s / 2.0, cy + s / 2.0, h],
            Tone::Dark,
        ));
    }
}

/// The boxes of one object of `class` with size `dims`. `wall_mounted` hangs a tv on the wall
/// (bottom edge at `mount_z`) instead of standing it on a foot.
pub fn build_parts(class: ObjectClass, dims: Dims, mount_z: Option<f32>) -> Vec<Part> {
    use ObjectClass as O;
    let [w, d, h] = dims;
    let (x, y) = (w / 2.0, d / 2.0);
    let mut p = Vec::with_capacity(12);
    match class {
        O::Chair => {
            let seat = 0.46 * h / 0.91;
            legs(w, d, seat - 0.04, 0.04, &mut p);
            p.push(part([-x, -y, seat - 0.04], [x, y, seat], Tone::Main));
            p.push(part([-x, y - 0.05, seat], [x, y, h], Tone::Main));
        }
        O::Armchair | O::Sofa => {
            let leg = 0.10;
            let seat = 0.44;
            let arm = if class == O::Sofa { 0.20 } else { 0.16 };
            legs(w, d, leg, 0.05, &mut p);
            p.push(part([-x, -y, leg], [x, y, seat - 0.08], Tone::Main));
            p.push(part(
                [-x + arm, -y, seat - 0.08],
                [x - arm, y - 0.2, seat],
                Tone::Accent,
            ));
            p.push(part([-x, y - 0.2, leg], [x, y, h], Tone::Main));
            p.push(part([-x, -y, leg], [-x + arm, y - 0.2, 0.64], Tone::Main));
            p.push(part([x - arm, -y, leg], [x, y - 0.2, 0.64], Tone::Main));
        }
        O::Bed => {
            legs(w, d, 0.15, 0.06, &mut p);
            p.push(part([-x, -y, 0.15], [x, y, 0.30], Tone::Main));
            p.push(part(
                [-x + 0.02, -y + 0.03, 0.30],
                [x - 0.02, y - 0.06, 0.55],
                Tone::Light,
            ));
            p.push(part(
                [-x * 0.8, y - 0.45, 0.55],
                [x * 0.8, y - 0.1, 0.64],
                Tone::Accent,
            ));
            p.push(part([-x, y - 0.06, 0.0], [x, y, h], Tone::Main));
        }
        O::Toilet => {
            let tank = 0.20;
            p.push(part([-0.13, -y * 0.5, 0.0], [0.13, y - tank, 0.25], Tone::Light));
            p.push(part([-x * 0.8, -y, 0.25], [x * 0.8, y - tank, 0.40], Tone::Light));
            p.push(part(
                [-x * 0.85, -y, 0.40],
                [x * 0.85, y - tank, 0.44],
                Tone::Accent,
            ));
            p.push(part(
                [-x, y - tank, 0.30],
                [x, y, (h * 0.82).max(0.6)],
                Tone::Light,
            ));
        }
        O::Tv => {
            let screen_d = 0.06;
            match mount_z {
                Some(z0) => {
                    p.push(part([-x, y - screen_d, z0], [x, y, z0 + h * 0.75], Tone::Dark));
                }
                None => {
                    // Foot, neck and screen standing on whatever is below (z = 0 of the object).
                    p.push(part([-x * 0.35, -y, 0.0], [x * 0.35, y, 0.03], Tone::Dark));
                    p.push(part([-0.04, -0.02, 0.03], [0.04, 0.02, 0.12], Tone::Dark));
                    p.push(part(
                        [-x, -screen_d / 2.0, 0.12],
                        [x, screen_d / 2.0, h],
                        Tone::Dark,
                    ));
                }
            }
        }
        O::Picture => {
            let z0 = mount_z.unwrap_or(1.3);
            p.push(part([-x, y - 0.03, z0], [x, y, z0 + h], Tone::Dark));
            p.push(part(
                [-x + 0.05, y - 0.04, z0 + 0.05],
                [x - 0.05, y - 0.03, z0 + h - 0.05],
                Tone::Accent,
            ));
        }
        O::PottedPlant => {
            let pot_h = (0.3 * h).clamp(0.1, 0.3);
            let pw = (w * 0.3).min(0.15);
            p.push(part([-pw, -pw, 0.0], [pw, pw, pot_h], Tone::Accent));
            p.push(part([-0.015, -0.015, pot_h], [0.015, 0.015, h * 0.6], Tone::Dark));
            p.push(part([-x, -y, h * 0.55], [x, y, h], Tone::Leaf));
            p.push(part(
                [-x * 0.7, -y * 0.8, pot_h + 0.02],
                [x * 0.6, y * 0.7, h * 0.7],
                Tone::Leaf,
            ));
        }
        O::Shrub => {
            p.push(part(
                [-x * 0.6, -y * 0.6, 0.0],
                [x * 0.6, y * 0.6, 0.12],
                Tone::Accent,
            ));
            p.push(part([-x, -y, 0.12], [x, y, h * 0.75], Tone::Leaf));
            p.push(part(
                [-x * 0.7, -y * 0.7, h * 0.75],
                [x * 0.7, y * 0.7, h],
                Tone::Leaf,
            ));
        }
        O::Vase => {
            p.push(part([-x, -y, 0.0], [x, y, h * 0.75], Tone::Main));
            p.push(part(
                [-x * 0.5, -y * 0.5, h * 0.75],
                [x * 0.5, y * 0.5, h],
                Tone::Main,
            ));
        }
        O::Table | O::LowTable => {
            let top = if class == O::Table { 0.04 } else { 0.03 };
            legs(w, d, h - top, 0.05, &mut p);
            p.push(part([-x, -y, h - top], [x, y, h], Tone::Main));
        }
        O::Cabinet => {
            p.push(part([-x + 0.02, -y + 0.02, 0.0], [x - 0.02, y, 0.06], Tone::Dark));
            p.push(part([-x, -y + 0.02, 0.06], [x, y, h], Tone::Main));
            p.push(part(
                [-x + 0.02, -y, 0.09],
                [-0.01, -y + 0.02, h - 0.03],
                Tone::Accent,
            ));
            p.push(part(
                [0.01, -y, 0.09],
                [x - 0.02, -y + 0.02, h - 0.03],
                Tone::Accent,
            ));
        }
        O::ChestOfDrawers => {
            legs(w, d, 0.08, 0.05, &mut p);
            p.push(part([-x, -y + 0.02, 0.08], [x, y, h], Tone::Main));
            let n = 4;
            let dz = (h - 0.12) / n as f32;
            for k in 0..n {
                let z = 0.10 + k as f32 * dz;
                p.push(part(
                    [-x + 0.03, -y, z],
                    [x - 0.03, -y + 0.02, z + dz - 0.02],
                    Tone::Accent,
                ));
            }
        }
        O::Shelf => {
            p.push(part([-x, -y, 0.0], [-x + 0.025, y, h], Tone::Main));
            p.push(part([x - 0.025, -y, 0.0], [x, y, h], Tone::Main));
            p.push(part([-x, y - 0.015, 0.0], [x, y, h], Tone::Main));
            let n = 5;
            for k in 0..n {
                let z = k as f32 * (h - 0.025) / (n - 1) as f32;
                p.push(part(
                    [-x + 0.025, -y, z],
                    [x - 0.025, y - 0.015, z + 0.025],
                    Tone::Main,
                ));
                if k + 1 < n && k % 2 == 0 {
                    // A row of books.
                    p.push(part(
                        [-x * 0.7, -y * 0.6, z + 0.025],
                        [x * 0.3, y * 0.7, z + 0.25],
                        Tone::Accent,
                    ));
                }
            }
        }
        O::Sink => {
            let top = 0.80;
            p.push(part([-x, -y + 0.03, 0.0], [x, y, top - 0.10], Tone::Main));
            // Basin: bottom plus a rim of four bars, open at the top.
            p.push(part(
                [-x + 0.06, -y + 0.05, top - 0.10],
                [x - 0.06, y - 0.10, top - 0.06],
                Tone::Light,
            ));
            p.push(part([-x, -y, top - 0.10], [x, -y + 0.05, top], Tone::Light));
            p.push(part([-x, y - 0.10, top - 0.10], [x, y, top], Tone::Light));
            p.push(part(
                [-x, -y + 0.05, top - 0.10],
                [-x + 0.06, y - 0.10, top],
                Tone::Light,
            ));
            p.push(part(
                [x - 0.06, -y + 0.05, top - 0.10],
                [x, y - 0.10, top],
                Tone::Light,
            ));
            p.push(part(
                [-0.02, y - 0.08, top],
                [0.02, y - 0.04, top + 0.15],
                Tone::Dark,
            ));
        }
        O::Bathtub => {
            let t = 0.07;
            p.push(part([-x, -y, 0.0], [x, y, 0.10], Tone::Light));
            p.push(part([-x, -y, 0.10], [x, -y + t, h], Tone::Light));
            p.push(part([-x, y - t, 0.10], [x, y, h], Tone::Light));
            p.push(part([-x, -y + t, 0.10], [-x + t, y - t, h], Tone::Light));
            p.push(part([x - t, -y + t, 0.10], [x, y - t, h], Tone::Light));
        }
        O::Rug => p.push(part([-x, -y, 0.0], [x, y, h], Tone::Main)),
        O::Step => {
            p.push(part([-x, -y, 0.0], [x, y, h * 0.5], Tone::Main));
            p.push(part([-x, 0.0, h * 0.5], [x, y, h], Tone::Main));
        }
        _ => p.push(part([-x, -y, 0.0], [x, y, h], Tone::Main)),
    }
    p
}

/// Rotates a point by `k` quarter turns counter-clockwise about the origin.
pub fn rot90(x: f32, y: f32, k: u8) -> (f32, f32) {
    match k % 4 {
        0 => (x, y),
        1 => (-y, x),
        2 => (-x, -y),
        _ => (y, -x),
    }
}

/// Rotates a local box by `k` quarter turns counter-clockwise about `z`, then moves it to `at`
/// (world x, y, z of the object origin). Returns the world AABB.
pub fn place_box(min: [f32; 3], max: [f32; 3], k: u8, at: [f32; 3]) -> ([f32; 3], [f32; 3]) {
    let (ax, ay) = rot90(min[0], min[1], k);
    let (bx, by) = rot90(max[0], max[1], k);
    (
        [ax.min(bx) + at[0], ay.min(by) + at[1], min[2] + at[2]],
        [ax.max(bx) + at[0], ay.max(by) + at[1], max[2] + at[2]],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn parts_fit_the_size_and_low_objects_stay_low() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for id in 5..ObjectClass::COUNT as u8 {
            let class = ObjectClass::from_id(id);
            let dims = sample_dims(class, &mut rng);
            let parts = build_parts(class, dims, None);
            assert!(!parts.is_empty());
            for p in &parts {
                for a in 0..3 {
                    assert!(p.min[a] < p.max[a], "{class:?} empty part");
                }
                assert!(p.max[0] <= dims[0] / 2.0 + 1e-4 && p.max[1] <= dims[1] / 2.0 + 1e-4);
            }
            if matches!(
                class,
                ObjectClass::LowTable | ObjectClass::Rug | ObjectClass::Step
            ) {
                assert!(parts.iter().all(|p| p.max[2] < 0.25), "{class:?} too tall");
            }
        }
        let chair = build_parts(ObjectClass::Chair, prior_dims(ObjectClass::Chair), None);
        assert!(chair.len() >= 6, "chair needs legs, seat and back");
    }

    #[test]
    fn quarter_turns_swap_extents() {
        let (a, b) = place_box([-1.0, -0.25, 0.0], [1.0, 0.25, 1.0], 1, [5.0, 5.0, 0.0]);
        assert!((a[0] - 4.75).abs() < 1e-6 && (b[1] - 6.0).abs() < 1e-6);
    }
}
