//! `map.svg`: the plan drawn for a person, in the scenario's local plane (north up, km).
//!
//! Radar detection circles (red, dashed), targets (black crosses), bases (squares), every flown
//! path in one colour per airframe, sensor footprints in the path's colour (S-2: the sensor's
//! range around each observed target; S-1: the swath strip beside each imaging leg), the
//! camera trigger points, a legend and a scale bar. Plain SVG 1.1, no scripts, no fonts
//! beyond a generic family, so browsers, Inkscape and rsvg render it alike.

use crate::flight::{FlownSortie, PointKind};
use crate::plan::Plan;
use crate::scenario::{SensorKind, Side};
use crate::units::Point2;
use std::collections::BTreeMap;
use std::fmt::Write;

const PALETTE: [&str; 10] = [
    "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#17becf", "#8c564b", "#e377c2", "#bcbd22",
    "#7f7f7f", "#d62728",
];

struct View {
    min: Point2,
    scale: f64,
    height: f64,
    margin: f64,
}

impl View {
    fn xy(&self, p: Point2) -> (f64, f64) {
        (
            self.margin + (p.x - self.min.x) * self.scale,
            self.height - self.margin - (p.y - self.min.y) * self.scale,
        )
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A round length (km) near a fifth of `span`: 1, 2 or 5 × 10ⁿ.
fn scale_bar_km(span: f64) -> f64 {
    let target = (span / 5.0).max(1e-6);
    let exp = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * exp)
        .find(|&v| v <= target)
        .unwrap_or(exp)
}

/// The SVG document of a plan and its flown sorties.
pub fn write(plan: &Plan, flown: &[FlownSortie]) -> String {
    let sc = &plan.scenario;
    let mut pts: Vec<Point2> = Vec::new();
    pts.extend(sc.bases.iter().map(|b| b.position));
    for g in &sc.groups {
        let r = g.radar.radius.0;
        pts.push(Point2::new(g.radar.position.x - r, g.radar.position.y - r));
        pts.push(Point2::new(g.radar.position.x + r, g.radar.position.y + r));
        pts.extend(g.targets.iter().map(|t| t.position));
    }
    for f in flown {
        pts.extend(f.points.iter().map(|p| p.local));
    }
    let (mut min, mut max) = (
        Point2::new(f64::INFINITY, f64::INFINITY),
        Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for p in &pts {
        min = Point2::new(min.x.min(p.x), min.y.min(p.y));
        max = Point2::new(max.x.max(p.x), max.y.max(p.y));
    }
    if !min.x.is_finite() {
        min = Point2::new(0.0, 0.0);
        max = Point2::new(1.0, 1.0);
    }
    let span = (max.x - min.x).max(max.y - min.y).max(1e-3);
    let (pad_min, pad_max) = (
        Point2::new(min.x - span * 0.03, min.y - span * 0.03),
        Point2::new(max.x + span * 0.03, max.y + span * 0.03),
    );
    let map_w = 900.0;
    let scale = map_w / (pad_max.x - pad_min.x).max(pad_max.y - pad_min.y);
    let margin = 20.0;
    // Wide enough for the longest legend line (about 7 px a character at 12 px).
    let longest = flown
        .iter()
        .map(|f| f.sortie_id.len() + f.airframe_id.len() + 22)
        .chain([32, sc.name.len()])
        .max()
        .unwrap_or(32);
    let legend_w = (longest as f64 * 7.0 + 40.0).max(260.0);
    let map_h = (pad_max.y - pad_min.y) * scale;
    let height = (map_h + 2.0 * margin).max(420.0);
    let width = (pad_max.x - pad_min.x) * scale + 2.0 * margin + legend_w;
    let v = View {
        min: pad_min,
        scale,
        height,
        margin,
    };
    let px = |km: f64| km * scale;

    let mut colour_of: BTreeMap<&str, &str> = BTreeMap::new();
    for f in flown {
        let n = colour_of.len();
        colour_of
            .entry(f.airframe_id.as_str())
            .or_insert(PALETTE[n % PALETTE.len()]);
    }

    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif" font-size="12">
<title>{}</title>
<rect width="100%" height="100%" fill="white"/>
<defs><clipPath id="map"><rect x="0" y="0" width="{:.1}" height="{height:.0}"/></clipPath></defs>
<g clip-path="url(#map)">"#,
        esc(&sc.name),
        width - legend_w - 4.0
    );

    // Radar circles.
    for g in &sc.groups {
        let (cx, cy) = v.xy(g.radar.position);
        let _ = writeln!(
            s,
            r##"<circle cx="{cx:.1}" cy="{cy:.1}" r="{:.1}" fill="#d62728" fill-opacity="0.06" stroke="#d62728" stroke-width="1" stroke-dasharray="6 4"><title>radar {} ({} km)</title></circle>"##,
            px(g.radar.radius.0),
            esc(&g.name),
            g.radar.radius.0
        );
        let _ = writeln!(
            s,
            r##"<path d="M{:.1} {:.1}l4 -7l4 7z" fill="#d62728"/>"##,
            cx - 4.0,
            cy + 3.0
        );
        // The group's name above its circle, clear of the targets near the radar.
        let _ = writeln!(
            s,
            r##"<text x="{cx:.1}" y="{:.1}" font-size="10" fill="#d62728" text-anchor="middle">{}</text>"##,
            cy - px(g.radar.radius.0) - 3.0,
            esc(&g.name)
        );
    }

    // Sensor footprints.
    for f in flown {
        let Some(sortie) = plan.sorties.iter().find(|x| x.id == f.sortie_id) else {
            continue;
        };
        let colour = colour_of
            .get(f.airframe_id.as_str())
            .copied()
            .unwrap_or("#000");
        for obs in &sortie.observations {
            let Some(sensor) = sc.sensor(&obs.sensor) else {
                continue;
            };
            match &sensor.kind {
                SensorKind::Optical { range } => {
                    let target = sc
                        .groups
                        .iter()
                        .flat_map(|g| g.targets.iter())
                        .find(|t| t.name == obs.target);
                    if let Some(t) = target {
                        let (cx, cy) = v.xy(t.position);
                        let _ = writeln!(
                            s,
                            r#"<circle cx="{cx:.1}" cy="{cy:.1}" r="{:.1}" fill="none" stroke="{colour}" stroke-width="0.8" stroke-dasharray="2 3"/>"#,
                            px(range.0)
                        );
                    }
                }
                SensorKind::SideLooking { side, swath } => {
                    // The straight imaging leg: the segment of path_km holding the observation.
                    let leg = sortie.path_km.windows(2).min_by(|a, b| {
                        seg_dist(obs.at_km, a[0], a[1]).total_cmp(&seg_dist(obs.at_km, b[0], b[1]))
                    });
                    if let Some(w) = leg {
                        let (a, b) = (w[0], w[1]);
                        let len = a.distance(b).0.max(1e-9);
                        let sign = if *side == Side::Right { -1.0 } else { 1.0 };
                        // Left normal of the leg, flipped for the right side.
                        let n = Point2::new(
                            -(b.y - a.y) / len * sign * swath.0,
                            (b.x - a.x) / len * sign * swath.0,
                        );
                        let quad = [
                            a,
                            b,
                            Point2::new(b.x + n.x, b.y + n.y),
                            Point2::new(a.x + n.x, a.y + n.y),
                        ];
                        let d: Vec<String> = quad
                            .iter()
                            .map(|&p| {
                                let (x, y) = v.xy(p);
                                format!("{x:.1},{y:.1}")
                            })
                            .collect();
                        let _ = writeln!(
                            s,
                            r#"<polygon points="{}" fill="{colour}" fill-opacity="0.18" stroke="none"/>"#,
                            d.join(" ")
                        );
                    }
                }
            }
        }
    }

    // Flown paths; the take-off climb-out leg dashed.
    for f in flown {
        let colour = colour_of
            .get(f.airframe_id.as_str())
            .copied()
            .unwrap_or("#000");
        let climb = f.points.iter().position(|p| p.kind == PointKind::ClimbOut);
        if let Some(c) = climb {
            let (x0, y0) = v.xy(f.points[0].local);
            let (x1, y1) = v.xy(f.points[c].local);
            let _ = writeln!(
                s,
                r#"<line x1="{x0:.1}" y1="{y0:.1}" x2="{x1:.1}" y2="{y1:.1}" stroke="{colour}" stroke-width="1.8" stroke-dasharray="5 4"><title>{}: take-off climb-out</title></line>"#,
                esc(&f.sortie_id)
            );
        }
        let d: Vec<String> = f
            .points
            .iter()
            .skip(climb.unwrap_or(0))
            .map(|p| {
                let (x, y) = v.xy(p.local);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="1.8" stroke-linejoin="round" data-airframe="{}"><title>{} ({}, {}): {} km flown</title></polyline>"#,
            d.join(" "),
            esc(&f.airframe_id),
            esc(&f.sortie_id),
            esc(&f.airframe_type),
            esc(&f.airframe_id),
            flown_km(plan, f)
        );
        for p in &f.points {
            if let PointKind::Observation(_) = p.kind {
                let (x, y) = v.xy(p.local);
                let _ = writeln!(
                    s,
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="3.2" fill="white" stroke="{colour}" stroke-width="1.6"/>"#
                );
            }
        }
    }

    // Targets and bases on top.
    // Names only where they have room: a target whose nearest neighbour is under 40 px away
    // keeps its cross and a tooltip, and its group's name at the radar says where it is.
    let all: Vec<Point2> = sc
        .groups
        .iter()
        .flat_map(|g| g.targets.iter().map(|t| t.position))
        .collect();
    let roomy = |p: Point2| {
        all.iter()
            .filter(|&&q| q != p)
            .all(|&q| px(q.distance(p).0) >= 40.0)
    };
    for g in &sc.groups {
        for t in &g.targets {
            let (x, y) = v.xy(t.position);
            let label = if roomy(t.position) {
                esc(&t.name)
            } else {
                String::new()
            };
            let _ = writeln!(
                s,
                r##"<path d="M{:.1} {:.1}l6 6m0 -6l-6 6" stroke="black" stroke-width="1.4"><title>{}</title></path><text x="{:.1}" y="{:.1}" font-size="9" fill="#444">{}</text>"##,
                x - 3.0,
                y - 3.0,
                esc(&t.name),
                x + 5.0,
                y + 11.0,
                label
            );
        }
    }
    for b in &sc.bases {
        let (x, y) = v.xy(b.position);
        let _ = writeln!(
            s,
            r##"<rect x="{:.1}" y="{:.1}" width="10" height="10" fill="#333"/><text x="{:.1}" y="{:.1}" font-weight="bold">{}</text>"##,
            x - 5.0,
            y - 5.0,
            x + 8.0,
            y - 7.0,
            esc(&b.name)
        );
    }

    s.push_str("</g>\n");

    // Scale bar, bottom left of the map.
    let bar = scale_bar_km(pad_max.x - pad_min.x);
    let (bx, by) = (margin + 10.0, height - margin - 12.0);
    let label = if bar >= 1.0 {
        format!("{bar} km")
    } else {
        format!("{} m", bar * 1000.0)
    };
    let _ = writeln!(
        s,
        r#"<g><rect x="{bx:.1}" y="{:.1}" width="{:.1}" height="5" fill="black"/><rect x="{bx:.1}" y="{:.1}" width="{:.1}" height="5" fill="white" stroke="black" stroke-width="0.8"/><text x="{bx:.1}" y="{:.1}">{label}</text><text x="{bx:.1}" y="{:.1}" font-size="10">north up</text></g>"#,
        by - 5.0,
        px(bar),
        by - 5.0,
        px(bar) / 2.0,
        by - 9.0,
        by + 12.0
    );

    // Legend.
    let lx = width - legend_w + 10.0;
    let mut ly = margin + 10.0;
    let _ = writeln!(
        s,
        r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#fafafa" stroke="#999"/>"##,
        lx - 8.0,
        margin - 5.0,
        legend_w - 12.0,
        height - 2.0 * margin + 5.0
    );
    let _ = writeln!(
        s,
        r#"<text x="{lx:.1}" y="{:.1}" font-weight="bold">{}</text>"#,
        ly + 4.0,
        esc(&sc.name)
    );
    ly += 22.0;
    let fixed = [
        (
            r##"<rect x="{x}" y="{y}" width="10" height="10" fill="#333"/>"##,
            "base",
        ),
        (
            r#"<path d="M{x} {y}l8 8m0 -8l-8 8" stroke="black" stroke-width="1.4"/>"#,
            "target",
        ),
        (
            r##"<rect x="{x}" y="{y}" width="14" height="10" fill="#d62728" fill-opacity="0.1" stroke="#d62728" stroke-dasharray="3 2"/>"##,
            "radar detection circle",
        ),
        (
            r##"<circle cx="{cx}" cy="{cy}" r="4" fill="white" stroke="#333" stroke-width="1.6"/>"##,
            "camera trigger",
        ),
        (
            r##"<rect x="{x}" y="{y}" width="14" height="10" fill="#333" fill-opacity="0.18"/>"##,
            "S-1 swath beside an imaging leg",
        ),
        (
            r##"<circle cx="{cx}" cy="{cy}" r="5" fill="none" stroke="#333" stroke-dasharray="2 2"/>"##,
            "S-2 range around a target",
        ),
        (
            r##"<line x1="{x}" y1="{cy}" x2="{x2}" y2="{cy}" stroke="#333" stroke-width="1.8" stroke-dasharray="5 4"/>"##,
            "take-off climb-out",
        ),
    ];
    for (shape, label) in fixed {
        let shape = shape
            .replace("{x}", &format!("{lx:.1}"))
            .replace("{y}", &format!("{:.1}", ly - 9.0))
            .replace("{cx}", &format!("{:.1}", lx + 5.0))
            .replace("{cy}", &format!("{:.1}", ly - 4.0))
            .replace("{x2}", &format!("{:.1}", lx + 16.0));
        let _ = writeln!(
            s,
            r#"{shape}<text x="{:.1}" y="{ly:.1}">{label}</text>"#,
            lx + 22.0
        );
        ly += 18.0;
    }
    ly += 6.0;
    for f in flown {
        if ly > height - margin - 10.0 {
            let _ = writeln!(s, r#"<text x="{lx:.1}" y="{ly:.1}">…</text>"#);
            break;
        }
        let colour = colour_of
            .get(f.airframe_id.as_str())
            .copied()
            .unwrap_or("#000");
        let what = plan
            .sorties
            .iter()
            .find(|x| x.id == f.sortie_id)
            .and_then(|x| x.sensor.clone())
            .unwrap_or_else(|| "relay".into());
        let _ = writeln!(
            s,
            r#"<line x1="{lx:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="3"/><text x="{:.1}" y="{ly:.1}">{} · {} · {} · {} km</text>"#,
            ly - 4.0,
            lx + 16.0,
            ly - 4.0,
            lx + 22.0,
            esc(&f.sortie_id),
            esc(&f.airframe_id),
            esc(&what),
            flown_km(plan, f)
        );
        ly += 18.0;
    }
    s.push_str("</svg>\n");
    s
}

fn seg_dist(p: Point2, a: Point2, b: Point2) -> f64 {
    let len2 = (b.x - a.x).powi(2) + (b.y - a.y).powi(2);
    let t = if len2 > 0.0 {
        (((p.x - a.x) * (b.x - a.x) + (p.y - a.y) * (b.y - a.y)) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a.lerp(b, t)).0
}

/// A sortie's length as its mission flies it (what report.md and `validate` print, to the
/// metre), or the drawn path's while the mission has not been checked.
fn flown_km(plan: &Plan, f: &FlownSortie) -> String {
    plan.sorties
        .iter()
        .find(|s| s.id == f.sortie_id)
        .and_then(|s| s.flown.as_ref())
        .map_or_else(
            || format!("{:.1}", f.dubins_length.0),
            |fl| format!("{:.3}", fl.length_km.0),
        )
}
