//! `plan.geojson`: bases, targets, radar circles, observation points and every flown path (as
//! flown, arcs included) for GIS tools and web maps.
//!
//! GeoJSON (RFC 7946) wants `[longitude, latitude]`, the opposite of MAVLink's order; that
//! swap happens here and nowhere else. Radar circles are drawn as 72-gons in the scenario's
//! local plane and mapped to WGS84 point by point, so they are the circles the planner used.
//! Every feature has a `kind` property (base, target, radar, path, observation) to style by.

use crate::flight::{FlownSortie, PointKind};
use crate::plan::Plan;
use crate::units::{LatLon, Point2};
use serde_json::{Value, json};

fn pos(ll: LatLon) -> Value {
    json!([ll.lon_deg, ll.lat_deg])
}

fn point(ll: LatLon, props: Value) -> Value {
    json!({"type": "Feature", "geometry": {"type": "Point", "coordinates": pos(ll)}, "properties": props})
}

/// The GeoJSON FeatureCollection of a plan and its flown sorties.
pub fn to_json(plan: &Plan, flown: &[FlownSortie]) -> Value {
    let sc = &plan.scenario;
    let frame = sc.frame();
    let mut features = Vec::new();
    for b in &sc.bases {
        features.push(point(
            frame.to_latlon(b.position),
            json!({"kind": "base", "name": b.name, "fleet": b.fleet}),
        ));
    }
    for g in &sc.groups {
        let ring: Vec<Value> = (0..=72)
            .map(|i| {
                let a = std::f64::consts::TAU * (i % 72) as f64 / 72.0;
                let p = Point2::new(
                    g.radar.position.x + g.radar.radius.0 * a.cos(),
                    g.radar.position.y + g.radar.radius.0 * a.sin(),
                );
                pos(frame.to_latlon(p))
            })
            .collect();
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [ring]},
            "properties": {"kind": "radar", "group": g.name, "radius_km": g.radar.radius.0},
        }));
        for t in &g.targets {
            features.push(point(
                frame.to_latlon(t.position),
                json!({"kind": "target", "name": t.name, "group": g.name}),
            ));
        }
    }
    for f in flown {
        let sortie = plan.sorties.iter().find(|s| s.id == f.sortie_id);
        let coords: Vec<Value> = f.points.iter().map(|p| pos(p.latlon)).collect();
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": coords},
            "properties": {
                "kind": "path",
                "sortie": f.sortie_id,
                "airframe_type": f.airframe_type,
                "airframe_id": f.airframe_id,
                "sensor": sortie.and_then(|s| s.sensor.clone()),
                "flown_km": f.dubins_length.0,
                "straight_km": f.straight_length.0,
            },
        }));
        for p in &f.points {
            if let PointKind::Observation(obs) = &p.kind {
                let targets: Vec<&str> = obs
                    .iter()
                    .filter_map(|&o| sortie.and_then(|s| s.observations.get(o)))
                    .map(|o| o.target.as_str())
                    .collect();
                features.push(point(
                    p.latlon,
                    json!({"kind": "observation", "sortie": f.sortie_id, "targets": targets}),
                ));
            }
        }
    }
    json!({"type": "FeatureCollection", "features": features})
}

pub fn write(plan: &Plan, flown: &[FlownSortie]) -> String {
    let mut s = serde_json::to_string_pretty(&to_json(plan, flown)).unwrap_or_default();
    s.push('\n');
    s
}
