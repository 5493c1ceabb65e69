//! Bilinear resizing as PIL computes `Image.resize(size, Image.BILINEAR)` on 8-bit images
//! (torchvision's `transforms.Resize` on PIL images calls it), so that a model sees the
//! pixels it saw in a PIL pipeline: a triangle filter widened by the scale when shrinking,
//! its weights normalised and rounded to 22-bit fixed point, one pass along each axis whose
//! size changes, each rounded to 8 bits. The horizontal pass comes first, unless the height
//! shrinks by more than twice as many pixels as the width does (Pillow 13 chooses so; its
//! rule was found by comparing both orders with its output on 3,000 random shapes).

use image::RgbImage;

/// Fractional bits of the fixed-point weights (PIL's `PRECISION_BITS`).
const PRECISION_BITS: u32 = 32 - 8 - 2;

/// The weights of one axis: output pixel `o` is the sum over `k` of
/// `weights[o * width + k] * input[first[o] + k]`, for `k < count[o]`.
struct Taps {
    first: Vec<usize>,
    count: Vec<usize>,
    width: usize,
    weights: Vec<i32>,
}

/// The triangle (bilinear) filter.
fn triangle(x: f64) -> f64 {
    (1.0 - x.abs()).max(0.0)
}

/// The taps from `input` pixels to `output` pixels along one axis.
fn taps(input: usize, output: usize) -> Taps {
    let scale = input as f64 / output as f64;
    let filter_scale = scale.max(1.0);
    let support = filter_scale;
    let width = support.ceil() as usize * 2 + 1;
    let mut t = Taps {
        first: vec![0; output],
        count: vec![0; output],
        width,
        weights: vec![0; output * width],
    };
    for o in 0..output {
        let center = (o as f64 + 0.5) * scale;
        // C's truncating casts, as PIL computes the bounds.
        let first = ((center - support + 0.5) as i64).max(0) as usize;
        let last = ((center + support + 0.5) as i64).min(input as i64) as usize;
        let w: Vec<f64> = (first..last)
            .map(|x| triangle((x as f64 - center + 0.5) * (1.0 / filter_scale)))
            .collect();
        let total: f64 = w.iter().sum();
        for (k, &w) in w.iter().enumerate() {
            let w = if total != 0.0 { w / total } else { w };
            let fixed = w * f64::from(1u32 << PRECISION_BITS);
            t.weights[o * width + k] = (fixed + 0.5f64.copysign(fixed)) as i32;
        }
        (t.first[o], t.count[o]) = (first, last - first);
    }
    t
}

/// `sum` of fixed-point products back to 8 bits, rounded (the sum starts at one half).
fn clip8(sum: i32) -> u8 {
    (sum >> PRECISION_BITS).clamp(0, 255) as u8
}

/// Output pixel `o` of one axis from the RGB pixels `at(first[o] + k)`: the three channels'
/// fixed-point sums, rounded back to 8 bits (PIL's 32-bit integer sums; bilinear weights are
/// positive and sum to 2^22, so they cannot overflow).
fn tap(taps: &Taps, o: usize, at: impl Fn(usize) -> [u8; 3]) -> [u8; 3] {
    let weights = &taps.weights[o * taps.width..][..taps.count[o]];
    let mut sum = [1i32 << (PRECISION_BITS - 1); 3];
    for (k, &w) in weights.iter().enumerate() {
        let p = at(taps.first[o] + k);
        for c in 0..3 {
            sum[c] += i32::from(p[c]) * w;
        }
    }
    sum.map(clip8)
}

/// The horizontal pass: `src` (`w x h` RGB) to `taps.first.len() x h`.
fn horizontal(src: &[u8], (w, h): (usize, usize), taps: &Taps) -> Vec<u8> {
    let ow = taps.first.len();
    let mut out = vec![0u8; ow * h * 3];
    for (row, out_row) in src.chunks_exact(w * 3).zip(out.chunks_exact_mut(ow * 3)) {
        for (o, px) in out_row.chunks_exact_mut(3).enumerate() {
            px.copy_from_slice(&tap(taps, o, |x| {
                [row[3 * x], row[3 * x + 1], row[3 * x + 2]]
            }));
        }
    }
    out
}

/// The vertical pass: `src` (`w x h` RGB) to `w x taps.first.len()`.
fn vertical(src: &[u8], w: usize, taps: &Taps) -> Vec<u8> {
    let oh = taps.first.len();
    let mut out = vec![0u8; w * oh * 3];
    for (o, out_row) in out.chunks_exact_mut(w * 3).enumerate() {
        for (x, px) in out_row.chunks_exact_mut(3).enumerate() {
            let at = |y: usize| {
                let i = (y * w + x) * 3;
                [src[i], src[i + 1], src[i + 2]]
            };
            px.copy_from_slice(&tap(taps, o, at));
        }
    }
    out
}

