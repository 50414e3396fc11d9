//! Scan conversion: frustum and back-face culling, near-plane clipping, projection and a per-row
//! exact span fill that keeps the nearest surface (largest `1/z`) per pixel.

use super::bins::Binned;
use super::camera::{dot, View};
use super::RenderStats;

/// Polygons are grown by this many pixels outward so that shared edges never leave cracks
/// (the z-test settles the overlap).
const EDGE_TOLERANCE_PX: f32 = 1e-3;

/// Draws every visible triangle of `scene` into the `1/z` buffer `zbuf` (pre-filled with
/// `1/far`) and records the winning triangle index in `tri`.
pub(crate) fn draw(
    scene: &Binned,
    view: &View,
    cull: bool,
    zbuf: &mut [f32],
    tri: &mut [u32],
) -> RenderStats {
    let mut stats = RenderStats::default();
    let tx = (view.width as f32 / 2.0 + 1.0) / view.f;
    let ty = (view.height as f32 / 2.0 + 1.0) / view.f;
    for bin in &scene.bins {
        if !view.box_visible(bin.min, bin.max) {
            continue;
        }
        stats.bins_visited += 1;
        for t in bin.start as usize..bin.end as usize {
            let pl = scene.plane[t];
            let n = [pl[0], pl[1], pl[2]];
            // Signed distance (× |n|) of the camera from the triangle's plane: > 0 = front side.
            let s = dot(n, view.eye.into()) - pl[3];
            let nlen = dot(n, n).sqrt();
            if s.abs() <= 1e-6 * nlen || (cull && s < 0.0) {
                continue;
            }
            let v = &scene.verts[t];
            let c = [
                view.cam_coords(v[0]),
                view.cam_coords(v[1]),
                view.cam_coords(v[2]),
            ];
            if outside(&c, tx, ty, view.near, view.far) {
                continue;
            }
            // 1/z is linear in pixel coordinates: 1/z = (n_c · (u', v', 1)) / d_c with
            // u' = (u - cx)/f, v' = -(v - cy)/f and d_c = n·(v0 - cam) = -s.
            let nc = view.cam_dir(n);
            let dc = -s;
            let za = nc[0] / (view.f * dc);
            let zb = -nc[1] / (view.f * dc);
            let zc = (nc[2] - nc[0] * view.cx / view.f + nc[1] * view.cy / view.f) / dc;
            let mut poly = [[0.0f32; 2]; 4];
            let k = clip_project(&c, view, &mut poly);
            if k >= 3 && fill(&poly[..k], [za, zb, zc], t as u32, view, zbuf, tri) {
                stats.triangles_rasterized += 1;
            }
        }
    }
    stats
}

/// True when all three camera-space vertices lie outside one frustum plane.
#[inline(always)]
fn outside(c: &[[f32; 3]; 3], tx: f32, ty: f32, near: f32, far: f32) -> bool {
    let all = |f: &dyn Fn(&[f32; 3]) -> bool| c.iter().all(f);
    all(&|p| p[2] < near)
        || all(&|p| p[2] > far)
        || all(&|p| p[0] > tx * p[2])
        || all(&|p| p[0] < -tx * p[2])
        || all(&|p| p[1] > ty * p[2])
        || all(&|p| p[1] < -ty * p[2])
}

/// Clips the triangle to `z >= near` and projects it to pixel coordinates; returns the vertex count.
fn clip_project(c: &[[f32; 3]; 3], view: &View, out: &mut [[f32; 2]; 4]) -> usize {
    let project = |p: [f32; 3]| [view.cx + view.f * p[0] / p[2], view.cy - view.f * p[1] / p[2]];
    let mut k = 0;
    for i in 0..3 {
        let a = c[i];
        let b = c[(i + 1) % 3];
        let a_in = a[2] >= view.near;
        let b_in = b[2] >= view.near;
        if a_in && k < 4 {
            out[k] = project(a);
            k += 1;
        }
        if a_in != b_in && k < 4 {
            let t = (view.near - a[2]) / (b[2] - a[2]);
            let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), view.near];
            out[k] = project(p);
            k += 1;
        }
    }
    k
}

