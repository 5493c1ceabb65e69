//! Rotated BRIEF: 256 intensity comparisons of the blurred image at the pattern's point
//! pairs rotated by the keypoint's angle, as ORB (and ORB-SLAM3) samples them: each point
//! rotated in single precision and rounded to the nearest pixel (ties to even, as
//! `cvRound`), bit `k` of byte `i` from pair `8 i + k`.

use super::pattern::BIT_PATTERN_31;
use crate::images::GreyImage;

/// A binary ORB descriptor: 256 bits.
pub type Descriptor = [u8; 32];

/// The descriptor of the keypoint at `(x, y)` with orientation `angle` (degrees) in the
/// blurred image `blurred`; the keypoint must be at least 19 pixels inside every border
/// (the pattern reaches 18.4 pixels from its centre).
pub fn describe(blurred: &GreyImage, x: f32, y: f32, angle: f32) -> Descriptor {
    let radians = angle * (std::f64::consts::PI / 180.0) as f32;
    let (a, b) = (radians.cos(), radians.sin());
    let (cx, cy) = (x.round_ties_even() as i32, y.round_ties_even() as i32);
    let value = |px: i32, py: i32| {
        let (fx, fy) = (px as f32, py as f32);
        let ix = round_half_even(fx * a - fy * b);
        let iy = round_half_even(fx * b + fy * a);
        blurred.at((cx + ix) as usize, (cy + iy) as usize)
    };
    let mut d = [0u8; 32];
    for (k, pair) in BIT_PATTERN_31.iter().enumerate() {
        if value(pair[0], pair[1]) < value(pair[2], pair[3]) {
            d[k / 8] |= 1 << (k % 8);
        }
    }
    d
}

/// `x` rounded to the nearest integer, ties to even, for `|x| < 2^22`: `x + 1.5 * 2^23`
/// has no fraction bits left (IEEE rounds it to nearest even), so its bits minus those of
/// `1.5 * 2^23` are the integer (the same as `round_ties_even`, without the library call
/// that baseline x86-64 makes for it).
#[inline]
fn round_half_even(x: f32) -> i32 {
    const SHIFT: f32 = 12_582_912.0;
    (x + SHIFT).to_bits() as i32 - SHIFT.to_bits() as i32
}

/// The number of differing bits of two descriptors.
pub fn hamming(a: &Descriptor, b: &Descriptor) -> u32 {
    a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_follow_the_pattern_and_turn_with_the_angle() {
        // Intensity rising with x: at angle 0 bit k is set exactly when the pair's first
        // point lies left of its second.
        let mut img = GreyImage::filled(64, 64, 0);
        for y in 0..64 {
            for x in 0..64 {
                img.pixels[y * 64 + x] = (3 * x + 10) as u8;
            }
        }
        let d = describe(&img, 32.0, 32.0, 0.0);
        for (k, p) in BIT_PATTERN_31.iter().enumerate() {
            assert_eq!(d[k / 8] >> (k % 8) & 1 == 1, p[0] < p[2], "pair {k}");
        }
        // The same image turned by 90 degrees (rising with y) at angle 90 gives the same
        // descriptor: the pattern turns with the keypoint.
        let mut turned = GreyImage::filled(64, 64, 0);
        for y in 0..64 {
            for x in 0..64 {
                turned.pixels[y * 64 + x] = (3 * y + 10) as u8;
            }
        }
        assert_eq!(describe(&turned, 32.0, 32.0, 90.0), d);
        assert_eq!(hamming(&d, &d), 0);
        assert_eq!(hamming(&[0xff; 32], &[0; 32]), 256);
    }

    #[test]
    fn the_fast_rounding_is_round_ties_even() {
        for k in -400_000..400_000 {
            let x = k as f32 * 0.000_125 - 0.0625 * (k % 7) as f32;
            assert_eq!(round_half_even(x), x.round_ties_even() as i32, "{x}");
        }
        for x in [0.5f32, 1.5, 2.5, -0.5, -1.5, -2.5, 18.499_998, -18.500_002] {
            assert_eq!(round_half_even(x), x.round_ties_even() as i32, "{x}");
        }
    }

    #[test]
    fn the_pattern_stays_within_its_radius() {
        let r = BIT_PATTERN_31
            .iter()
            .flat_map(|p| [(p[0], p[1]), (p[2], p[3])])
            .map(|(x, y)| f64::from(x * x + y * y).sqrt())
            .fold(0.0, f64::max);
        assert!(r < 18.5, "{r}");
        assert_eq!(BIT_PATTERN_31[0], [8, -3, 9, 5]);
        assert_eq!(BIT_PATTERN_31[255], [-1, -6, 0, -11]);
    }
}
