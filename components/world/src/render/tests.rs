//! Renderer tests: depth geometry, tilt, labels, depth range, occlusion, robustness.

use super::*;
use crate::mesh::{Material, SceneMesh};
use th_types::ObjectClass;

fn mesh_with(boxes: &[([f32; 3], [f32; 3], u16, ObjectClass)]) -> SceneMesh {
    let mut m = SceneMesh::default();
    let mat = m.add_material(Material {
        albedo: [180, 170, 160],
        noise: 0.3,
    });
    for (a, b, id, c) in boxes {
        m.add_box(*a, *b, *id, *c, mat);
    }
    m
}

fn cam(x: f32, y: f32, z: f32, yaw: f32, tilt_deg: f32) -> CameraPose {
    CameraPose {
        position: [x, y, z],
        yaw,
        tilt_deg,
    }
}

fn render(r: &mut Renderer, c: &CameraPose, intr: &CameraIntrinsics) -> Frame {
    let mut f = Frame::new(intr);
    r.render(c, intr, f.output()).expect("valid render");
    f
}

fn small() -> CameraIntrinsics {
    CameraIntrinsics {
        width: 160,
        height: 120,
        ..CameraIntrinsics::default()
    }
}

#[test]
fn wall_gives_z_depth_at_every_pixel() {
    for (yaw, wall) in [
        (0.0f32, ([3.0, -50.0, -50.0], [3.2, 50.0, 50.0])),
        (
            std::f32::consts::FRAC_PI_2,
            ([-50.0, 3.0, -50.0], [50.0, 3.2, 50.0]),
        ),
        (std::f32::consts::PI, ([-3.2, -50.0, -50.0], [-3.0, 50.0, 50.0])),
    ] {
        let mut r = Renderer::new(&mesh_with(&[(wall.0, wall.1, 7, ObjectClass::Wall)]));
        let intr = CameraIntrinsics::default();
        let f = render(&mut r, &cam(0.0, 0.0, 0.88, yaw, 0.0), &intr);
        for (i, d) in f.depth.iter().enumerate() {
            assert!((d - 3.0).abs() < 1e-4, "yaw {yaw} pixel {i}: depth {d}");
        }
        assert!(f.instance.iter().all(|&i| i == 7));
        assert!(f.class.iter().all(|&c| c == ObjectClass::Wall as u8));
    }
}

#[test]
fn looking_down_sees_the_floor_at_the_expected_depth() {
    let mut r = Renderer::new(&mesh_with(&[(
        [-50.0, -50.0, -0.1],
        [50.0, 50.0, 0.0],
        0,
        ObjectClass::Floor,
    )]));
    let intr = small();
    for tilt in [-30.0f32, -60.0, -90.0] {
        let f = render(&mut r, &cam(1.0, 2.0, 0.88, 0.7, tilt), &intr);
        let fl = intr.focal_px();
        let (_, cy) = intr.centre_px();
        let (st, ct) = tilt.to_radians().sin_cos();
        for row in 0..intr.height {
            // World z of the ray through this row per metre of z-depth.
            let yn = -(row as f32 - cy) / fl;
            let dz = yn * ct + st;
            let want = if dz < 0.0 { 0.88 / -dz } else { f32::INFINITY };
            let want = if (0.5..=5.0).contains(&want) { want } else { 0.0 };
            for col in 0..intr.width {
                let got = f.depth[f.idx(col, row)];
                let tol = 1e-3 * want.max(1.0);
                assert!((got - want).abs() < tol, "tilt {tilt} row {row}: {got} vs {want}");
            }
        }
        if tilt == -30.0 {
            let c = f.depth[f.idx(80, 60)];
            assert!(
                (c - 0.88 / 30f32.to_radians().sin()).abs() < 0.02,
                "centre depth {c}"
            );
        }
    }
}

#[test]
fn a_pole_projects_to_the_pinhole_column() {
    // A thin pole at x = 3, y = +0.5: left of the optical axis when looking along +x.
    let pole = ([2.99, 0.49, 0.0], [3.01, 0.51, 3.0], 3, ObjectClass::Chair);
    let mut r = Renderer::new(&mesh_with(&[pole]));
    let intr = CameraIntrinsics::default();
    let f = render(&mut r, &cam(0.0, 0.0, 0.88, 0.0, 0.0), &intr);
    let row = 240;
    let cols: Vec<u32> = (0..intr.width)
        .filter(|&c| f.instance[f.idx(c, row)] == 3)
        .collect();
    assert!(!cols.is_empty(), "pole not visible");
    let mid = (cols[0] + cols[cols.len() - 1]) as f32 / 2.0;
    let want = intr.centre_px().0 - intr.focal_px() * 0.5 / 2.99;
    assert!((mid - want).abs() <= 1.0, "pole at column {mid}, expected {want}");
}