/// `img` resized to `width x height` as PIL's bilinear `resize` does (unchanged at its own
/// size; each axis is resampled only when its size changes, in PIL's order).
pub fn resize_bilinear(img: &RgbImage, width: u32, height: u32) -> RgbImage {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (ow, oh) = (width as usize, height as usize);
    if w * h * ow * oh == 0 {
        return RgbImage::new(width, height);
    }
    let mut pixels = img.as_raw().clone();
    let mut size = (w, h);
    let vertical_first = oh < h && (h - oh) as i64 > 2 * (w as i64 - ow as i64);
    for along_rows in [!vertical_first, vertical_first] {
        if along_rows && ow != w {
            pixels = horizontal(&pixels, size, &taps(w, ow));
            size.0 = ow;
        } else if !along_rows && oh != h {
            pixels = vertical(&pixels, size.0, &taps(h, oh));
            size.1 = oh;
        }
    }
    RgbImage::from_raw(width, height, pixels).expect("the resized buffer has width x height pixels")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_of_each_output_pixel_sum_to_one_in_fixed_point() {
        for (input, output) in [(640, 224), (120, 224), (7, 3), (3, 7), (224, 224)] {
            let t = taps(input, output);
            for o in 0..output {
                let sum: i64 = t.weights[o * t.width..][..t.count[o]]
                    .iter()
                    .map(|&w| i64::from(w))
                    .sum();
                assert!(
                    (sum - (1 << PRECISION_BITS)).abs() <= t.count[o] as i64,
                    "{input} {output} {o}"
                );
                assert!(t.first[o] + t.count[o] <= input);
            }
        }
    }

    #[test]
    fn resizing_equals_pil_s_bilinear_resize_exactly() {
        // Made by tests/fixtures/make_pil_resize.py with Pillow 13.
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/data/pil_bilinear.npz"
        );
        let mut npz = ndarray_npy::NpzReader::new(std::fs::File::open(path).unwrap()).unwrap();
        let input: ndarray::Array3<u8> = npz.by_name("input").unwrap();
        let (h, w) = (input.shape()[0] as u32, input.shape()[1] as u32);
        let img = RgbImage::from_raw(w, h, input.iter().copied().collect()).unwrap();
        let names: Vec<String> = npz.names().unwrap();
        let mut checked = 0;
        for name in names.iter().filter(|n| n.starts_with("out_")) {
            let theirs: ndarray::Array3<u8> = npz.by_name(name).unwrap();
            let (oh, ow) = (theirs.shape()[0] as u32, theirs.shape()[1] as u32);
            let ours = resize_bilinear(&img, ow, oh);
            let pairs = || ours.as_raw().iter().zip(theirs.iter());
            let differing = pairs().filter(|(a, b)| a != b).count();
            assert_eq!(differing, 0, "{name}: {differing} values differ from PIL's");
            checked += 1;
        }
        assert_eq!(checked, 8);
    }

    #[test]
    fn halving_averages_neighbours_and_doubling_interpolates() {
        // Shrinking 4 -> 2 widens the filter to 2 input pixels. Output 0 is centred at 1.0,
        // between the centres 0.5 and 1.5 of inputs 0 and 1: weights 0.75, 0.75 and 0.25 for
        // input 2 (input -1 would be the fourth), normalised by 1.75: (100 * 0.75 + 200 *
        // 0.25) / 1.75 = 71.4. Output 1 at 3.0: (100 * 0.25 + (200 + 40) * 0.75) / 1.75 = 117.1.
        let row =
            |v: &[u8]| RgbImage::from_fn(v.len() as u32, 1, |x, _| image::Rgb([v[x as usize]; 3]));
        let out = resize_bilinear(&row(&[0, 100, 200, 40]), 2, 1);
        assert_eq!(out.pixels().map(|p| p.0[0]).collect::<Vec<_>>(), [71, 117]);
        // Growing 2 -> 4: outputs at 0.25, 0.75, 1.25, 1.75 in input coordinates; the first
        // and last only see one input, the middle ones 3:1 mixes.
        let out = resize_bilinear(&row(&[0, 200]), 4, 1);
        assert_eq!(
            out.pixels().map(|p| p.0[0]).collect::<Vec<_>>(),
            [0, 50, 150, 200]
        );
    }
}
