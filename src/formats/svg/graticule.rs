//! Parallels and meridians over the local plane.
//!
//! The plane is an orthographic projection around the scenario's origin ([`crate::geo`]), so
//! away from the origin a parallel is not a straight line of the plane: each line is sampled
//! in latitude/longitude and projected point by point.

use super::View;
use super::labels::{Anchor, Placer, Spot, spot};
use crate::geo::LocalFrame;
use crate::units::LatLon;
use std::fmt::Write;

/// Round spacings, degrees; the first that puts at most this many lines across is used.
const STEPS: [f64; 16] = [
    0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 30.0,
];
const MOST_LINES: f64 = 8.0;
const SAMPLES: usize = 48;

/// A line of the graticule: its degrees and its label.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Line {
    pub parallel: bool,
    pub deg: f64,
    pub label: String,
}

/// The spacing for a view whose corners span these many degrees.
pub(super) fn step_for(span_deg: f64) -> f64 {
    STEPS
        .into_iter()
        .find(|s| span_deg / s <= MOST_LINES)
        .unwrap_or(90.0)
}

fn decimals(step: f64) -> usize {
    (0..4)
        .find(|&d| {
            let v = step * 10f64.powi(d as i32);
            (v - v.round()).abs() < 1e-9
        })
        .unwrap_or(3)
}

/// Longitude into (-180, 180].
fn wrap(lon: f64) -> f64 {
    let w = (lon + 180.0).rem_euclid(360.0) - 180.0;
    if w == -180.0 { 180.0 } else { w }
}

pub(super) fn label(parallel: bool, deg: f64, step: f64) -> String {
    let d = decimals(step);
    let v = if parallel { deg } else { wrap(deg) };
    // Below the printed precision a value is zero: no "0.00°S" for the equator.
    let shown = format!("{:.d$}", v.abs());
    let zero = shown.chars().all(|c| c == '0' || c == '.');
    let hemi = match (parallel, zero, v < 0.0) {
        (_, true, _) => "",
        (true, _, true) => "S",
        (true, _, false) => "N",
        (false, _, true) => "W",
        (false, _, false) => "E",
    };
    format!("{shown}°{hemi}")
}

/// Draws the graticule into `out` (lines, then their labels at the view's left and top edges,
/// placed through `placer`) and returns the lines drawn.
pub(super) fn draw(
    out: &mut String,
    frame: &LocalFrame,
    view: &View,
    placer: &mut Placer,
) -> Vec<Line> {
    let origin_lon = frame.to_latlon(view.km(view.ox, view.oy)).lon_deg;
    // Longitudes are unwrapped around one corner's so that a view across the antimeridian
    // still has one continuous range.
    let unwrap = |lon: f64| origin_lon + wrap(lon - origin_lon);
    let (mut lat0, mut lat1, mut lon0, mut lon1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let n = 24;
    for i in 0..=n {
        let t = i as f64 / n as f64;
        for (x, y) in [
            (view.ox + t * view.w, view.oy),
            (view.ox + t * view.w, view.oy + view.h),
            (view.ox, view.oy + t * view.h),
            (view.ox + view.w, view.oy + t * view.h),
        ] {
            let ll = frame.to_latlon(view.km(x, y));
            lat0 = lat0.min(ll.lat_deg);
            lat1 = lat1.max(ll.lat_deg);
            let lon = unwrap(ll.lon_deg);
            lon0 = lon0.min(lon);
            lon1 = lon1.max(lon);
        }
    }
    if ![lat0, lat1, lon0, lon1].iter().all(|v| v.is_finite()) || lat1 <= lat0 || lon1 <= lon0 {
        return Vec::new();
    }
    let (lat0, lat1) = (lat0.max(-89.9), lat1.min(89.9));
    let step = step_for((lat1 - lat0).max(lon1 - lon0));
    let values = |a: f64, b: f64| {
        let (k0, k1) = ((a / step).ceil() as i64, (b / step).floor() as i64);
        (k0..=k1).map(|k| k as f64 * step).collect::<Vec<_>>()
    };
    let mut lines = Vec::new();
    let mut labels: Vec<(Line, Spot)> = Vec::new();
    let _ = writeln!(
        out,
        r##"<g class="graticule" fill="none" stroke="#9aa4ad" stroke-width="0.7" stroke-opacity="0.8">"##
    );
    for (parallel, deg) in values(lat0, lat1)
        .into_iter()
        .map(|d| (true, d))
        .chain(values(lon0, lon1).into_iter().map(|d| (false, d)))
    {
        let pts: Vec<(f64, f64)> = (0..=SAMPLES)
            .map(|i| {
                let t = i as f64 / SAMPLES as f64;
                let ll = if parallel {
                    LatLon::new(deg, wrap(lon0 + t * (lon1 - lon0)))
                } else {
                    LatLon::new(lat0 + t * (lat1 - lat0), wrap(deg))
                };
                view.xy(frame.to_local(ll))
            })
            .collect();
        let d: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
        let line = Line {
            parallel,
            deg,
            label: label(parallel, deg, step),
        };
        let _ = writeln!(
            out,
            r#"<path class="{}" data-deg="{deg}" d="M{}"/>"#,
            if parallel { "parallel" } else { "meridian" },
            d.join(" L")
        );
        // A parallel is labelled where it meets the left edge, a meridian the top edge.
        let edge = if parallel {
            view.ox + 2.0
        } else {
            view.oy + 2.0
        };
        let hit = pts.windows(2).find_map(|w| {
            let (a, b) = if parallel {
                (w[0].0, w[1].0)
            } else {
                (w[0].1, w[1].1)
            };
            if (a - edge) * (b - edge) > 0.0 || a == b {
                return None;
            }
            let t = (edge - a) / (b - a);
            Some(if parallel {
                w[0].1 + t * (w[1].1 - w[0].1)
            } else {
                w[0].0 + t * (w[1].0 - w[0].0)
            })
        });
        if let Some(at) = hit {
            let s = if parallel {
                spot(
                    view.ox + 3.0,
                    at - 3.0,
                    &line.label,
                    10.0,
                    false,
                    Anchor::Start,
                )
            } else {
                spot(
                    at + 3.0,
                    view.oy + 12.0,
                    &line.label,
                    10.0,
                    false,
                    Anchor::Start,
                )
            };
            labels.push((line.clone(), s));
        }
        lines.push(line);
    }
    out.push_str("</g>\n");
    for (line, s) in labels {
        if let Some(s) = placer.place([s]) {
            let _ = writeln!(
                out,
                r##"<text class="graticule-label" x="{:.1}" y="{:.1}" font-size="10" fill="#5b6670" data-deg="{}">{}</text>"##,
                s.x, s.y, line.deg, line.label
            );
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_say_the_hemisphere_at_the_spacing_precision() {
        assert_eq!(label(true, -35.0, 1.0), "35°S");
        assert_eq!(label(false, 149.5, 0.5), "149.5°E");
        assert_eq!(label(false, -0.25, 0.25), "0.25°W");
        assert_eq!(label(true, 0.0, 0.1), "0.0°");
        assert_eq!(label(false, 181.0, 1.0), "179°W");
    }

    #[test]
    fn a_spacing_puts_a_few_lines_across() {
        assert_eq!(step_for(6.1), 1.0);
        assert_eq!(step_for(0.3), 0.05);
        assert!((2.0..=8.0).contains(&(40.0 / step_for(40.0))));
    }
}
