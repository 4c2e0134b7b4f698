//! `map.svg`: the plan drawn for a person, in the scenario's local plane (north up, km).
//!
//! This module owns the whole drawing, bottom layer first:
//! - a lat/lon graticule (parallels and meridians at a round spacing for the extent, labelled
//!   in degrees at the left and top edges; [`graticule`]);
//! - radar detection circles (red, dashed) and sensor footprints in the path's colour (S-2:
//!   the sensor's range around each observed target; S-1: the swath strip beside each imaging
//!   leg);
//! - relay routes, thin and dashed, under the reconnaissance routes, so that the S-1/S-2
//!   paths a planner briefs from are never hidden by a relay; camera trigger points;
//! - targets (black crosses, named where they have room), bases (squares);
//! - labels: each base, each target group at its targets' centre, each sortie at a clear
//!   point of its path. A label that would overlap one placed before it is left off and named
//!   in the legend instead ([`labels`]);
//! - a scale bar, and a legend sized to what it lists (in more columns when it would be
//!   taller than the map);
//! - when a target group spans less than a twentieth of the theatre's width, a zoomed panel
//!   of it below the map: its targets named, its radar, footprints and the routes through it.
//!
//! Every airframe has its own colour at any fleet size ([`colour`]); an airframe flying two
//! sorties keeps it. Plain SVG 1.1, no scripts, no fonts beyond a generic family, so browsers,
//! Inkscape and rsvg render it alike.

mod colour;
mod graticule;
mod labels;
#[cfg(test)]
mod tests;

use crate::flight::{FlownSortie, PointKind};
use crate::plan::{Plan, Sortie};
use crate::scenario::{Role, SensorKind, Side};
use crate::units::Point2;
use labels::{Anchor, Placer, Rect, Spot, spot};
use std::collections::BTreeMap;
use std::fmt::Write;

const MAP_PX: f64 = 900.0;
const MARGIN: f64 = 20.0;
const ROW: f64 = 18.0;
const LEGEND_FONT: f64 = 12.0;
/// A target group narrower than this share of the theatre gets a zoomed panel.
const PANEL_BELOW: f64 = 0.05;
const PANEL_PX: f64 = 220.0;
const PANEL_GAP: f64 = 18.0;
const PANEL_LINE: f64 = 12.0;
const PANEL_LINES: usize = 4;

/// A window of the local plane drawn into a rectangle of the document.
#[derive(Clone, Copy, Debug)]
struct View {
    /// Top left of the rectangle, px.
    ox: f64,
    oy: f64,
    w: f64,
    h: f64,
    /// The plane point at the rectangle's bottom left.
    min: Point2,
    /// Pixels per km.
    scale: f64,
}

impl View {
    fn xy(&self, p: Point2) -> (f64, f64) {
        (
            self.ox + (p.x - self.min.x) * self.scale,
            self.oy + self.h - (p.y - self.min.y) * self.scale,
        )
    }

    fn km(&self, x: f64, y: f64) -> Point2 {
        Point2::new(
            self.min.x + (x - self.ox) / self.scale,
            self.min.y + (self.oy + self.h - y) / self.scale,
        )
    }

    fn px(&self, km: f64) -> f64 {
        km * self.scale
    }

    fn max(&self) -> Point2 {
        Point2::new(
            self.min.x + self.w / self.scale,
            self.min.y + self.h / self.scale,
        )
    }

    fn rect(&self) -> Rect {
        Rect::new(self.ox, self.oy, self.ox + self.w, self.oy + self.h)
    }

    /// Whether a disc of radius `r` km around `p` shows in the window.
    fn shows(&self, p: Point2, r: f64) -> bool {
        let max = self.max();
        p.x + r >= self.min.x && p.x - r <= max.x && p.y + r >= self.min.y && p.y - r <= max.y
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

/// A flown sortie with what the drawing needs to know about it.
struct Track<'a> {
    flown: &'a FlownSortie,
    sortie: Option<&'a Sortie>,
    relay: bool,
    colour: &'a str,
}

impl Track<'_> {
    /// The sortie's length as its mission flies it (what report.md and `validate` print, to
    /// the metre), or the drawn path's while the mission has not been checked.
    fn km(&self) -> String {
        self.sortie.and_then(|s| s.flown.as_ref()).map_or_else(
            || format!("{:.1}", self.flown.dubins_length.0),
            |f| format!("{:.3}", f.length_km.0),
        )
    }

    fn what(&self) -> String {
        match self.sortie.and_then(|s| s.sensor.clone()) {
            Some(sensor) => sensor,
            None if self.relay => "relay".into(),
            None => "no sensor".into(),
        }
    }
}

