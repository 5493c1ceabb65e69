//! ORB features as ORB-SLAM3's extractor computes them (Mur-Artal, Tardós; Campos et al.),
//! reimplemented from its description: an image pyramid (8 levels, scale 1.2, each level
//! resized from the one before), FAST-9 corners per level on a grid of 35-pixel cells
//! (threshold 20, or 7 in a cell where 20 finds none), spread by a quadtree to the level's
//! share of the features (1000 in all, in geometric proportion to the level's area),
//! oriented by the intensity centroid, and described by rotated BRIEF on the level blurred
//! by a 7 x 7 Gaussian.
//!
//! Stages, one file each: [`filters`] (blur and resize, bit-exact with OpenCV's 8-bit
//! paths), [`fast`], [`quadtree`], [`orientation`], [`brief`] with the [`pattern`].
//!
//! Keypoints come level by level, each level in the quadtree's order; ORB-SLAM3's
//! monocular frames list the same keypoints in reverse (its stereo bookkeeping), which
//! changes no descriptor and no bag of words.

pub mod brief;
pub mod fast;
pub mod filters;
pub mod orientation;
pub mod pattern;
pub mod quadtree;

use crate::images::GreyImage;
use brief::{Descriptor, describe};
use quadtree::{Candidate, distribute};

/// Pixels kept clear of every border of a level (the blur and the patch need them).
pub const EDGE_THRESHOLD: usize = 19;

/// The side of the cells FAST runs in.
pub const CELL: f32 = 35.0;

/// The parameters of the extractor; `Default` gives ORB-SLAM3's.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct OrbParams {
    /// Features wanted over all levels.
    pub features: usize,
    /// Scale between consecutive levels.
    pub scale_factor: f32,
    /// Pyramid levels.
    pub levels: usize,
    /// FAST threshold.
    pub initial_threshold: i32,
    /// FAST threshold in cells where the first finds nothing.
    pub min_threshold: i32,
}

impl Default for OrbParams {
    fn default() -> Self {
        OrbParams {
            features: 1000,
            scale_factor: 1.2,
            levels: 8,
            initial_threshold: 20,
            min_threshold: 7,
        }
    }
}

/// A keypoint in level-0 pixel coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoint {
    /// Column (level 0).
    pub x: f32,
    /// Row (level 0).
    pub y: f32,
    /// The pyramid level it was found on.
    pub octave: usize,
    /// Orientation in degrees, `[0, 360)`.
    pub angle: f32,
    /// FAST score.
    pub response: f32,
}

/// The features of one image.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OrbFeatures {
    /// The keypoints.
    pub keypoints: Vec<Keypoint>,
    /// One descriptor per keypoint.
    pub descriptors: Vec<Descriptor>,
}

/// The scale of each level (`scale_factor^level`, multiplied up in single precision).
pub fn scales(p: &OrbParams) -> Vec<f32> {
    let mut s = vec![1.0f32; p.levels.max(1)];
    for l in 1..s.len() {
        s[l] = s[l - 1] * p.scale_factor;
    }
    s
}

/// Features wanted per level: a geometric series of ratio `1 / scale_factor` (rounded),
/// the last level taking what is left.
pub fn features_per_level(p: &OrbParams) -> Vec<usize> {
    let levels = p.levels.max(1);
    let factor = 1.0f32 / p.scale_factor;
    let mut per = vec![0usize; levels];
    let mut n =
        p.features as f32 * (1.0 - factor) / (1.0 - f64::from(factor).powi(levels as i32) as f32);
    let mut sum = 0usize;
    for slot in per.iter_mut().take(levels - 1) {
        *slot = n.round_ties_even().max(0.0) as usize;
        sum += *slot;
        n *= factor;
    }
    per[levels - 1] = p.features.saturating_sub(sum);
    per
}

/// The pyramid: level 0 is the image, level `l` is level `l - 1` resized to the image's
/// size over `scale^l` (rounded).
pub fn pyramid(img: &GreyImage, p: &OrbParams) -> Vec<GreyImage> {
    let mut levels = vec![img.clone()];
    for s in scales(p).iter().skip(1) {
        let inv = 1.0 / s;
        let w = (img.width as f32 * inv).round_ties_even() as usize;
        let h = (img.height as f32 * inv).round_ties_even() as usize;
        let prev = levels.last().expect("level 0");
        if w < 1 || h < 1 || prev.width < 2 || prev.height < 2 {
            break;
        }
        levels.push(filters::resize_linear(prev, w, h));
    }
    levels
}

