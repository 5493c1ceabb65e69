//! Keypoint orientation by the intensity centroid (Rosin 1999) over a circular patch of
//! radius 15, as ORB computes it: the angle of the first moments `(m_10, m_01)` in degrees,
//! through OpenCV's `fastAtan2` approximation so that the angle, and so the descriptor,
//! is the one ORB-SLAM3 computes.

use crate::images::GreyImage;

/// Half the patch size: the radius of the circular patch.
pub const HALF_PATCH_SIZE: usize = 15;

/// For each row offset `v` in `0..=15`, the half-width `u_max[v]` of the circular patch:
/// `round(sqrt(15^2 - v^2))` below 45 degrees, mirrored above so the patch is symmetric.
pub fn umax() -> [usize; HALF_PATCH_SIZE + 1] {
    let r = HALF_PATCH_SIZE as f64;
    let vmax = (r * std::f64::consts::SQRT_2 / 2.0 + 1.0).floor() as usize;
    let vmin = (r * std::f64::consts::SQRT_2 / 2.0).ceil() as usize;
    let mut u = [0usize; HALF_PATCH_SIZE + 1];
    for (v, slot) in u.iter_mut().enumerate().take(vmax + 1) {
        *slot = (r * r - (v * v) as f64).sqrt().round() as usize;
    }
    // The upper part mirrors the lower one.
    let mut v0 = 0;
    let mut v = HALF_PATCH_SIZE;
    while v >= vmin {
        while u[v0] == u[v0 + 1] {
            v0 += 1;
        }
        u[v] = v0;
        v0 += 1;
        v -= 1;
    }
    u
}

/// OpenCV's `fastAtan2(y, x)`: the angle of `(x, y)` in degrees in `[0, 360)`, from a
/// 7th-order polynomial of the smaller-over-larger ratio, in single precision.
// (The coefficients as OpenCV writes them, rounded to single precision by the compiler.)
#[allow(clippy::excessive_precision)]
pub fn fast_atan2(y: f32, x: f32) -> f32 {
    let deg = (180.0 / std::f64::consts::PI) as f32;
    let p1 = 0.9997878412794807_f32 * deg;
    let p3 = -0.3258083974640975_f32 * deg;
    let p5 = 0.1555786518463281_f32 * deg;
    let p7 = -0.04432655554792128_f32 * deg;
    let (ax, ay) = (x.abs(), y.abs());
    let eps = f64::EPSILON as f32;
    let mut a = if ax >= ay {
        let c = ay / (ax + eps);
        let c2 = c * c;
        (((p7 * c2 + p5) * c2 + p3) * c2 + p1) * c
    } else {
        let c = ax / (ay + eps);
        let c2 = c * c;
        90.0 - (((p7 * c2 + p5) * c2 + p3) * c2 + p1) * c
    };
    if x < 0.0 {
        a = 180.0 - a;
    }
    if y < 0.0 {
        a = 360.0 - a;
    }
    a
}

/// The orientation in degrees of the patch centred on `(x, y)` (at least 15 from every
/// border), with `umax` from [`umax`].
pub fn ic_angle(img: &GreyImage, x: usize, y: usize, umax: &[usize; HALF_PATCH_SIZE + 1]) -> f32 {
    let h = HALF_PATCH_SIZE as i32;
    let at =
        |dx: i32, dy: i32| i32::from(img.at((x as i32 + dx) as usize, (y as i32 + dy) as usize));
    let (mut m01, mut m10) = (0i32, 0i32);
    for u in -h..=h {
        m10 += u * at(u, 0);
    }
    for v in 1..=h {
        let d = umax[v as usize] as i32;
        let mut v_sum = 0;
        for u in -d..=d {
            let (plus, minus) = (at(u, v), at(u, -v));
            v_sum += plus - minus;
            m10 += u * (plus + minus);
        }
        m01 += v * v_sum;
    }
    fast_atan2(m01 as f32, m10 as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_patch_is_a_symmetric_disc() {
        let u = umax();
        assert_eq!(u[0], 15);
        assert_eq!(u[15], 3);
        // Symmetric about the diagonal: the number of rows with half-width >= k equals
        // u[k] + 1 for every k (the disc's outline read by rows and by columns agree).
        for k in 0..=15 {
            let rows = (0..=15).filter(|&v| u[v] >= k).count();
            assert_eq!(rows, u[k] + 1, "{k}: {u:?}");
        }
    }

    #[test]
    fn fast_atan2_is_within_a_hundredth_of_a_degree() {
        for k in 0..3600 {
            let t = (k as f64 * 0.1 + 0.05).to_radians();
            let (y, x) = ((3.0 * t.sin()) as f32, (3.0 * t.cos()) as f32);
            let a = f64::from(fast_atan2(y, x));
            let exact = t.to_degrees();
            assert!((a - exact).abs() < 0.01, "{exact}: {a}");
        }
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
    }

    #[test]
    fn a_ramp_points_up_its_gradient() {
        // Intensity rising with x: the centroid lies towards +x, angle 0; rising with y: 90.
        let mut img = GreyImage::filled(41, 41, 0);
        for y in 0..41 {
            for x in 0..41 {
                img.pixels[y * 41 + x] = (4 * x) as u8;
            }
        }
        let u = umax();
        assert!(ic_angle(&img, 20, 20, &u).abs() < 0.01);
        for y in 0..41 {
            for x in 0..41 {
                img.pixels[y * 41 + x] = (4 * y) as u8;
            }
        }
        assert!((ic_angle(&img, 20, 20, &u) - 90.0).abs() < 0.01);
    }
}