/// Airframe id → colour; reconnaissance airframes take the first, most distinct colours.
fn colours(plan: &Plan, flown: &[FlownSortie]) -> BTreeMap<String, String> {
    let relay = |f: &FlownSortie| is_relay(plan, f);
    let mut order: Vec<&str> = Vec::new();
    for f in flown
        .iter()
        .filter(|f| !relay(f))
        .chain(flown.iter().filter(|f| relay(f)))
    {
        if !order.contains(&f.airframe_id.as_str()) {
            order.push(&f.airframe_id);
        }
    }
    order
        .iter()
        .zip(colour::palette(order.len()))
        .map(|(a, c)| (a.to_string(), c))
        .collect()
}

fn is_relay(plan: &Plan, f: &FlownSortie) -> bool {
    match plan.sorties.iter().find(|s| s.id == f.sortie_id) {
        Some(s) => s.role == Role::Relay,
        None => plan
            .scenario
            .airframe(&f.airframe_type)
            .is_some_and(|a| a.role == Role::Relay),
    }
}

/// The SVG document of a plan and its flown sorties.
pub fn write(plan: &Plan, flown: &[FlownSortie]) -> String {
    let sc = &plan.scenario;
    let colour_of = colours(plan, flown);
    let tracks: Vec<Track> = flown
        .iter()
        .map(|f| Track {
            flown: f,
            sortie: plan.sorties.iter().find(|x| x.id == f.sortie_id),
            relay: is_relay(plan, f),
            colour: colour_of
                .get(&f.airframe_id)
                .map(String::as_str)
                .unwrap_or("#000"),
        })
        .collect();

    // The main map's window: everything drawn, padded by 3 %.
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
    let (min, max) = bounds(&pts).unwrap_or((Point2::new(0.0, 0.0), Point2::new(1.0, 1.0)));
    let span = (max.x - min.x).max(max.y - min.y).max(1e-3);
    let (pad_min, pad_max) = (
        Point2::new(min.x - span * 0.03, min.y - span * 0.03),
        Point2::new(max.x + span * 0.03, max.y + span * 0.03),
    );
    let scale = MAP_PX / (pad_max.x - pad_min.x).max(pad_max.y - pad_min.y);
    let map = View {
        ox: MARGIN,
        oy: MARGIN,
        w: (pad_max.x - pad_min.x) * scale,
        h: (pad_max.y - pad_min.y) * scale,
        min: pad_min,
        scale,
    };

    let mut body = String::new();
    let mut left_off: Vec<String> = Vec::new();
    let _ = writeln!(
        body,
        r##"<g class="map" clip-path="url(#clip-map)">
<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#ccc"/>"##,
        map.ox, map.oy, map.w, map.h
    );
    let mut placer = Placer::new(map.rect());
    // The scale bar's corner is not for labels.
    placer.block(Rect::new(
        map.ox,
        map.oy + map.h - 40.0,
        map.ox + map.px(scale_bar_km(map.w / scale)) + 30.0,
        map.oy + map.h,
    ));
    graticule::draw(&mut body, &sc.frame(), &map, &mut placer);
    draw_layers(&mut body, plan, &tracks, &map, None);
    place_labels(&mut body, plan, &tracks, &map, &mut placer, &mut left_off);
    body.push_str("</g>\n");
    scale_bar(&mut body, &map);

    // Legend, to the right of the map.
    let lx = map.ox + map.w + MARGIN + 8.0;
    let rows = legend_rows(sc.name.as_str(), &tracks, &left_off, plan.start_utc);
    let (legend, legend_w, legend_h) = legend(&rows, lx, MARGIN, map.h);
    let width = lx - 8.0 + legend_w + MARGIN;
    let top_h = MARGIN + map.h.max(legend_h) + MARGIN;

    // Zoomed panels of the small target groups, below the map and legend.
    let panels = panel_groups(plan, &map);
    let mut panel_body = String::new();
    let mut clips = format!(
        r#"<clipPath id="clip-map"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}"/></clipPath>"#,
        map.ox, map.oy, map.w, map.h
    );
    let mut height = top_h;
    if !panels.is_empty() {
        let cols = (((width - MARGIN) / (PANEL_PX + PANEL_GAP)).floor() as usize).max(1);
        let lines = panels
            .iter()
            .map(|p| panel_lines(plan, &tracks, p).len())
            .max()
            .unwrap_or(0)
            .min(PANEL_LINES);
        let row_h = 18.0 + PANEL_PX + 6.0 + lines as f64 * PANEL_LINE + PANEL_GAP;
        let _ = writeln!(
            panel_body,
            r#"<text x="{MARGIN:.1}" y="{:.1}" font-weight="bold" font-size="13">Target subgroups, zoomed (each panel to its own scale)</text>"#,
            top_h + 4.0
        );
        let y0 = top_h + 14.0;
        for (i, p) in panels.iter().enumerate() {
            let (c, r) = (i % cols, i / cols);
            let (x, y) = (
                MARGIN + c as f64 * (PANEL_PX + PANEL_GAP),
                y0 + r as f64 * row_h,
            );
            draw_panel(&mut panel_body, &mut clips, plan, &tracks, p, x, y, i);
        }
        height = y0 + panels.len().div_ceil(cols) as f64 * row_h + MARGIN;
    }

    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif" font-size="12">
<title>{}</title>
<rect width="100%" height="100%" fill="white"/>
<defs>{clips}</defs>"#,
        esc(&sc.name),
    );
    s.push_str(&body);
    s.push_str(&legend);
    s.push_str(&panel_body);
    s.push_str("</svg>\n");
    s
}

