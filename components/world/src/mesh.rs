//! Triangle geometry of a scene, as the renderer and the navigation-grid builder consume it.
//!
//! World frame: metres, `x`/`y` horizontal, `z` up, floor at `z = 0`. Every triangle carries the
//! instance it belongs to, its [`ObjectClass`] and a material index.

use th_types::ObjectClass;

/// Surface appearance of a triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Base colour, sRGB.
    pub albedo: [u8; 3],
    /// Amplitude of the procedural texture noise, 0..1 (0 = flat colour).
    pub noise: f32,
}

/// One triangle with its labels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tri {
    /// Indices into [`SceneMesh::vertices`].
    pub idx: [u32; 3],
    /// Object instance id (0 = structure without an instance).
    pub instance: u16,
    /// [`ObjectClass`] id.
    pub class: u8,
    /// Index into [`SceneMesh::materials`].
    pub material: u16,
}

/// All triangles of a scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneMesh {
    pub vertices: Vec<[f32; 3]>,
    pub triangles: Vec<Tri>,
    pub materials: Vec<Material>,
}

impl SceneMesh {
    /// Adds a material and returns its index.
    pub fn add_material(&mut self, m: Material) -> u16 {
        self.materials.push(m);
        (self.materials.len() - 1) as u16
    }

    /// Adds an axis-aligned box `[min, max]` as 12 outward-facing triangles.
    pub fn add_box(
        &mut self,
        min: [f32; 3],
        max: [f32; 3],
        instance: u16,
        class: ObjectClass,
        material: u16,
    ) {
        let base = self.vertices.len() as u32;
        for i in 0..8u32 {
            self.vertices.push([
                if i & 1 == 0 { min[0] } else { max[0] },
                if i & 2 == 0 { min[1] } else { max[1] },
                if i & 4 == 0 { min[2] } else { max[2] },
            ]);
        }
        // Faces as quads of corner indices (counter-clockwise seen from outside).
        const FACES: [[u32; 4]; 6] = [
            [0, 2, 3, 1], // -z
            [4, 5, 7, 6], // +z
            [0, 1, 5, 4], // -y
            [2, 6, 7, 3], // +y
            [0, 4, 6, 2], // -x
            [1, 3, 7, 5], // +x
        ];
        for f in FACES {
            for t in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
                self.triangles.push(Tri {
                    idx: [base + t[0], base + t[1], base + t[2]],
                    instance,
                    class: class as u8,
                    material,
                });
            }
        }
    }

    /// Appends another mesh (its material indices are shifted).
    pub fn append(&mut self, other: &SceneMesh) {
        let vbase = self.vertices.len() as u32;
        let mbase = self.materials.len() as u16;
        self.vertices.extend_from_slice(&other.vertices);
        self.materials.extend_from_slice(&other.materials);
        self.triangles.extend(other.triangles.iter().map(|t| Tri {
            idx: [t.idx[0] + vbase, t.idx[1] + vbase, t.idx[2] + vbase],
            material: t.material + mbase,
            ..*t
        }));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_has_outward_normals() {
        let mut m = SceneMesh::default();
        let mat = m.add_material(Material {
            albedo: [1, 2, 3],
            noise: 0.0,
        });
        m.add_box([0.0, 0.0, 0.0], [1.0, 2.0, 3.0], 1, ObjectClass::Table, mat);
        assert_eq!(m.triangles.len(), 12);
        let centre = [0.5f32, 1.0, 1.5];
        for t in &m.triangles {
            let [a, b, c] = t.idx.map(|i| m.vertices[i as usize]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let to = [a[0] - centre[0], a[1] - centre[1], a[2] - centre[2]];
            assert!(n[0] * to[0] + n[1] * to[1] + n[2] * to[2] > 0.0, "inward face");
        }
    }
}