/// The corners of one level, spread by the quadtree to `wanted`, in level coordinates.
fn level_corners(img: &GreyImage, wanted: usize, p: &OrbParams) -> Vec<(f32, f32, f32)> {
    let min_border = EDGE_THRESHOLD as i32 - 3;
    let max_x = img.width as i32 - EDGE_THRESHOLD as i32 + 3;
    let max_y = img.height as i32 - EDGE_THRESHOLD as i32 + 3;
    if max_x - min_border < 7 || max_y - min_border < 7 {
        return Vec::new();
    }
    let (width, height) = ((max_x - min_border) as f32, (max_y - min_border) as f32);
    let cols = ((width / CELL) as i32).max(1);
    let rows = ((height / CELL) as i32).max(1);
    let (w_cell, h_cell) = (
        (width / cols as f32).ceil() as i32,
        (height / rows as f32).ceil() as i32,
    );
    let mut found = Vec::new();
    for i in 0..rows {
        let ini_y = min_border + i * h_cell;
        if ini_y >= max_y - 3 {
            continue;
        }
        let end_y = (ini_y + h_cell + 6).min(max_y);
        for j in 0..cols {
            let ini_x = min_border + j * w_cell;
            if ini_x >= max_x - 6 {
                continue;
            }
            let end_x = (ini_x + w_cell + 6).min(max_x);
            let cell = crop(
                img,
                ini_x as usize,
                ini_y as usize,
                end_x as usize,
                end_y as usize,
            );
            let mut corners = fast::fast9(&cell, p.initial_threshold, true);
            if corners.is_empty() {
                corners = fast::fast9(&cell, p.min_threshold, true);
            }
            for c in corners {
                found.push(Candidate {
                    x: (c.x as i32 + j * w_cell) as f32,
                    y: (c.y as i32 + i * h_cell) as f32,
                    response: c.score as f32,
                    payload: (),
                });
            }
        }
    }
    distribute(found, max_x - min_border, max_y - min_border, wanted)
        .into_iter()
        .map(|c| (c.x + min_border as f32, c.y + min_border as f32, c.response))
        .collect()
}

fn crop(img: &GreyImage, x0: usize, y0: usize, x1: usize, y1: usize) -> GreyImage {
    let (w, h) = (x1 - x0, y1 - y0);
    let mut out = GreyImage::filled(w, h, 0);
    for y in 0..h {
        let src = &img.pixels[(y0 + y) * img.width + x0..(y0 + y) * img.width + x1];
        out.pixels[y * w..(y + 1) * w].copy_from_slice(src);
    }
    out
}

/// The ORB features of an image.
pub fn extract(img: &GreyImage, p: &OrbParams) -> OrbFeatures {
    let umax = orientation::umax();
    let levels = pyramid(img, p);
    let wanted = features_per_level(p);
    let scale = scales(p);
    let mut out = OrbFeatures::default();
    for (l, level) in levels.iter().enumerate() {
        let corners = level_corners(level, wanted[l], p);
        if corners.is_empty() {
            continue;
        }
        let blurred = filters::gaussian_blur_7(level);
        for (x, y, response) in corners {
            let (cx, cy) = (x as usize, y as usize);
            let angle = orientation::ic_angle(level, cx, cy, &umax);
            out.descriptors.push(describe(&blurred, x, y, angle));
            let s = if l == 0 { 1.0 } else { scale[l] };
            out.keypoints.push(Keypoint {
                x: x * s,
                y: y * s,
                octave: l,
                angle,
                response,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_and_their_shares_are_orb_slam3_s() {
        let p = OrbParams::default();
        assert_eq!(
            features_per_level(&p),
            vec![217, 181, 151, 126, 105, 87, 73, 60]
        );
        let img = GreyImage::filled(640, 480, 0);
        let sizes: Vec<(usize, usize)> = pyramid(&img, &p)
            .iter()
            .map(|l| (l.width, l.height))
            .collect();
        assert_eq!(
            sizes,
            vec![
                (640, 480),
                (533, 400),
                (444, 333),
                (370, 278),
                (309, 231),
                (257, 193),
                (214, 161),
                (179, 134)
            ]
        );
    }

    #[test]
    fn a_textured_image_gives_features_inside_the_borders() {
        // Random blocks: plenty of corners on every level.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (w, h) = (320, 240);
        let blocks: Vec<u8> = (0..(w / 8) * (h / 8))
            .map(|_| rng.gen_range(0..=255))
            .collect();
        let mut img = GreyImage::filled(w, h, 0);
        for y in 0..h {
            for x in 0..w {
                img.pixels[y * w + x] = blocks[(y / 8) * (w / 8) + x / 8];
            }
        }
        let f = extract(&img, &OrbParams::default());
        assert_eq!(f.keypoints.len(), f.descriptors.len());
        assert!(f.keypoints.len() > 500, "{}", f.keypoints.len());
        for k in &f.keypoints {
            let s = scales(&OrbParams::default())[k.octave];
            let margin = (EDGE_THRESHOLD as f32) * s - 1e-3;
            assert!(k.x >= margin && k.y >= margin, "{k:?}");
            assert!(
                k.x <= w as f32 - margin && k.y <= h as f32 - margin,
                "{k:?}"
            );
            assert!((0.0..360.0).contains(&k.angle));
        }
        assert!(f.keypoints.iter().any(|k| k.octave == 7));
        // Deterministic.
        assert_eq!(f, extract(&img, &OrbParams::default()));
    }
}