fn bounds(pts: &[Point2]) -> Option<(Point2, Point2)> {
    let mut it = pts.iter().filter(|p| p.x.is_finite() && p.y.is_finite());
    let first = *it.next()?;
    Some(it.fold((first, first), |(lo, hi), p| {
        (
            Point2::new(lo.x.min(p.x), lo.y.min(p.y)),
            Point2::new(hi.x.max(p.x), hi.y.max(p.y)),
        )
    }))
}

/// Radars, footprints, routes (relays first), targets and bases, as far as `v` shows them.
/// `focus`: the group of a panel, where every target is named if its neighbours leave room.
fn draw_layers(s: &mut String, plan: &Plan, tracks: &[Track], v: &View, focus: Option<&str>) {
    let zoomed = focus.is_some();
    let sc = &plan.scenario;
    let reach = 1.0 + sensor_reach(plan);
    for g in &sc.groups {
        if !v.shows(g.radar.position, g.radar.radius.0) {
            continue;
        }
        let (cx, cy) = v.xy(g.radar.position);
        // A panel is about its own group: its neighbours' radars stay, faint, because the
        // routes' exposure there is real, but they must not bury its own circle.
        let own = focus.is_none_or(|f| f == g.name);
        let (fill, stroke) = if own { (0.06, 1.0) } else { (0.025, 0.45) };
        let _ = writeln!(
            s,
            r##"<circle class="radar" cx="{cx:.1}" cy="{cy:.1}" r="{:.1}" fill="#d62728" fill-opacity="{fill}" stroke="#d62728" stroke-opacity="{stroke}" stroke-width="1" stroke-dasharray="6 4"><title>radar {} ({} km)</title></circle>"##,
            v.px(g.radar.radius.0),
            esc(&g.name),
            g.radar.radius.0
        );
        let _ = writeln!(
            s,
            r##"<path d="M{:.1} {:.1}l4 -7l4 7z" fill="#d62728"/>"##,
            cx - 4.0,
            cy + 3.0
        );
    }

    for t in tracks.iter().filter(|t| !t.relay) {
        footprints(s, plan, t, v, reach);
    }

    // Relays first, so that every reconnaissance route is drawn over them.
    for t in tracks.iter().filter(|t| t.relay) {
        route(s, t, v, zoomed);
    }
    for t in tracks.iter().filter(|t| !t.relay) {
        route(s, t, v, zoomed);
    }

    // On the main map a target is named only where its nearest neighbour is 40 px away or
    // more (its group's label says where the others are); in a panel every name that finds a
    // clear spot beside its cross is drawn. Either way the cross keeps a tooltip.
    let all: Vec<Point2> = sc
        .groups
        .iter()
        .flat_map(|g| g.targets.iter().map(|t| t.position))
        .collect();
    let roomy = |p: Point2| {
        all.iter()
            .filter(|&&q| q != p)
            .all(|&q| v.px(q.distance(p).0) >= 40.0)
    };
    let mut names = Placer::new(v.rect());
    for &p in all.iter().filter(|&&p| v.shows(p, 0.0)) {
        let (x, y) = v.xy(p);
        names.block(Rect::around(x, y, 3.5));
    }
    for t in sc.groups.iter().flat_map(|g| g.targets.iter()) {
        if !v.shows(t.position, 0.0) {
            continue;
        }
        let (x, y) = v.xy(t.position);
        let _ = writeln!(
            s,
            r#"<path class="target" d="M{:.1} {:.1}l6 6m0 -6l-6 6" stroke="black" stroke-width="1.4"><title>{}</title></path>"#,
            x - 3.0,
            y - 3.0,
            esc(&t.name),
        );
        let n = t.name.as_str();
        let sp = if zoomed {
            names.place([
                spot(x + 6.0, y + 11.0, n, 9.0, false, Anchor::Start),
                spot(x + 6.0, y - 4.0, n, 9.0, false, Anchor::Start),
                spot(x - 6.0, y + 11.0, n, 9.0, false, Anchor::End),
                spot(x - 6.0, y - 4.0, n, 9.0, false, Anchor::End),
            ])
        } else if roomy(t.position) {
            Some(spot(x + 5.0, y + 11.0, n, 9.0, false, Anchor::Start))
        } else {
            None
        };
        if let Some(sp) = sp {
            let _ = writeln!(
                s,
                r##"<text class="target-name" x="{:.1}" y="{:.1}" font-size="9" fill="#333" text-anchor="{}">{}</text>"##,
                sp.x,
                sp.y,
                sp.anchor.svg(),
                esc(n)
            );
        }
    }
    for b in &sc.bases {
        if !v.shows(b.position, 0.0) {
            continue;
        }
        let (x, y) = v.xy(b.position);
        let _ = writeln!(
            s,
            r##"<rect class="base" x="{:.1}" y="{:.1}" width="10" height="10" fill="#333"><title>base {}</title></rect>"##,
            x - 5.0,
            y - 5.0,
            esc(&b.name)
        );
    }
}

