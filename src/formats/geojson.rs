//! `plan.geojson`: bases, targets, radar circles, observation points and every flown path (as
//! flown, arcs included) for GIS tools and web maps.
//!
//! GeoJSON (RFC 7946) wants `[longitude, latitude]`, the opposite of MAVLink's order; that
//! swap happens here and nowhere else. Radar circles are drawn as 72-gons in the scenario's
//! local plane and mapped to WGS84 point by point, so they are the circles the planner used.
//! Every feature has a `kind` property (base, target, radar, path, observation) to style by.
//!
//! A path or a radar circle that crosses the antimeridian is cut there, as RFC 7946 §3.1.9
//! asks: a MultiLineString or MultiPolygon whose parts meet at ±180°, instead of a line that
//! GIS tools and web maps draw the long way round the Earth.

use crate::flight::{FlownSortie, PointKind};
use crate::plan::Plan;
use crate::units::{LatLon, Point2};
use serde_json::{Value, json};

fn pos(ll: LatLon) -> Value {
    json!([ll.lon_deg, ll.lat_deg])
}

/// The parts of a line through `points` cut where a leg crosses the antimeridian (a leg
/// whose longitudes differ by more than 180° goes the short way, across ±180°), each part
/// `[lon, lat]` pairs; the crossing's latitude is interpolated along the leg.
fn cut_at_antimeridian(points: &[LatLon]) -> Vec<Vec<[f64; 2]>> {
    let mut parts = vec![Vec::new()];
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            let q = points[i - 1];
            let d = p.lon_deg - q.lon_deg;
            if d.abs() > 180.0 {
                // East across +180 when the longitude jumps down, west across -180 when up.
                let edge = if d < 0.0 { 180.0 } else { -180.0 };
                let unwrapped = p.lon_deg + 2.0 * edge;
                let t = (edge - q.lon_deg) / (unwrapped - q.lon_deg);
                let lat = q.lat_deg + t * (p.lat_deg - q.lat_deg);
                if let Some(part) = parts.last_mut() {
                    part.push([edge, lat]);
                }
                parts.push(vec![[-edge, lat]]);
            }
        }
        if let Some(part) = parts.last_mut() {
            part.push([p.lon_deg, p.lat_deg]);
        }
    }
    parts
}

fn line(points: &[LatLon]) -> Value {
    let parts = cut_at_antimeridian(points);
    match parts.as_slice() {
        [one] => json!({"type": "LineString", "coordinates": one}),
        _ => json!({"type": "MultiLineString", "coordinates": parts}),
    }
}

/// A closed ring (first point repeated last) as a Polygon, or cut at the antimeridian into
/// one polygon per side (a ring that crosses it twice; one that crosses it otherwise, around a
/// pole, is left whole).
fn polygon(ring: &[LatLon]) -> Value {
    let mut parts = cut_at_antimeridian(ring);
    if parts.len() != 3 {
        let whole: Vec<[f64; 2]> = ring.iter().map(|p| [p.lon_deg, p.lat_deg]).collect();
        return json!({"type": "Polygon", "coordinates": [whole]});
    }
    // The ring starts and ends on one side: its last and first parts are one piece there.
    let last = parts.pop().unwrap_or_default();
    let mut first = last;
    first.extend(parts[0].iter().skip(1));
    parts[0] = first;
    let polygons: Vec<Vec<Vec<[f64; 2]>>> = parts
        .into_iter()
        .map(|mut part| {
            // Closed along the ±180° meridian, from the second crossing back to the first.
            if let Some(&start) = part.first() {
                part.push(start);
            }
            vec![part]
        })
        .collect();
    json!({"type": "MultiPolygon", "coordinates": polygons})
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
        let ring: Vec<LatLon> = (0..=72)
            .map(|i| {
                let a = std::f64::consts::TAU * (i % 72) as f64 / 72.0;
                let p = Point2::new(
                    g.radar.position.x + g.radar.radius.0 * a.cos(),
                    g.radar.position.y + g.radar.radius.0 * a.sin(),
                );
                frame.to_latlon(p)
            })
            .collect();
        features.push(json!({
            "type": "Feature",
            "geometry": polygon(&ring),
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
        let track: Vec<LatLon> = f.points.iter().map(|p| p.latlon).collect();
        features.push(json!({
            "type": "Feature",
            "geometry": line(&track),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_across_the_antimeridian_is_cut_where_it_crosses() {
        // 179.5° E to 179.5° W at latitudes 10 and 12: the crossing is half-way, at 11°.
        let parts = cut_at_antimeridian(&[LatLon::new(10.0, 179.5), LatLon::new(12.0, -179.5)]);
        assert_eq!(
            parts,
            vec![
                vec![[179.5, 10.0], [180.0, 11.0]],
                vec![[-180.0, 11.0], [-179.5, 12.0]]
            ]
        );
        // And back west: the same cut the other way round.
        let back = cut_at_antimeridian(&[LatLon::new(12.0, -179.5), LatLon::new(10.0, 179.5)]);
        assert_eq!(back[0].last(), Some(&[-180.0, 11.0]));
        assert_eq!(back[1].first(), Some(&[180.0, 11.0]));
        // A line that stays on one side is one part.
        assert_eq!(
            cut_at_antimeridian(&[LatLon::new(0.0, 170.0), LatLon::new(0.0, 175.0)]).len(),
            1
        );
    }

    #[test]
    fn a_ring_across_the_antimeridian_becomes_two_closed_polygons() {
        let ring: Vec<LatLon> = [
            (0.0, 179.0),
            (0.0, -179.0),
            (2.0, -179.0),
            (2.0, 179.0),
            (0.0, 179.0),
        ]
        .iter()
        .map(|&(lat, lon)| LatLon::new(lat, lon))
        .collect();
        let g = polygon(&ring);
        assert_eq!(g["type"], "MultiPolygon");
        let polys = g["coordinates"].as_array().unwrap();
        assert_eq!(polys.len(), 2);
        for p in polys {
            let r = p[0].as_array().unwrap();
            assert_eq!(r.first(), r.last(), "a ring is closed");
            let lons: Vec<f64> = r.iter().map(|c| c[0].as_f64().unwrap()).collect();
            let east = lons.iter().all(|&l| l >= 0.0);
            let west = lons.iter().all(|&l| l <= 0.0);
            assert!(east || west, "a part on both sides: {lons:?}");
        }
    }
}
