//! FAST-9 corners (Rosten and Drummond, ECCV 2006) as OpenCV's `FAST(..., TYPE_9_16)`
//! finds them: a pixel is a corner when 9 contiguous pixels of the 16 on a circle of radius
//! 3 are all brighter than it by more than the threshold, or all darker by more; its score
//! is the largest threshold at which it still is; with non-maximum suppression a corner is
//! kept when its score exceeds that of each of its 8 neighbours. Pixels within 3 of the
//! border are not tested.

use crate::images::GreyImage;

/// The circle of 16 pixels, `(dx, dy)`, starting straight below and turning towards +x.
pub const CIRCLE: [(i32, i32); 16] = [
    (0, 3),
    (1, 3),
    (2, 2),
    (3, 1),
    (3, 0),
    (3, -1),
    (2, -2),
    (1, -3),
    (0, -3),
    (-1, -3),
    (-2, -2),
    (-3, -1),
    (-3, 0),
    (-3, 1),
    (-2, 2),
    (-1, 3),
];

/// A corner: column, row, score.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Corner {
    /// Column.
    pub x: usize,
    /// Row.
    pub y: usize,
    /// The largest threshold at which the pixel is a corner.
    pub score: i32,
}

/// The FAST score of the pixel at `(x, y)` (at least 3 from every border): the largest
/// threshold `t` at which 9 contiguous circle pixels differ from it by more than `t` in
/// one direction, or -1 when no arc of 9 is all brighter or all darker.
pub fn score(img: &GreyImage, x: usize, y: usize) -> i32 {
    let p = i32::from(img.at(x, y));
    let mut d = [0i32; 16];
    for (k, &(dx, dy)) in CIRCLE.iter().enumerate() {
        let v = img.at((x as i32 + dx) as usize, (y as i32 + dy) as usize);
        d[k] = i32::from(v) - p;
    }
    let mut best = -1;
    for start in 0..16 {
        // The arc start..start+9: brighter by at least min, darker by at least -max.
        let (mut lo, mut hi) = (i32::MAX, i32::MIN);
        for k in 0..9 {
            let v = d[(start + k) % 16];
            lo = lo.min(v);
            hi = hi.max(v);
        }
        best = best.max(lo - 1).max(-hi - 1);
    }
    best
}

/// Whether a 16-bit circular mask has 9 consecutive set bits.
fn has_arc_of_9(mask: u32) -> bool {
    let doubled = mask | (mask << 16);
    let mut run = doubled;
    for _ in 0..8 {
        run &= run >> 1;
    }
    run & 0xFFFF != 0
}

/// The circle's pixels as offsets into the pixels of an image `width` wide.
fn offsets(width: usize) -> [isize; 16] {
    CIRCLE.map(|(dx, dy)| dy as isize * width as isize + dx as isize)
}

/// Whether the pixel at `(x, y)` is a corner at `threshold` (the test before the score):
/// every arc of 9 holds pixel 0 or 8 and pixel 4 or 12, so those four reject most pixels.
#[cfg(test)]
fn is_corner(img: &GreyImage, x: usize, y: usize, threshold: i32) -> bool {
    corner_at(
        &img.pixels,
        y * img.width + x,
        &offsets(img.width),
        threshold,
    )
}

#[inline]
fn corner_at(pixels: &[u8], base: usize, offsets: &[isize; 16], threshold: i32) -> bool {
    let p = i32::from(pixels[base]);
    let at = |k: usize| i32::from(pixels[base.wrapping_add_signed(offsets[k])]);
    let (hi, lo) = (p + threshold, p - threshold);
    let (v0, v4, v8, v12) = (at(0), at(4), at(8), at(12));
    let bright = (v0 > hi || v8 > hi) && (v4 > hi || v12 > hi);
    let dark = (v0 < lo || v8 < lo) && (v4 < lo || v12 < lo);
    if !bright && !dark {
        return false;
    }
    let (mut bright_mask, mut dark_mask) = (0u32, 0u32);
    for k in 0..16 {
        let v = at(k);
        bright_mask |= u32::from(v > hi) << k;
        dark_mask |= u32::from(v < lo) << k;
    }
    has_arc_of_9(bright_mask) || has_arc_of_9(dark_mask)
}

/// The corners of `img` at `threshold`, row by row, with or without non-maximum
/// suppression.
pub fn fast9(img: &GreyImage, threshold: i32, nonmax: bool) -> Vec<Corner> {
    let (w, h) = (img.width, img.height);
    if w < 7 || h < 7 {
        return Vec::new();
    }
    let mut scores = vec![0i32; w * h];
    let mut corners = Vec::new();
    let offsets = offsets(w);
    for y in 3..h - 3 {
        for x in 3..w - 3 {
            if corner_at(&img.pixels, y * w + x, &offsets, threshold) {
                let s = score(img, x, y);
                scores[y * w + x] = s;
                corners.push(Corner { x, y, score: s });
            }
        }
    }
    if !nonmax {
        return corners;
    }
    corners
        .into_iter()
        .filter(|c| {
            let s = c.score;
            (c.y - 1..=c.y + 1).all(|yy| {
                (c.x - 1..=c.x + 1).all(|xx| (yy == c.y && xx == c.x) || s > scores[yy * w + xx])
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bright_dot_is_found_with_its_score() {
        // One bright pixel on a dark image: all 16 circle pixels darker by 200. (The
        // corner of a bright square would tie with its neighbours and be suppressed.)
        let mut img = GreyImage::filled(20, 20, 20);
        img.pixels[10 * 20 + 10] = 220;
        let corners = fast9(&img, 20, true);
        assert_eq!(corners.len(), 1, "{corners:?}");
        let c = corners[0];
        assert_eq!((c.x, c.y), (10, 10));
        // Darker by exactly 200 on the arc: corner for every threshold below 200.
        assert_eq!(c.score, 199);
        // Not a corner at 199 means no arc differs by more than 199: the score is exact.
        assert!(fast9(&img, 200, false).is_empty());
        // A flat image has none.
        assert!(fast9(&GreyImage::filled(20, 20, 9), 1, false).is_empty());
    }

    #[test]
    fn score_is_the_largest_threshold_at_which_the_pixel_is_a_corner() {
        // Literal definition on random patches: corner(t) for t < score, not at score.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let is_corner = |img: &GreyImage, t: i32| {
            let p = i32::from(img.at(3, 3));
            let d: Vec<i32> = CIRCLE
                .iter()
                .map(|&(dx, dy)| i32::from(img.at((3 + dx) as usize, (3 + dy) as usize)) - p)
                .collect();
            (0..16).any(|s| {
                (0..9).all(|k| d[(s + k) % 16] > t) || (0..9).all(|k| d[(s + k) % 16] < -t)
            })
        };
        for _ in 0..2000 {
            let mut img = GreyImage::filled(7, 7, 0);
            let centre: u8 = rng.gen_range(60..200);
            for v in img.pixels.iter_mut() {
                *v = if rng.gen_bool(0.7) {
                    centre.saturating_add(rng.gen_range(0..60))
                } else {
                    rng.gen_range(0..=255)
                };
            }
            img.pixels[3 * 7 + 3] = centre;
            let s = score(&img, 3, 3);
            // The quick test agrees with the score at every threshold.
            for t in [0, 5, 20, 60] {
                assert_eq!(super::is_corner(&img, 3, 3, t), s >= t, "{t} {s}");
            }
            if s >= 0 {
                assert!(is_corner(&img, s) && !is_corner(&img, s + 1), "{s}");
            } else {
                assert!(!is_corner(&img, 0));
            }
        }
    }
}