/// Fills a convex polygon (pixel coordinates, either winding); returns whether any row was visited.
fn fill(poly: &[[f32; 2]], z: [f32; 3], id: u32, view: &View, zbuf: &mut [f32], tri: &mut [u32]) -> bool {
    let w = view.width as usize;
    let (mut umin, mut umax, mut vmin, mut vmax) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    let mut area2 = 0.0f32;
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        area2 += a[0] * b[1] - b[0] * a[1];
        umin = umin.min(a[0]);
        umax = umax.max(a[0]);
        vmin = vmin.min(a[1]);
        vmax = vmax.max(a[1]);
    }
    if area2.is_nan() || area2.abs() <= 1e-12 {
        return false;
    }
    let x0 = (umin - EDGE_TOLERANCE_PX).ceil().max(0.0);
    let x1 = (umax + EDGE_TOLERANCE_PX).floor().min(view.width as f32 - 1.0);
    let y0 = (vmin - EDGE_TOLERANCE_PX).ceil().max(0.0);
    let y1 = (vmax + EDGE_TOLERANCE_PX).floor().min(view.height as f32 - 1.0);
    if x0.is_nan() || y0.is_nan() || x0 > x1 || y0 > y1 {
        return false;
    }
    // Edge functions E(x, y) = A x + B y + C, >= 0 inside (grown by the tolerance).
    let k = if area2 > 0.0 { -1.0 } else { 1.0 };
    let mut edges = [[0.0f32; 4]; 4];
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let ea = k * (b[1] - a[1]);
        let eb = -k * (b[0] - a[0]);
        let ec = k * (-a[0] * (b[1] - a[1]) + a[1] * (b[0] - a[0]));
        let len = (ea * ea + eb * eb).sqrt();
        // The fourth entry is -1/A, so the span bound is a multiply per row.
        let neg_inv_a = if ea != 0.0 { -1.0 / ea } else { 0.0 };
        edges[i] = [ea, eb, ec + EDGE_TOLERANCE_PX * len, neg_inv_a];
    }
    let edges = &edges[..poly.len()];
    let (x0, x1) = (x0 as i32, x1 as i32);
    for row in y0 as usize..=y1 as usize {
        let y = row as f32;
        let (mut lo, mut hi) = (x0 as f32, x1 as f32);
        let mut empty = false;
        for e in edges {
            let r = e[1] * y + e[2];
            if e[0] > 0.0 {
                lo = lo.max(r * e[3]);
            } else if e[0] < 0.0 {
                hi = hi.min(r * e[3]);
            } else if r < 0.0 {
                empty = true;
            }
        }
        if empty || lo.is_nan() || hi.is_nan() || lo > hi {
            continue;
        }
        // 0 <= x0 <= lo <= hi <= x1 here, so truncation is floor (ceil: +1 unless integral).
        let mut xs = lo as i32;
        if (xs as f32) < lo {
            xs += 1;
        }
        let xe = hi as i32;
        if xs > xe {
            continue;
        }
        let (xs, xe) = (xs.max(x0) as usize, xe.min(x1) as usize);
        let base = z[1] * y + z[2];
        let start = row * w;
        let zrow = &mut zbuf[start + xs..=start + xe];
        let trow = &mut tri[start + xs..=start + xe];
        span(zrow, trow, z[0], base + z[0] * xs as f32, id);
    }
    true
}

/// Lanes of the span loop; fixed-size chunks let the compiler vectorise the depth test.
const LANES: usize = 8;

/// Depth-tests one row span: `1/z = iz0 + dz * k` at the k-th pixel; nearer pixels take `id`.
#[inline(always)]
fn span(zrow: &mut [f32], trow: &mut [u32], dz: f32, iz0: f32, id: u32) {
    let mut zc = zrow.chunks_exact_mut(LANES);
    let mut tc = trow.chunks_exact_mut(LANES);
    let mut k0 = 0usize;
    for (zs, ts) in (&mut zc).zip(&mut tc) {
        let mut iz = [0.0f32; LANES];
        for (l, v) in iz.iter_mut().enumerate() {
            *v = iz0 + dz * (k0 + l) as f32;
        }
        for l in 0..LANES {
            let nearer = iz[l] > zs[l];
            zs[l] = if nearer { iz[l] } else { zs[l] };
            ts[l] = if nearer { id } else { ts[l] };
        }
        k0 += LANES;
    }
    for (l, (zp, tp)) in zc
        .into_remainder()
        .iter_mut()
        .zip(tc.into_remainder())
        .enumerate()
    {
        let iz = iz0 + dz * (k0 + l) as f32;
        if iz > *zp {
            *zp = iz;
            *tp = id;
        }
    }
}
