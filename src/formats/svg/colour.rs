//! One colour per airframe, however many airframes fly.
//!
//! Eight of Tableau's ten first (tuned to stay apart on white; its red and grey are left out
//! because the radar circles are red and the graticule grey). Past those, each next colour is
//! the one of a fixed set of mid-lightness CIE LCh colours that lies farthest (CIE76 ΔE) from
//! every colour taken and from the map's own red, grey, black and white: no two airframes
//! look alike for as long as the set allows, and none is mistaken for a radar or the paper.

use std::collections::BTreeSet;

const TABLEAU: [[u8; 3]; 8] = [
    [0x1f, 0x77, 0xb4],
    [0x2c, 0xa0, 0x2c],
    [0xff, 0x7f, 0x0e],
    [0x94, 0x67, 0xbd],
    [0x17, 0xbe, 0xcf],
    [0x8c, 0x56, 0x4b],
    [0xe3, 0x77, 0xc2],
    [0xbc, 0xbd, 0x22],
];

/// Colours of the map itself that an airframe's must stay away from: radar red, graticule
/// grey, targets' black, the white ground.
const RESERVED: [[u8; 3]; 4] = [
    [0xd6, 0x27, 0x28],
    [0x9a, 0xa4, 0xad],
    [0x00, 0x00, 0x00],
    [0xff, 0xff, 0xff],
];