/// How far beyond a target or a leg a footprint reaches, km.
fn sensor_reach(plan: &Plan) -> f64 {
    plan.scenario
        .sensors
        .iter()
        .map(|s| match &s.kind {
            SensorKind::Optical { range } => range.0,
            SensorKind::SideLooking { swath, .. } => swath.0,
        })
        .fold(0.0, f64::max)
}

fn footprints(s: &mut String, plan: &Plan, t: &Track, v: &View, reach: f64) {
    let sc = &plan.scenario;
    let Some(sortie) = t.sortie else { return };
    let colour = t.colour;
    for obs in &sortie.observations {
        if !v.shows(obs.at_km, reach) {
            continue;
        }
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
                if let Some(tg) = target {
                    let (cx, cy) = v.xy(tg.position);
                    let _ = writeln!(
                        s,
                        r#"<circle cx="{cx:.1}" cy="{cy:.1}" r="{:.1}" fill="none" stroke="{colour}" stroke-width="0.8" stroke-dasharray="2 3"/>"#,
                        v.px(range.0)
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

/// One sortie's route. On the main map it is a `<polyline>` (its take-off climb-out a dashed
/// `<line>` of its own); in a panel it is a `<path>` of the runs that cross the panel, since a
/// route may leave the panel and come back.
fn route(s: &mut String, t: &Track, v: &View, zoomed: bool) {
    let f = t.flown;
    let colour = t.colour;
    let (class, width, dash, opacity) = if t.relay {
        ("relay", 1.2, r#" stroke-dasharray="7 4""#, 0.75)
    } else {
        ("recon", 2.0, "", 1.0)
    };
    let title = format!(
        "{} ({}, {}): {} km flown",
        esc(&f.sortie_id),
        esc(&f.airframe_type),
        esc(&f.airframe_id),
        t.km()
    );
    let attrs = format!(
        r#"fill="none" stroke="{colour}" stroke-width="{width}"{dash} stroke-opacity="{opacity}" stroke-linejoin="round" data-airframe="{}" data-sortie="{}""#,
        esc(&f.airframe_id),
        esc(&f.sortie_id)
    );
    if zoomed {
        let runs = runs_in(&f.points.iter().map(|p| p.local).collect::<Vec<_>>(), v);
        if runs.is_empty() {
            return;
        }
        let d: String = runs
            .iter()
            .map(|run| {
                let pts: Vec<String> = run
                    .iter()
                    .map(|&p| {
                        let (x, y) = v.xy(p);
                        format!("{x:.1},{y:.1}")
                    })
                    .collect();
                format!("M{}", pts.join(" L"))
            })
            .collect::<Vec<_>>()
            .join(" ");
        let _ = writeln!(
            s,
            r#"<path class="route {class}" d="{d}" {attrs}><title>{title}</title></path>"#
        );
    } else {
        // A relay is dashed all along, so its climb-out needs no dashes of its own.
        let climb = f.points.iter().position(|p| p.kind == PointKind::ClimbOut);
        let from = match climb {
            Some(c) if !t.relay => {
                let (x0, y0) = v.xy(f.points[0].local);
                let (x1, y1) = v.xy(f.points[c].local);
                let _ = writeln!(
                    s,
                    r#"<line class="climb-out {class}" x1="{x0:.1}" y1="{y0:.1}" x2="{x1:.1}" y2="{y1:.1}" stroke="{colour}" stroke-width="1.8" stroke-dasharray="5 4"><title>{}: take-off climb-out</title></line>"#,
                    esc(&f.sortie_id)
                );
                c
            }
            _ => 0,
        };
        let d: Vec<String> = f.points[from..]
            .iter()
            .map(|p| {
                let (x, y) = v.xy(p.local);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline class="route {class}" points="{}" {attrs}><title>{title}</title></polyline>"#,
            d.join(" ")
        );
    }
    for p in &f.points {
        if let PointKind::Observation(_) = p.kind {
            if !v.shows(p.local, 0.0) {
                continue;
            }
            let (x, y) = v.xy(p.local);
            let _ = writeln!(
                s,
                r#"<circle class="trigger" cx="{x:.1}" cy="{y:.1}" r="3.2" fill="white" stroke="{colour}" stroke-width="1.6"/>"#
            );
        }
    }
}

/// The runs of a polyline whose segments touch the window of `v` (whole segments: the clip
/// path trims them).
fn runs_in(pts: &[Point2], v: &View) -> Vec<Vec<Point2>> {
    let (lo, hi) = (v.min, v.max());
    let touches = |a: Point2, b: Point2| seg_meets_box(a, b, lo, hi);
    let mut runs: Vec<Vec<Point2>> = Vec::new();
    let mut open = false;
    for w in pts.windows(2) {
        if touches(w[0], w[1]) {
            match runs.last_mut() {
                Some(run) if open => run.push(w[1]),
                _ => runs.push(vec![w[0], w[1]]),
            }
            open = true;
        } else {
            open = false;
        }
    }
    runs
}

/// Liang–Barsky: whether segment a–b meets the box [lo, hi].
fn seg_meets_box(a: Point2, b: Point2, lo: Point2, hi: Point2) -> bool {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.x - lo.x),
        (dx, hi.x - a.x),
        (-dy, a.y - lo.y),
        (dy, hi.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// A label drawn on a white box, so that it reads over routes and circles.
fn draw_label(
    s: &mut String,
    class: &str,
    sp: &Spot,
    text: &str,
    size: f64,
    fill: &str,
    bold: bool,
) {
    let r = sp.rect;
    let _ = writeln!(
        s,
        r##"<g class="label {class}"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="white" fill-opacity="0.8" rx="2"/><text x="{:.1}" y="{:.1}" font-size="{size}" fill="{fill}" text-anchor="{}"{}>{}</text></g>"##,
        r.x0,
        r.y0,
        r.x1 - r.x0,
        r.y1 - r.y0,
        sp.x,
        sp.y,
        sp.anchor.svg(),
        if bold { r#" font-weight="bold""# } else { "" },
        esc(text)
    );
}

/// Bases, then target groups, then sorties (reconnaissance first): the earlier a label's
/// kind, the more a planner needs it, so it has the first pick of room.
fn place_labels(
    s: &mut String,
    plan: &Plan,
    tracks: &[Track],
    v: &View,
    placer: &mut Placer,
    left_off: &mut Vec<String>,
) {
    let sc = &plan.scenario;
    for b in &sc.bases {
        let (x, y) = v.xy(b.position);
        placer.block(Rect::around(x, y, 6.0));
    }
    for b in &sc.bases {
        let (x, y) = v.xy(b.position);
        let (size, n) = (13.0, b.name.as_str());
        let candidates = [
            spot(x + 9.0, y + 5.0, n, size, true, Anchor::Start),
            spot(x - 9.0, y + 5.0, n, size, true, Anchor::End),
            spot(x, y - 9.0, n, size, true, Anchor::Middle),
            spot(x, y + 19.0, n, size, true, Anchor::Middle),
        ];
        match placer.place(candidates) {
            Some(sp) => draw_label(s, "base", &sp, n, size, "#111", true),
            None => left_off.push(format!("base {n}")),
        }
    }
    for g in &sc.groups {
        let Some((lo, hi)) = bounds(&g.targets.iter().map(|t| t.position).collect::<Vec<_>>())
        else {
            continue;
        };
        let c = lo.lerp(hi, 0.5);
        let (cx, cy) = v.xy(c);
        let (_, top) = v.xy(hi);
        let (_, bottom) = v.xy(lo);
        let (size, n) = (11.0, g.name.as_str());
        // At the centre, or just above or below the targets when that is taken.
        let candidates = [
            spot(cx, cy + 4.0, n, size, true, Anchor::Middle),
            spot(cx, top - 6.0, n, size, true, Anchor::Middle),
            spot(cx, bottom + 15.0, n, size, true, Anchor::Middle),
        ];
        match placer.place(candidates) {
            Some(sp) => draw_label(s, "group", &sp, n, size, "#a01c1c", true),
            None => left_off.push(format!("group {n}")),
        }
    }
    for t in tracks
        .iter()
        .filter(|t| !t.relay)
        .chain(tracks.iter().filter(|t| t.relay))
    {
        let f = t.flown;
        let pts: Vec<(f64, f64)> = f.points.iter().map(|p| v.xy(p.local)).collect();
        let mut along = vec![0.0];
        for w in pts.windows(2) {
            let last = along.last().copied().unwrap_or(0.0);
            along.push(last + (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1));
        }
        let total = along.last().copied().unwrap_or(0.0);
        let at = |frac: f64| {
            let d = total * frac;
            let i = along
                .iter()
                .position(|&a| a >= d)
                .unwrap_or(0)
                .max(1)
                .min(pts.len() - 1);
            let seg = (along[i] - along[i - 1]).max(1e-9);
            let t = ((d - along[i - 1]) / seg).clamp(0.0, 1.0);
            (
                pts[i - 1].0 + t * (pts[i].0 - pts[i - 1].0),
                pts[i - 1].1 + t * (pts[i].1 - pts[i - 1].1),
            )
        };
        let n = f.sortie_id.as_str();
        let size = 10.0;
        let candidates: Vec<Spot> = if pts.len() < 2 {
            Vec::new()
        } else {
            // Near the start first (where a planner looks for it), then further along.
            [0.12, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
                .into_iter()
                .flat_map(|frac| {
                    let (x, y) = at(frac);
                    [
                        spot(x + 5.0, y - 4.0, n, size, true, Anchor::Start),
                        spot(x - 5.0, y + 12.0, n, size, true, Anchor::End),
                    ]
                })
                .collect()
        };
        match placer.place(candidates) {
            Some(sp) => draw_label(s, "sortie", &sp, n, size, t.colour, true),
            None => left_off.push(format!("sortie {n}")),
        }
    }
}

fn scale_bar(s: &mut String, v: &View) {
    let bar = scale_bar_km(v.w / v.scale);
    let (bx, by) = (v.ox + 10.0, v.oy + v.h - 12.0);
    let label = if bar >= 1.0 {
        format!("{bar} km")
    } else {
        format!("{} m", bar * 1000.0)
    };
    let _ = writeln!(
        s,
        r#"<g class="scale-bar"><rect x="{bx:.1}" y="{:.1}" width="{:.1}" height="5" fill="black"/><rect x="{bx:.1}" y="{:.1}" width="{:.1}" height="5" fill="white" stroke="black" stroke-width="0.8"/><text x="{bx:.1}" y="{:.1}">{label}</text><text x="{bx:.1}" y="{:.1}" font-size="10">north up</text></g>"#,
        by - 5.0,
        v.px(bar),
        by - 5.0,
        v.px(bar) / 2.0,
        by - 9.0,
        by + 10.0
    );
}

enum Row {
    Title(String),
    Symbol(&'static str, &'static str),
    Sortie {
        colour: String,
        relay: bool,
        text: String,
    },
    Note(String),
}

impl Row {
    fn text_len(&self) -> usize {
        match self {
            Row::Title(t) | Row::Note(t) | Row::Sortie { text: t, .. } => t.chars().count(),
            Row::Symbol(_, t) => t.chars().count(),
        }
    }
}

fn legend_rows(
    name: &str,
    tracks: &[Track],
    left_off: &[String],
    start: Option<time::OffsetDateTime>,
) -> Vec<Row> {
    let mut rows = vec![Row::Title(name.to_string())];
    if let Some(start) = start {
        rows.push(Row::Note(format!(
            "hour 0: {}",
            crate::formats::clock::instant(start)
        )));
    }
    for (shape, label) in [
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
        (
            r##"<line x1="{x}" y1="{cy}" x2="{x2}" y2="{cy}" stroke="#333" stroke-width="1.2" stroke-dasharray="7 4"/>"##,
            "relay route (under the others)",
        ),
        (
            r##"<line x1="{x}" y1="{cy}" x2="{x2}" y2="{cy}" stroke="#9aa4ad" stroke-width="0.8"/>"##,
            "parallel / meridian (degrees)",
        ),
    ] {
        rows.push(Row::Symbol(shape, label));
    }
    for t in tracks {
        rows.push(Row::Sortie {
            colour: t.colour.to_string(),
            relay: t.relay,
            text: format!(
                "{} · {} · {} · {} km{}",
                t.flown.sortie_id,
                t.flown.airframe_id,
                t.what(),
                t.km(),
                match (start, t.sortie) {
                    (Some(start), Some(s)) => format!(
                        " · {:.2}–{:.2} h, {}–{} UTC",
                        s.takeoff_h.0,
                        s.landing_h.0,
                        crate::formats::clock::time_of_day(start, s.takeoff_h),
                        crate::formats::clock::time_of_day(start, s.landing_h)
                    ),
                    _ => String::new(),
                }
            ),
        });
    }
    if !left_off.is_empty() {
        rows.push(Row::Note("Not labelled on the map (no room):".into()));
        // A few names a row, so the note is no wider than a sortie's line.
        let mut line = String::new();
        for n in left_off {
            if !line.is_empty() && line.chars().count() + n.chars().count() > 34 {
                rows.push(Row::Note(std::mem::take(&mut line)));
            }
            if !line.is_empty() {
                line.push_str(", ");
            }
            line.push_str(n);
        }
        rows.push(Row::Note(line));
    }
    rows
}

/// The legend's SVG with its width and height: as tall as its rows, in as many columns as it
/// takes to stay within `max_h`.
fn legend(rows: &[Row], lx: f64, top: f64, max_h: f64) -> (String, f64, f64) {
    let per_col = (((max_h - 16.0) / ROW).floor() as usize).max(8);
    let cols = rows.len().div_ceil(per_col).max(1);
    let per_col = rows.len().div_ceil(cols).max(1);
    let longest = rows.iter().map(Row::text_len).max().unwrap_or(20);
    let col_w = labels::text_width(&"x".repeat(longest), LEGEND_FONT, false) * 0.95 + 34.0;
    let w = cols as f64 * col_w + 8.0;
    let h = per_col as f64 * ROW + 12.0;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r##"<g class="legend"><rect class="legend-box" x="{:.1}" y="{:.1}" width="{w:.1}" height="{h:.1}" fill="#fafafa" stroke="#999"/>"##,
        lx - 8.0,
        top,
    );
    for (i, row) in rows.iter().enumerate() {
        let (c, r) = (i / per_col, i % per_col);
        let x = lx + c as f64 * col_w;
        let y = top + 6.0 + (r as f64 + 1.0) * ROW - 4.0;
        match row {
            Row::Title(t) => {
                let _ = writeln!(
                    s,
                    r#"<text class="legend-row" data-col="{c}" x="{x:.1}" y="{y:.1}" font-weight="bold">{}</text>"#,
                    esc(t)
                );
            }
            Row::Symbol(shape, label) => {
                let shape = shape
                    .replace("{x}", &format!("{x:.1}"))
                    .replace("{y}", &format!("{:.1}", y - 9.0))
                    .replace("{cx}", &format!("{:.1}", x + 5.0))
                    .replace("{cy}", &format!("{:.1}", y - 4.0))
                    .replace("{x2}", &format!("{:.1}", x + 16.0));
                let _ = writeln!(
                    s,
                    r#"{shape}<text class="legend-row" data-col="{c}" x="{:.1}" y="{y:.1}">{label}</text>"#,
                    x + 22.0
                );
            }
            Row::Sortie {
                colour,
                relay,
                text,
            } => {
                let style = if *relay {
                    r#"stroke-width="2.5" stroke-dasharray="6 3""#
                } else {
                    r#"stroke-width="3""#
                };
                let _ = writeln!(
                    s,
                    r#"<line class="swatch" x1="{x:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" {style}/><text class="legend-row" data-col="{c}" x="{:.1}" y="{y:.1}">{}</text>"#,
                    y - 4.0,
                    x + 16.0,
                    y - 4.0,
                    x + 22.0,
                    esc(text)
                );
            }
            Row::Note(t) => {
                let _ = writeln!(
                    s,
                    r##"<text class="legend-row legend-note" data-col="{c}" x="{x:.1}" y="{y:.1}" font-size="11" fill="#444">{}</text>"##,
                    esc(t)
                );
            }
        }
    }
    s.push_str("</g>\n");
    (s, w, h)
}

/// A target group to draw zoomed, and the square window of the plane it is drawn in.
struct PanelGroup {
    group: usize,
    centre: Point2,
    half: f64,
}

/// The theatre is large when some target group spans less than [`PANEL_BELOW`] of its width;
/// then every group that its panel shows at least twice as large as the map does gets one, so
/// that the panels are the whole set of groups a planner looks up, not a few of them.
fn panel_groups(plan: &Plan, map: &View) -> Vec<PanelGroup> {
    let theatre = map.w / map.scale;
    let reach = sensor_reach(plan);
    let all: Vec<(usize, f64, Point2)> = plan
        .scenario
        .groups
        .iter()
        .enumerate()
        .filter_map(|(i, g)| {
            let (lo, hi) = bounds(&g.targets.iter().map(|t| t.position).collect::<Vec<_>>())?;
            Some((i, (hi.x - lo.x).max(hi.y - lo.y), lo.lerp(hi, 0.5)))
        })
        .collect();
    if !all
        .iter()
        .any(|(_, spread, _)| *spread < PANEL_BELOW * theatre)
    {
        return Vec::new();
    }
    all.into_iter()
        .map(|(group, spread, centre)| PanelGroup {
            group,
            centre,
            half: (spread / 2.0 + reach + 1.0).max(1.0),
        })
        .filter(|p| PANEL_PX / (2.0 * p.half) >= 2.0 * map.scale)
        .collect()
}

/// The text lines under a panel: the clusters holding the group, then the reconnaissance
/// sorties that observe its targets.
fn panel_lines(plan: &Plan, tracks: &[Track], p: &PanelGroup) -> Vec<(String, String)> {
    let g = &plan.scenario.groups[p.group];
    let ll = plan.scenario.frame().to_latlon(p.centre);
    let mut lines = vec![(
        "#444".to_string(),
        format!(
            "{} {}",
            graticule::label(true, ll.lat_deg, 0.01),
            graticule::label(false, ll.lon_deg, 0.01)
        ),
    )];
    let clusters: Vec<&str> = plan
        .clusters
        .iter()
        .filter(|c| c.subgroups.contains(&g.name))
        .map(|c| c.name.as_str())
        .collect();
    if let Some(l) = lines.first_mut()
        && !clusters.is_empty()
    {
        l.1.push_str(&format!(" · target group {}", clusters.join(", ")));
    }
    for t in tracks.iter().filter(|t| !t.relay) {
        let observes = t.sortie.is_some_and(|s| {
            s.observations
                .iter()
                .any(|o| g.targets.iter().any(|tg| tg.name == o.target))
        });
        if observes {
            lines.push((
                t.colour.to_string(),
                format!("{} ({})", t.flown.sortie_id, t.what()),
            ));
        }
    }
    lines
}

#[allow(clippy::too_many_arguments)]
fn draw_panel(
    s: &mut String,
    clips: &mut String,
    plan: &Plan,
    tracks: &[Track],
    p: &PanelGroup,
    x: f64,
    y: f64,
    i: usize,
) {
    let g = &plan.scenario.groups[p.group];
    let half = p.half.max(1e-3);
    let v = View {
        ox: x,
        oy: y + 18.0,
        w: PANEL_PX,
        h: PANEL_PX,
        min: Point2::new(p.centre.x - half, p.centre.y - half),
        scale: PANEL_PX / (2.0 * half),
    };
    let id = format!("clip-panel-{i}");
    let _ = write!(
        clips,
        r#"<clipPath id="{id}"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}"/></clipPath>"#,
        v.ox, v.oy, v.w, v.h
    );
    let _ = writeln!(
        s,
        r##"<g class="panel" data-group="{}"><text x="{x:.1}" y="{:.1}" font-weight="bold" fill="#a01c1c">{} · {} target{}</text>"##,
        esc(&g.name),
        y + 13.0,
        esc(&g.name),
        g.targets.len(),
        if g.targets.len() == 1 { "" } else { "s" }
    );
    let _ = writeln!(
        s,
        r#"<g clip-path="url(#{id})"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="white"/>"#,
        v.ox, v.oy, v.w, v.h
    );
    draw_layers(s, plan, tracks, &v, Some(&g.name));
    s.push_str("</g>\n");
    let _ = writeln!(
        s,
        r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#999"/>"##,
        v.ox, v.oy, v.w, v.h
    );
    scale_bar(s, &v);
    for (k, (colour, text)) in panel_lines(plan, tracks, p)
        .iter()
        .take(PANEL_LINES)
        .enumerate()
    {
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{:.1}" font-size="10" fill="{colour}">{}</text>"#,
            v.oy + v.h + 4.0 + (k as f64 + 1.0) * PANEL_LINE,
            esc(text)
        );
    }
    s.push_str("</g>\n");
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