#[test]
fn labels_follow_the_nearest_surface() {
    let boxes = [
        ([4.0, -50.0, -50.0], [4.2, 50.0, 50.0], 1, ObjectClass::Wall),
        // Left of the axis (y > 0) a sofa at 2 m, right a toilet at 3 m.
        ([2.0, 0.05, -50.0], [2.5, 50.0, 50.0], 2, ObjectClass::Sofa),
        ([3.0, -50.0, -50.0], [3.5, -0.05, 50.0], 3, ObjectClass::Toilet),
    ];
    let mut r = Renderer::new(&mesh_with(&boxes));
    let intr = small();
    let f = render(&mut r, &cam(0.0, 0.0, 0.88, 0.0, 0.0), &intr);
    for row in 0..intr.height {
        let (l, rr) = (f.idx(10, row), f.idx(150, row));
        assert_eq!((f.instance[l], f.class[l]), (2, ObjectClass::Sofa as u8));
        assert!((f.depth[l] - 2.0).abs() < 1e-4);
        assert_eq!((f.instance[rr], f.class[rr]), (3, ObjectClass::Toilet as u8));
        assert!((f.depth[rr] - 3.0).abs() < 1e-4);
    }
}

#[test]
fn outside_the_depth_range_reads_zero() {
    let intr = small();
    // Too near: labels still rendered, depth 0.
    let mut near = Renderer::new(&mesh_with(&[(
        [0.3, -50.0, -50.0],
        [0.4, 50.0, 50.0],
        5,
        ObjectClass::Cabinet,
    )]));
    let f = render(&mut near, &cam(0.0, 0.0, 0.88, 0.0, 0.0), &intr);
    assert!(f.depth.iter().all(|&d| d == 0.0));
    assert!(f.instance.iter().all(|&i| i == 5));
    // Too far: beyond the default far clip (= max depth) nothing is drawn.
    let far_wall = [([6.0, -50.0, -50.0], [6.2, 50.0, 50.0], 5, ObjectClass::Cabinet)];
    let mut far = Renderer::new(&mesh_with(&far_wall));
    let f = render(&mut far, &cam(0.0, 0.0, 0.88, 0.0, 0.0), &intr);
    assert!(f.depth.iter().all(|&d| d == 0.0));
    assert!(f.instance.iter().all(|&i| i == 0));
    assert!(f.rgb.chunks(3).all(|p| p == shade::BACKGROUND_RGB));
    // With a larger far clip the labels are there, the depth still 0.
    let opts = RenderOptions {
        far_clip_m: Some(20.0),
        ..RenderOptions::default()
    };
    let mut far = Renderer::with_options(&mesh_with(&far_wall), opts);
    let f = render(&mut far, &cam(0.0, 0.0, 0.88, 0.0, 0.0), &intr);
    assert!(f.depth.iter().all(|&d| d == 0.0));
    assert!(f.instance.iter().all(|&i| i == 5));
}

#[test]
fn finely_tessellated_wall_has_no_cracks() {
    // A wall at x = 2 made of a 37 × 23 grid of quads, two triangles each, facing -x.
    let mut m = SceneMesh::default();
    let mat = m.add_material(Material {
        albedo: [100, 100, 100],
        noise: 0.0,
    });
    let (ny, nz) = (37u32, 23u32);
    for j in 0..=nz {
        for i in 0..=ny {
            let y = -4.0 + 8.0 * i as f32 / ny as f32;
            let z = -3.0 + 6.0 * j as f32 / nz as f32 + 0.001 * (i % 3) as f32;
            m.vertices.push([2.0, y, z]);
        }
    }
    for j in 0..nz {
        for i in 0..ny {
            let a = j * (ny + 1) + i;
            let (b, c, d) = (a + 1, a + ny + 1, a + ny + 2);
            for idx in [[a, c, b], [b, c, d]] {
                m.triangles.push(crate::mesh::Tri {
                    idx,
                    instance: 9,
                    class: ObjectClass::Wall as u8,
                    material: mat,
                });
            }
        }
    }
    let mut r = Renderer::new(&m);
    let intr = CameraIntrinsics::default();
    for yaw in [0.0f32, 0.13, -0.21] {
        let f = render(&mut r, &cam(0.0, 0.1, 0.3, yaw, 7.0), &intr);
        let holes = f.instance.iter().filter(|&&i| i != 9).count();
        assert_eq!(holes, 0, "yaw {yaw}: {holes} pixels missed");
    }
}

