//! Binary square (L-infinity) morphology, separable with running window counts: O(pixels)
//! independent of the radius. Same results as `imageproc::morphology::{dilate, erode, close}`
//! with `Norm::LInf` (checked in the tests) but several times faster on 480x480 maps, because
//! imageproc goes through a full distance transform per call (frontier stress bench: see the
//! crate report). Pixels outside the image count as background for dilation and as
//! foreground for erosion, as in imageproc.

use image::GrayImage;

/// Sets every pixel within `k` (L-inf) of a non-zero pixel to 255, others to 0.
pub fn dilate_square(img: &mut GrayImage, k: usize) {
    square_pass(img, k, true);
}

/// Keeps (as 255) only pixels whose whole `k` square (clipped to the image) is non-zero.
pub fn erode_square(img: &mut GrayImage, k: usize) {
    square_pass(img, k, false);
}

/// Dilation then erosion (MORPH_CLOSE with a (2k+1)^2 square).
pub fn close_square(img: &mut GrayImage, k: usize) {
    dilate_square(img, k);
    erode_square(img, k);
}

/// One separable pass: `dilate` = any hit in the window, else = all hits in the window.
fn square_pass(img: &mut GrayImage, k: usize, dilate: bool) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w == 0 || h == 0 {
        return;
    }
    // Counted value: foreground for dilation, background for erosion.
    let hit = |v: u8| if dilate { v != 0 } else { v == 0 };
    let raw: &mut [u8] = img;
    let mut tmp = vec![0u8; w * h];
    // Horizontal: tmp = 1 where the row window holds a hit.
    for r in 0..h {
        let row = &raw[r * w..(r + 1) * w];
        let out = &mut tmp[r * w..(r + 1) * w];
        let mut n = 0usize;
        for &v in row.iter().take(k.min(w)) {
            n += usize::from(hit(v));
        }
        for c in 0..w {
            if c + k < w {
                n += usize::from(hit(row[c + k]));
            }
            if c > k {
                n -= usize::from(hit(row[c - k - 1]));
            }
            out[c] = u8::from(n > 0);
        }
    }
    // Vertical over tmp with per-column counts.
    let mut cnt = vec![0u32; w];
    for r in 0..k.min(h) {
        for (c, n) in cnt.iter_mut().enumerate() {
            *n += u32::from(tmp[r * w + c]);
        }
    }
    for r in 0..h {
        if r + k < h {
            for (c, n) in cnt.iter_mut().enumerate() {
                *n += u32::from(tmp[(r + k) * w + c]);
            }
        }
        if r > k {
            for (c, n) in cnt.iter_mut().enumerate() {
                *n -= u32::from(tmp[(r - k - 1) * w + c]);
            }
        }
        let out = &mut raw[r * w..(r + 1) * w];
        for (o, &n) in out.iter_mut().zip(cnt.iter()) {
            let any = n > 0;
            *o = if any == dilate { 255 } else { 0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use imageproc::distance_transform::Norm;
    use rand::{Rng, SeedableRng};

    #[test]
    fn matches_imageproc_linf_morphology() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for case in 0..30 {
            let (w, h) = (rng.gen_range(1..40u32), rng.gen_range(1..40u32));
            let p = rng.gen_range(0.02..0.7);
            let mut img = GrayImage::new(w, h);
            for px in img.iter_mut() {
                *px = if rng.gen_bool(p) { 255 } else { 0 };
            }
            for k in 0..4usize {
                let mut a = img.clone();
                dilate_square(&mut a, k);
                assert_eq!(
                    a,
                    imageproc::morphology::dilate(&img, Norm::LInf, k as u8),
                    "dilate {case} {k}"
                );
                let mut b = img.clone();
                erode_square(&mut b, k);
                assert_eq!(
                    b,
                    imageproc::morphology::erode(&img, Norm::LInf, k as u8),
                    "erode {case} {k}"
                );
                let mut c = img.clone();
                close_square(&mut c, k);
                assert_eq!(
                    c,
                    imageproc::morphology::close(&img, Norm::LInf, k as u8),
                    "close {case} {k}"
                );
            }
        }
    }
}

/// 8-connected component labels of the non-zero pixels (0 = background, 1.. in raster order
/// of each component's first pixel) and the number of components. A flood fill that only
/// visits foreground pixels: on sparse frontier maps it is much faster than
/// `imageproc::region_labelling::connected_components`, which labels every pixel; the
/// partition is the same (checked in the tests).
pub fn label_components8(img: &GrayImage) -> (Vec<u32>, u32) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let src = img.as_raw();
    let mut labels = vec![0u32; w * h];
    let mut n = 0u32;
    let mut stack = Vec::new();
    for start in 0..w * h {
        if src[start] == 0 || labels[start] != 0 {
            continue;
        }
        n += 1;
        labels[start] = n;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (r, c) = (i / w, i % w);
            for dr in [-1i64, 0, 1] {
                for dc in [-1i64, 0, 1] {
                    let (rr, cc) = (r as i64 + dr, c as i64 + dc);
                    if rr < 0 || cc < 0 || rr >= h as i64 || cc >= w as i64 {
                        continue;
                    }
                    let j = rr as usize * w + cc as usize;
                    if src[j] != 0 && labels[j] == 0 {
                        labels[j] = n;
                        stack.push(j);
                    }
                }
            }
        }
    }
    (labels, n)
}

#[cfg(test)]
mod cc_tests {
    use super::*;
    use imageproc::region_labelling::{connected_components, Connectivity};
    use rand::{Rng, SeedableRng};

    #[test]
    fn same_partition_as_imageproc() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..40 {
            let (w, h) = (rng.gen_range(1..50u32), rng.gen_range(1..50u32));
            let p = rng.gen_range(0.05..0.6);
            let mut img = GrayImage::new(w, h);
            for px in img.iter_mut() {
                *px = if rng.gen_bool(p) { 255 } else { 0 };
            }
            let (mine, n) = label_components8(&img);
            let theirs = connected_components(&img, Connectivity::Eight, image::Luma([0u8]));
            assert_eq!(n, theirs.iter().copied().max().unwrap_or(0));
            // Same partition: a bijection between label ids.
            let mut map = std::collections::HashMap::new();
            for (a, b) in mine.iter().zip(theirs.iter()) {
                assert_eq!(*a == 0, *b == 0);
                if *a != 0 {
                    assert_eq!(*map.entry(*a).or_insert(*b), *b);
                }
            }
            assert_eq!(map.len() as u32, n);
        }
    }
}
