//! The two image filters of the extractor, bit-exact with OpenCV's 8-bit paths as
//! ORB-SLAM3 calls them: `GaussianBlur(7x7, sigma 2, BORDER_REFLECT_101)` on a whole image
//! (OpenCV >= 4.2's fixed-point kernel `[18, 34, 48, 56, 48, 34, 18] / 256`, exact integer
//! sums in both passes, rounded once) and `resize(..., INTER_LINEAR)` (11-bit fixed-point
//! weights; the vertical pass rounded as OpenCV's SIMD body does, which differs by at most
//! one from its scalar code on the last few columns of a row).

use crate::images::GreyImage;

/// OpenCV's fixed-point 7-tap Gaussian for sigma 2 (8 fractional bits, sum 256).
pub const GAUSSIAN_7: [u32; 7] = [18, 34, 48, 56, 48, 34, 18];

/// The index `i` reflected into `0..n` as BORDER_REFLECT_101 does (`dcb|abcd|cba`).
fn reflect_101(i: isize, n: usize) -> usize {
    let n = n as isize;
    if n == 1 {
        return 0;
    }
    let mut i = i;
    while i < 0 || i >= n {
        i = if i < 0 { -i } else { 2 * (n - 1) - i };
    }
    i as usize
}

/// The 7 x 7 Gaussian blur (sigma 2) of `img` with reflected borders.
pub fn gaussian_blur_7(img: &GreyImage) -> GreyImage {
    let (w, h) = (img.width, img.height);
    // Horizontal pass: exact sums (at most 255 * 256), each row padded by reflection.
    let mut rows = vec![0u32; w * h];
    let mut padded = vec![0u32; w + 6];
    for y in 0..h {
        let src = &img.pixels[y * w..(y + 1) * w];
        for (i, slot) in padded.iter_mut().enumerate() {
            *slot = u32::from(src[reflect_101(i as isize - 3, w)]);
        }
        for (x, out) in rows[y * w..(y + 1) * w].iter_mut().enumerate() {
            let p = &padded[x..x + 7];
            *out = GAUSSIAN_7.iter().zip(p).map(|(c, v)| c * v).sum();
        }
    }
    // Vertical pass: exact sums with 16 fractional bits, rounded once.
    let mut out = GreyImage::filled(w, h, 0);
    let mut acc = vec![0u32; w];
    for y in 0..h {
        acc.iter_mut().for_each(|a| *a = 0);
        for (k, &c) in GAUSSIAN_7.iter().enumerate() {
            let r = reflect_101(y as isize + k as isize - 3, h);
            for (a, &v) in acc.iter_mut().zip(&rows[r * w..(r + 1) * w]) {
                *a += c * v;
            }
        }
        for (o, &a) in out.pixels[y * w..(y + 1) * w].iter_mut().zip(&acc) {
            *o = ((a + (1 << 15)) >> 16).min(255) as u8;
        }
    }
    out
}

/// Source index and 11-bit weights `(w0, w1)` of each destination index, as OpenCV maps
/// `INTER_LINEAR` coordinates: `f = (d + 0.5) * src / dst - 0.5`, clamped at the borders.
fn linear_taps(dst: usize, src: usize) -> Vec<(usize, i32, i32)> {
    let scale = 1.0 / (dst as f64 / src as f64);
    (0..dst)
        .map(|d| {
            let mut f = ((d as f64 + 0.5) * scale - 0.5) as f32;
            let mut s = f.floor() as isize;
            f -= s as f32;
            if s < 0 {
                f = 0.0;
                s = 0;
            }
            if s as usize >= src - 1 {
                f = 0.0;
                s = src as isize - 1;
            }
            let w0 = ((1.0 - f) * 2048.0).round_ties_even() as i32;
            let w1 = (f * 2048.0).round_ties_even() as i32;
            (s as usize, w0, w1)
        })
        .collect()
}

/// `img` resized to `width` x `height` by bilinear interpolation (OpenCV's `INTER_LINEAR`
/// for 8-bit images, see the module).
pub fn resize_linear(img: &GreyImage, width: usize, height: usize) -> GreyImage {
    let (sw, sh) = (img.width, img.height);
    let xs = linear_taps(width, sw);
    let ys = linear_taps(height, sh);
    // Horizontal pass of every source row (weights scaled by 2048).
    let horizontal = |row: usize| -> Vec<i32> {
        let src = &img.pixels[row * sw..(row + 1) * sw];
        xs.iter()
            .map(|&(s, w0, w1)| {
                let a = i32::from(src[s]);
                let b = i32::from(src[(s + 1).min(sw - 1)]);
                if s + 1 >= sw {
                    a * 2048
                } else {
                    a * w0 + b * w1
                }
            })
            .collect()
    };
    let rows: Vec<Vec<i32>> = (0..sh).map(horizontal).collect();
    let mut out = GreyImage::filled(width, height, 0);
    for (y, &(s, b0, b1)) in ys.iter().enumerate() {
        let (r0, r1) = (&rows[s], &rows[(s + 1).min(sh - 1)]);
        for x in 0..width {
            let v = (((r0[x] >> 4) * b0) >> 16) + (((r1[x] >> 4) * b1) >> 16) + 2;
            out.pixels[y * width + x] = (v >> 2).clamp(0, 255) as u8;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kernel_sums_to_one_and_flat_images_stay_flat() {
        assert_eq!(GAUSSIAN_7.iter().sum::<u32>(), 256);
        let flat = GreyImage::filled(9, 8, 77);
        assert_eq!(gaussian_blur_7(&flat), flat);
        assert_eq!(resize_linear(&flat, 7, 6), GreyImage::filled(7, 6, 77));
        assert_eq!(reflect_101(-1, 5), 1);
        assert_eq!(reflect_101(5, 5), 3);
        assert_eq!(reflect_101(-3, 5), 3);
    }

    #[test]
    fn an_impulse_spreads_as_the_kernel() {
        let mut img = GreyImage::filled(15, 15, 0);
        img.pixels[7 * 15 + 7] = 255;
        let b = gaussian_blur_7(&img);
        // Centre: 255 * 56 * 56 / 65536, rounded.
        assert_eq!(b.at(7, 7), ((255 * 56 * 56 + 32768) >> 16) as u8);
        assert_eq!(b.at(4, 7), ((255 * 18 * 56 + 32768) >> 16) as u8);
        assert_eq!(b.at(3, 7), 0);
    }

    #[test]
    fn halving_averages_pairs() {
        // 2:1 down: destination x samples at 2x + 0.5, the mean of two source pixels.
        let mut img = GreyImage::filled(8, 2, 0);
        for x in 0..8 {
            img.pixels[x] = (x * 20) as u8;
            img.pixels[8 + x] = (x * 20) as u8;
        }
        let r = resize_linear(&img, 4, 1);
        assert_eq!(r.pixels, vec![10, 50, 90, 130]);
    }
}