#[test]
fn back_faces_are_culled_only_when_asked() {
    let room = [([-2.0, -2.0, -1.0], [2.0, 2.0, 3.0], 4, ObjectClass::Wall)];
    let intr = small();
    let c = cam(0.0, 0.0, 0.88, 0.3, 0.0);
    let mut culled = Renderer::new(&mesh_with(&room));
    assert!(render(&mut culled, &c, &intr).instance.iter().all(|&i| i == 0));
    let opts = RenderOptions {
        cull_back_faces: false,
        ..RenderOptions::default()
    };
    let mut both = Renderer::with_options(&mesh_with(&room), opts);
    let f = render(&mut both, &c, &intr);
    assert!(f.instance.iter().all(|&i| i == 4));
    assert!(f.depth.iter().all(|&d| (0.5..=5.0).contains(&d)));
}

#[test]
fn bad_inputs_are_errors_and_leave_buffers_untouched() {
    let mut r = Renderer::new(&mesh_with(&[(
        [3.0, -5.0, -5.0],
        [3.2, 5.0, 5.0],
        1,
        ObjectClass::Wall,
    )]));
    let intr = small();
    let n = 160 * 120;
    let (mut rgb, mut depth, mut inst, mut class) =
        (vec![1u8; n * 3], vec![1.0f32; n - 1], vec![1u16; n], vec![1u8; n]);
    let out = RenderOutput {
        rgb: &mut rgb,
        depth: &mut depth,
        instance: &mut inst,
        class: &mut class,
    };
    let err = r.render(&cam(0.0, 0.0, 0.88, 0.0, 0.0), &intr, out).unwrap_err();
    assert!(
        matches!(err, RenderError::BufferSize { buffer: "depth", .. }),
        "{err}"
    );
    assert!(rgb.iter().all(|&v| v == 1) && inst.iter().all(|&v| v == 1));
    let mut f = Frame::new(&intr);
    let nan = cam(f32::NAN, 0.0, 0.88, 0.0, 0.0);
    assert!(matches!(
        r.render(&nan, &intr, f.output()),
        Err(RenderError::Pose { .. })
    ));
    let inf = cam(0.0, 0.0, 0.88, 0.0, f32::INFINITY);
    assert!(matches!(
        r.render(&inf, &intr, f.output()),
        Err(RenderError::Pose { .. })
    ));
    for bad in [
        CameraIntrinsics {
            hfov_deg: 0.0,
            ..intr
        },
        CameraIntrinsics {
            hfov_deg: f32::NAN,
            ..intr
        },
        CameraIntrinsics {
            max_depth_m: 0.1,
            ..intr
        },
        CameraIntrinsics { width: 0, ..intr },
    ] {
        let mut f = Frame::new(&bad);
        assert!(matches!(
            r.render(&cam(0.0, 0.0, 0.88, 0.0, 0.0), &bad, f.output()),
            Err(RenderError::Intrinsics { .. })
        ));
    }
    // A mesh with broken indices and NaN vertices renders what is valid.
    let mut m = mesh_with(&[([3.0, -5.0, -5.0], [3.2, 5.0, 5.0], 1, ObjectClass::Wall)]);
    m.vertices.push([f32::NAN, 0.0, 0.0]);
    let nanv = m.vertices.len() as u32 - 1;
    m.triangles.push(crate::mesh::Tri {
        idx: [0, 1, 99_999],
        instance: 2,
        class: 1,
        material: 0,
    });
    m.triangles.push(crate::mesh::Tri {
        idx: [0, 1, nanv],
        instance: 2,
        class: 1,
        material: 77,
    });
    let mut r = Renderer::new(&m);
    assert_eq!(r.triangle_count(), 12);
    let f = render(&mut r, &cam(0.0, 0.0, 0.88, 0.0, 0.0), &intr);
    assert!(f.instance.iter().all(|&i| i == 1));
}