/// `n` colours as `#rrggbb`, no two alike.
pub(super) fn palette(n: usize) -> Vec<String> {
    let candidates = candidates();
    // Each candidate's ΔE to the nearest colour taken (or reserved) so far.
    let mut nearest: Vec<f64> = candidates
        .iter()
        .map(|c| {
            RESERVED
                .iter()
                .map(|r| delta_e(lab(*r), lab(*c)))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mut out: Vec<[u8; 3]> = Vec::with_capacity(n);
    let mut seen = BTreeSet::new();
    for i in 0..n {
        let next = match TABLEAU.get(i) {
            Some(c) => Some(*c),
            None => nearest
                .iter()
                .enumerate()
                .filter(|(_, d)| **d > 0.0)
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|(k, _)| candidates[k]),
        };
        // Past the set's size every candidate is taken: a fresh one, nudged till unseen.
        let mut c = next.unwrap_or_else(|| spill(i, 0));
        let mut nudge = 0;
        while seen.contains(&c) {
            nudge += 1;
            c = spill(i, nudge);
        }
        seen.insert(c);
        let lc = lab(c);
        for (d, cand) in nearest.iter_mut().zip(&candidates) {
            *d = d.min(delta_e(lc, lab(*cand)));
        }
        out.push(c);
    }
    out.iter()
        .map(|[r, g, b]| format!("#{r:02x}{g:02x}{b:02x}"))
        .collect()
}

/// The fixed set: LCh lightness 34–56 (dark enough for a thin line on white), three chromas,
/// hues every 10°, those sRGB can show.
fn candidates() -> Vec<[u8; 3]> {
    let mut out = Vec::new();
    for l in [34.0, 45.0, 56.0] {
        for c in [45.0, 60.0, 75.0] {
            for h in (0..36).map(|k| k as f64 * 10.0) {
                if let Some(rgb) = lch_to_srgb(l, c, h) {
                    out.push(rgb);
                }
            }
        }
    }
    out
}

/// A colour for past the fixed set: the golden angle spreads hues with no two close early on.
fn spill(i: usize, nudge: usize) -> [u8; 3] {
    let h = (i as f64 * 137.507_764 + nudge as f64 * 3.0).rem_euclid(360.0);
    let l = [40.0, 52.0, 30.0][i % 3];
    lch_to_srgb(l, 30.0, h).unwrap_or([0x55, 0x55, 0x55])
}

fn delta_e(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

// D65 white.
const WHITE: [f64; 3] = [0.950_47, 1.0, 1.088_83];

fn lab_f(t: f64) -> f64 {
    if t > 216.0 / 24389.0 {
        t.cbrt()
    } else {
        (24389.0 / 27.0 * t + 16.0) / 116.0
    }
}

fn lab_f_inv(t: f64) -> f64 {
    if t.powi(3) > 216.0 / 24389.0 {
        t.powi(3)
    } else {
        (116.0 * t - 16.0) * 27.0 / 24389.0
    }
}

fn to_linear(v: u8) -> f64 {
    let c = v as f64 / 255.0;
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn from_linear(c: f64) -> f64 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// CIE L*a*b* of an sRGB colour.
fn lab(rgb: [u8; 3]) -> [f64; 3] {
    let [r, g, b] = rgb.map(to_linear);
    let x = 0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b;
    let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
    let z = 0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b;
    let (fx, fy, fz) = (
        lab_f(x / WHITE[0]),
        lab_f(y / WHITE[1]),
        lab_f(z / WHITE[2]),
    );
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// The sRGB colour of CIE LCh(ab), or None outside the sRGB gamut.
fn lch_to_srgb(l: f64, c: f64, h_deg: f64) -> Option<[u8; 3]> {
    let (a, b) = (c * h_deg.to_radians().cos(), c * h_deg.to_radians().sin());
    let fy = (l + 16.0) / 116.0;
    let (fx, fz) = (fy + a / 500.0, fy - b / 200.0);
    let (x, y, z) = (
        WHITE[0] * lab_f_inv(fx),
        WHITE[1] * lab_f_inv(fy),
        WHITE[2] * lab_f_inv(fz),
    );
    let r = 3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z;
    let g = -0.969_266 * x + 1.876_010_8 * y + 0.041_556 * z;
    let bl = 0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z;
    let mut out = [0u8; 3];
    for (o, v) in out.iter_mut().zip([r, g, bl]) {
        if !(-1e-9..=1.0 + 1e-9).contains(&v) {
            return None;
        }
        *o = (from_linear(v.clamp(0.0, 1.0)) * 255.0).round() as u8;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rgb(hex: &str) -> [u8; 3] {
        let v = u32::from_str_radix(&hex[1..], 16).expect("hex");
        [(v >> 16) as u8, (v >> 8) as u8, v as u8]
    }

    #[test]
    fn sixty_airframes_get_colours_no_two_alike_and_none_like_the_radars() {
        let p = palette(60);
        let labs: Vec<[f64; 3]> = p.iter().map(|c| lab(rgb(c))).collect();
        let mut closest = f64::INFINITY;
        for i in 0..labs.len() {
            for j in 0..i {
                closest = closest.min(delta_e(labs[i], labs[j]));
            }
        }
        // ΔE 2.3 is a just-noticeable difference; well above it, lines tell apart.
        assert!(
            closest > 12.0,
            "two of 60 colours are ΔE {closest:.1} apart"
        );
        for (c, l) in p.iter().zip(&labs) {
            for r in RESERVED {
                assert!(delta_e(*l, lab(r)) > 12.0, "{c} is too like {r:?}");
            }
        }
    }

    #[test]
    fn beyond_the_fixed_set_colours_stay_distinct() {
        let p = palette(600);
        assert_eq!(p.iter().collect::<BTreeSet<_>>().len(), 600);
        assert_eq!(p[0], "#1f77b4");
    }

    #[test]
    fn lab_of_white_and_lch_round_trip() {
        let w = lab([255, 255, 255]);
        assert!((w[0] - 100.0).abs() < 0.01 && w[1].abs() < 0.01 && w[2].abs() < 0.01);
        let c = lch_to_srgb(50.0, 40.0, 300.0).expect("in gamut");
        let l = lab(c);
        assert!((l[0] - 50.0).abs() < 0.5, "{l:?}");
        assert!((l[1].hypot(l[2]) - 40.0).abs() < 1.0, "{l:?}");
        assert_eq!(lch_to_srgb(50.0, 200.0, 0.0), None);
    }
}
