//! Categorical colours for submaps and descriptors: the seven colours of matplotlib's
//! "tab10" that mean nothing here (its red, green and grey are reserved), then a
//! Glasbey-style sequence, each colour the one farthest (in CIELAB) from white, black, the
//! reserved colours of [`super::style`] and every colour before it, so that
//! [`PALETTE_LEN`] colours stay distinguishable.

use std::sync::OnceLock;

use plotters::style::RGBColor;

use super::style::{FALSE_RED, GT_GREY, TRUE_GREEN};

/// How many colours the palette has before it repeats.
pub const PALETTE_LEN: usize = 40;

/// The least CIELAB distance of a palette colour from a reserved colour.
const RESERVED_MARGIN: f64 = 25.0;

/// The least CIELAB distance from the red and the green that mark wrong and right joins.
const SIGNAL_MARGIN: f64 = 40.0;

/// The least CIELAB chroma of a palette colour: no greys, which the ground truth uses.
const MIN_CHROMA: f64 = 20.0;

/// The colours that mean something and are never used for a category.
pub(crate) const RESERVED: [RGBColor; 5] = [
    RGBColor(255, 255, 255),
    RGBColor(0, 0, 0),
    GT_GREY,
    FALSE_RED,
    TRUE_GREEN,
];

/// The first colours, familiar from matplotlib ("tab10" without red, green and grey).
const FIRST: [RGBColor; 7] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The `k`-th categorical colour (repeating after [`PALETTE_LEN`]).
pub fn color(k: usize) -> RGBColor {
    let p = palette();
    p[k % p.len()]
}

/// The whole palette, computed once.
pub fn palette() -> &'static [RGBColor] {
    static PALETTE: OnceLock<Vec<RGBColor>> = OnceLock::new();
    PALETTE.get_or_init(|| glasbey(PALETTE_LEN))
}

/// Whether `c` may be a categorical colour: coloured enough, and apart from the reserved
/// colours (farther still from the red and green of wrong and right joins).
fn allowed(c: RGBColor) -> bool {
    let l = lab(c);
    let chroma = (l[1] * l[1] + l[2] * l[2]).sqrt();
    chroma >= MIN_CHROMA
        && RESERVED.iter().all(|&x| delta_e(c, x) >= RESERVED_MARGIN)
        && [FALSE_RED, TRUE_GREEN]
            .iter()
            .all(|&x| delta_e(c, x) >= SIGNAL_MARGIN)
}

/// An sRGB colour in CIELAB (D65).
pub(crate) fn lab(c: RGBColor) -> [f64; 3] {
    let lin = |v: u8| {
        let v = v as f64 / 255.0;
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    let (r, g, b) = (lin(c.0), lin(c.1), lin(c.2));
    let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047;
    let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883;
    let f = |t: f64| {
        if t > 0.008856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// The CIE76 distance of two colours.
pub(crate) fn delta_e(a: RGBColor, b: RGBColor) -> f64 {
    let (p, q) = (lab(a), lab(b));
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

/// [`FIRST`], then Glasbey's greedy sequence over an sRGB grid up to `n` colours:
/// lightness 30 to 82 (visible on white, apart from black), chroma at least
/// [`MIN_CHROMA`], away from the reserved colours, ties to the first.
fn glasbey(n: usize) -> Vec<RGBColor> {
    let levels: Vec<u8> = (0..=255).step_by(17).map(|v| v as u8).collect();
    let mut candidates: Vec<(RGBColor, [f64; 3])> = Vec::new();
    for &r in &levels {
        for &g in &levels {
            for &b in &levels {
                let c = RGBColor(r, g, b);
                let l = lab(c);
                if (30.0..=82.0).contains(&l[0]) && allowed(c) {
                    candidates.push((c, l));
                }
            }
        }
    }
    let dist = |p: &[f64; 3], q: &[f64; 3]| {
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
    };
    let mut nearest: Vec<f64> = candidates
        .iter()
        .map(|(_, l)| {
            RESERVED
                .iter()
                .map(|&x| dist(l, &lab(x)))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mut chosen: Vec<RGBColor> = FIRST.iter().copied().take(n).collect();
    for &c in &chosen {
        let l = lab(c);
        for (k, (_, m)) in candidates.iter().enumerate() {
            nearest[k] = nearest[k].min(dist(&l, m));
        }
    }
    while chosen.len() < n {
        let (best, _) =
            nearest
                .iter()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |(bk, bv), (k, &v)| {
                    if v > bv { (k, v) } else { (bk, bv) }
                });
        let (c, l) = candidates[best];
        chosen.push(c);
        for (k, (_, m)) in candidates.iter().enumerate() {
            nearest[k] = nearest[k].min(dist(&l, m));
        }
    }
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_palette_is_distinct_and_keeps_away_from_reserved_colours() {
        let p = palette();
        assert_eq!(p.len(), PALETTE_LEN);
        let mut least = f64::INFINITY;
        for (i, &a) in p.iter().enumerate() {
            for &b in &p[..i] {
                least = least.min(delta_e(a, b));
            }
            // apart from white, black, the ground truth's grey, and farther from the red
            // and green of wrong and right joins; no greys
            assert!(allowed(a), "{a:?}");
            for &r in &RESERVED {
                assert!(delta_e(a, r) >= RESERVED_MARGIN, "{a:?} near {r:?}");
            }
            assert!(delta_e(a, FALSE_RED) >= SIGNAL_MARGIN, "{a:?} near red");
            assert!(delta_e(a, TRUE_GREEN) >= SIGNAL_MARGIN, "{a:?} near green");
        }
        // 40 colours, each at least this far from every other (a just-noticeable
        // difference is about 2.3)
        assert!(least >= 12.0, "least distance {least}");
        let first30 = &p[..30];
        let mut distinct: Vec<_> = first30.iter().map(|c| (c.0, c.1, c.2)).collect();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), 30);
        assert_eq!(color(0), color(PALETTE_LEN));
    }

    #[test]
    fn pure_red_green_and_grey_are_not_allowed() {
        for c in [
            RGBColor(255, 0, 0),
            RGBColor(0, 221, 0),
            RGBColor(51, 102, 0),
            RGBColor(119, 119, 119),
        ] {
            assert!(!allowed(c), "{c:?}");
            assert!(!palette().contains(&c), "{c:?}");
        }
    }

    #[test]
    fn lab_matches_known_values() {
        let white = lab(RGBColor(255, 255, 255));
        assert!(
            (white[0] - 100.0).abs() < 0.01 && white[1].abs() < 0.01,
            "{white:?}"
        );
        let red = lab(RGBColor(255, 0, 0));
        // sRGB red is L 53.24, a 80.09, b 67.20
        assert!((red[0] - 53.24).abs() < 0.05, "{red:?}");
        assert!(
            (red[1] - 80.09).abs() < 0.2 && (red[2] - 67.20).abs() < 0.2,
            "{red:?}"
        );
    }
}