#[test]
fn synthetic_house_frames_are_plausible_and_deterministic() {
    let scene = bench::synthetic_house(3);
    assert!(
        scene.mesh.triangles.len() > 5000,
        "{} triangles",
        scene.mesh.triangles.len()
    );
    let mut r = Renderer::new(&scene.mesh);
    let intr = CameraIntrinsics::default();
    let c = cam(1.3, 1.0, 0.88, 1.2, 0.0);
    let a = render(&mut r, &c, &intr);
    let b = render(&mut r, &c, &intr);
    assert_eq!(a, b);
    let valid = a.depth.iter().filter(|&&d| d > 0.0).count();
    assert!(valid > a.depth.len() / 2, "{valid} valid depth pixels");
    let mut ids: Vec<u16> = a.instance.clone();
    ids.sort_unstable();
    ids.dedup();
    assert!(ids.len() >= 3, "instances seen: {ids:?}");
    // The rgb image is not flat.
    let lum: Vec<u32> = a
        .rgb
        .chunks(3)
        .map(|p| p[0] as u32 + p[1] as u32 + p[2] as u32)
        .collect();
    let (lo, hi) = (
        lum.iter().min().copied().unwrap_or(0),
        lum.iter().max().copied().unwrap_or(0),
    );
    assert!(hi > lo + 100);
}

#[test]
fn colour_off_gives_the_same_depth_and_labels_and_leaves_rgb_alone() {
    let mesh = mesh_with(&[
        ([3.0, -50.0, -50.0], [3.2, 50.0, 50.0], 1, ObjectClass::Wall),
        ([1.5, -0.3, 0.0], [1.9, 0.2, 0.9], 5, ObjectClass::Chair),
        ([2.0, 0.6, 0.0], [2.4, 1.4, 0.5], 9, ObjectClass::Bed),
    ]);
    let intr = small();
    let mut full = Renderer::new(&mesh);
    let mut bare = Renderer::new(&mesh);
    bare.set_rgb(false);
    assert!(!bare.options().rgb && full.options().rgb);
    for (yaw, tilt) in [(0.0f32, 0.0f32), (0.3, -30.0), (-0.4, 0.0), (3.0, -30.0)] {
        let c = cam(0.0, 0.0, 0.88, yaw, tilt);
        let a = render(&mut full, &c, &intr);
        let mut b = Frame::new(&intr);
        b.rgb.fill(77);
        bare.render(&c, &intr, b.output()).expect("valid render");
        assert_eq!(a.depth, b.depth, "yaw {yaw} tilt {tilt}");
        assert_eq!(a.instance, b.instance);
        assert_eq!(a.class, b.class);
        assert!(b.rgb.iter().all(|&v| v == 77), "the colour image is not written");
        assert!(a.rgb.iter().any(|&v| v != 0), "with colour, the image is shaded");
    }
    // Without colour, the colour buffer's size is not checked (it may be empty).
    let mut f = Frame::new(&intr);
    let out = RenderOutput {
        rgb: &mut [],
        depth: &mut f.depth,
        instance: &mut f.instance,
        class: &mut f.class,
    };
    bare.render(&cam(0.0, 0.0, 0.88, 0.0, 0.0), &intr, out)
        .expect("an empty colour buffer is fine without colour");
}

#[test]
fn camera_axes_are_orthonormal_and_the_optical_axis_is_camera_z() {
    for (yaw, tilt) in [(0.0, 0.0), (0.7, -30.0), (-2.9, 15.0), (3.1, -89.0)] {
        let c = cam(1.0, -2.0, 0.9, yaw, tilt);
        let v = camera::View::new(&c, &small(), 0.1, 10.0);
        let gram = v.to_cam * v.to_cam.transpose();
        assert!(
            (gram - nalgebra::Matrix3::identity()).abs().max() < 1e-6,
            "{gram}"
        );
        // x right, y up, z forward: a left-handed frame, determinant -1.
        assert!((v.to_cam.determinant() + 1.0).abs() < 1e-6);
        let (_, up, fwd) = v.axes();
        let ahead = [
            c.position[0] + fwd[0],
            c.position[1] + fwd[1],
            c.position[2] + fwd[2],
        ];
        let z = v.cam_coords(ahead);
        assert!(
            z[0].abs() < 1e-6 && z[1].abs() < 1e-6 && (z[2] - 1.0).abs() < 1e-6,
            "{z:?}"
        );
        // Image up leans away from world up by the tilt.
        assert!((up[2] - tilt.to_radians().cos()).abs() < 1e-6);
    }
}
