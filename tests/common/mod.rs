//! Test helpers: the paper's scenario, and checks recomputed from a plan's polylines,
//! independent of the planner's own code.
#![allow(dead_code)]

use sortie::plan::Plan;
use sortie::scenario::Scenario;
use sortie::units::Point2;
use std::collections::BTreeMap;

/// The paper's scenario (missions/paper.toml): Table 1 bases and fleets, ten radar groups at
/// 70 km, 68 targets.
pub fn paper() -> Scenario {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml");
    sortie::scenario::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

pub fn seg_dist(a: Point2, b: Point2, p: Point2) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let l2 = dx * dx + dy * dy;
    let t = if l2 == 0.0 {
        0.0
    } else {
        (((p.x - a.x) * dx + (p.y - a.y) * dy) / l2).clamp(0.0, 1.0)
    };
    ((a.x + t * dx - p.x).powi(2) + (a.y + t * dy - p.y).powi(2)).sqrt()
}

pub fn length(path: &[Point2]) -> f64 {
    path.windows(2)
        .map(|w| ((w[1].x - w[0].x).powi(2) + (w[1].y - w[0].y).powi(2)).sqrt())
        .sum()
}

/// Length inside any radar disc by sampling each segment at ≤ `step` km (midpoint rule).
pub fn sampled_inside(path: &[Point2], radars: &[(Point2, f64)], step: f64) -> f64 {
    let mut inside = 0.0;
    for w in path.windows(2) {
        let l = length(w);
        let n = (l / step).ceil().max(1.0) as usize;
        for i in 0..n {
            let t = (i as f64 + 0.5) / n as f64;
            let p = Point2::new(
                w[0].x + t * (w[1].x - w[0].x),
                w[0].y + t * (w[1].y - w[0].y),
            );
            if radars
                .iter()
                .any(|(c, r)| ((p.x - c.x).powi(2) + (p.y - c.y).powi(2)).sqrt() <= *r)
            {
                inside += l / n as f64;
            }
        }
    }
    inside
}

/// Is `target` on the right of some segment of `path`, abeam within `swath`?
pub fn imaged_on_right(path: &[Point2], target: Point2, swath: f64) -> bool {
    path.windows(2).any(|w| {
        let (dx, dy) = (w[1].x - w[0].x, w[1].y - w[0].y);
        let l = (dx * dx + dy * dy).sqrt();
        if l == 0.0 {
            return false;
        }
        let (vx, vy) = (target.x - w[0].x, target.y - w[0].y);
        let t = (vx * dx + vy * dy) / (l * l);
        let right = (dy * vx - dx * vy) / l; // positive when the target is on the right
        t > 0.0 && t < 1.0 && right > 0.0 && right <= swath
    })
}

/// Every check the issue lists, recomputed from `path_km`. Returns a list of violations.
pub fn violations(plan: &Plan, check_capacity: bool) -> Vec<String> {
    let sc = &plan.scenario;
    let mut bad = Vec::new();
    let radars: Vec<(Point2, f64)> = sc
        .groups
        .iter()
        .map(|g| (g.radar.position, g.radar.radius.0))
        .collect();
    for g in &sc.groups {
        for t in &g.targets {
            let s2 = plan.sorties.iter().any(|s| {
                s.sensor.as_deref() == Some("S-2")
                    && s.path_km
                        .windows(2)
                        .any(|w| seg_dist(w[0], w[1], t.position) <= 7.5)
            });
            if !s2 {
                bad.push(format!("{} not within 7.5 km of any S-2 sortie", t.name));
            }
            let s1 = plan.sorties.iter().any(|s| {
                s.sensor.as_deref() == Some("S-1") && imaged_on_right(&s.path_km, t.position, 2.0)
            });
            if !s1 {
                bad.push(format!(
                    "{} not on the right within 2 km of any S-1 sortie",
                    t.name
                ));
            }
        }
    }
    for s in &plan.sorties {
        let a = sc.airframe(&s.airframe_type).expect("airframe type");
        let base = sc.base(&s.base).expect("base").position;
        if s.path_km.first() != Some(&base) || s.path_km.last() != Some(&base) {
            bad.push(format!("{} does not start and end at {}", s.id, s.base));
        }
        if s.path_km.windows(2).any(|w| length(w) < 1e-9) {
            bad.push(format!("{} has a zero-length segment", s.id));
        }
        let l = length(&s.path_km);
        if (l - s.length_km.0).abs() > 1e-6 {
            bad.push(format!("{} length {} vs polyline {l}", s.id, s.length_km.0));
        }
        let t = l / a.speed.0;
        if (t - s.time_h.0).abs() > 1e-9 || (s.landing_h.0 - s.takeoff_h.0 - t).abs() > 1e-9 {
            bad.push(format!("{} time {} vs {t}", s.id, s.time_h.0));
        }
        let inside = sampled_inside(&s.path_km, &radars, 0.02) / a.speed.0;
        if (inside - s.exposure_h.0).abs() > 0.001 {
            bad.push(format!(
                "{} exposure {} vs sampled {inside}",
                s.id, s.exposure_h.0
            ));
        }
        if s.time_h.0 > a.endurance.0 {
            bad.push(format!("{} flies {} h beyond endurance", s.id, s.time_h.0));
        }
        for o in &s.observations {
            if !s
                .path_km
                .windows(2)
                .any(|w| seg_dist(w[0], w[1], o.at_km) < 1e-6)
            {
                bad.push(format!(
                    "{}: observation of {} is off the path",
                    s.id, o.target
                ));
            }
        }
    }
    if check_capacity {
        for b in &sc.bases {
            for a in &sc.airframes {
                let mut ev: Vec<(f64, i32)> = Vec::new();
                for s in plan
                    .sorties
                    .iter()
                    .filter(|s| s.base == b.name && s.airframe_type == a.name)
                {
                    ev.push((s.takeoff_h.0, 1));
                    ev.push((s.landing_h.0, -1));
                }
                ev.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                let mut cur = 0;
                for (_, d) in ev {
                    cur += d;
                    if cur > b.owns(&a.name) as i32 {
                        bad.push(format!(
                            "{} has {cur} {} in the air, owns {}",
                            b.name,
                            a.name,
                            b.owns(&a.name)
                        ));
                        break;
                    }
                }
            }
        }
        // One airframe flies one sortie at a time, with the turnaround between.
        let mut by_id: BTreeMap<&str, Vec<(f64, f64)>> = BTreeMap::new();
        for s in &plan.sorties {
            by_id
                .entry(&s.airframe_id)
                .or_default()
                .push((s.takeoff_h.0, s.landing_h.0));
        }
        for (id, mut spans) in by_id {
            spans.sort_by(|x, y| x.0.total_cmp(&y.0));
            for w in spans.windows(2) {
                if w[1].0 < w[0].1 + sc.options.turnaround.0 - 1e-9 {
                    bad.push(format!(
                        "{id} takes off at {} before landing + turnaround ({})",
                        w[1].0, w[0].1
                    ));
                }
            }
        }
    }
    bad
}
