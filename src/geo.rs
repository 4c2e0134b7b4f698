//! The scenario's local plane and WGS84, and the one way between them.
//!
//! The local frame is the east/north tangent plane (ENU) of the WGS84 ellipsoid at the
//! scenario's geodetic origin. A ground position maps to the plane by taking its ENU east and
//! north at the origin's ellipsoidal height and dropping "up": an orthographic projection of
//! the ellipsoid onto the plane. The inverse solves for the latitude/longitude whose projection
//! is the given plane point (Newton's method), so that plane → WGS84 → plane is exact to well
//! under a millimetre even 1 000 km out, and a scenario may mix local and lat/lon positions.
//!
//! Why not the simpler "point of the tangent plane, pushed down the normal": that map and the
//! projection above disagree by about 1 km at 1 000 km from the origin, so a target given in
//! lat/lon would not come back where it was written. Planning distances are measured in the
//! plane; the plane under-states a surface distance by `R·asin(r/R) − r` (0.2 % at 700 km),
//! which is why pre-takeoff checks measure the flown WGS84 path, not the plane.

use crate::units::{Km, LatLon, Metres, Point2};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// WGS84 semi-major axis, metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// Earth-centred, earth-fixed coordinates of a geodetic position, metres.
pub fn geodetic_to_ecef(ll: LatLon, height: Metres) -> Vector3<f64> {
    let (lat, lon) = (ll.lat_deg.to_radians(), ll.lon_deg.to_radians());
    let n = WGS84_A / (1.0 - WGS84_E2 * lat.sin().powi(2)).sqrt();
    Vector3::new(
        (n + height.0) * lat.cos() * lon.cos(),
        (n + height.0) * lat.cos() * lon.sin(),
        (n * (1.0 - WGS84_E2) + height.0) * lat.sin(),
    )
}

/// Geodetic latitude/longitude and ellipsoidal height of an ECEF point.
///
/// Fixed-point iteration on the latitude; converges to below 1e-12 rad in a handful of steps
/// for any point outside the Earth's core, which is all sortie ever asks about.
pub fn ecef_to_geodetic(p: Vector3<f64>) -> (LatLon, Metres) {
    let lon = p.y.atan2(p.x);
    let r = p.x.hypot(p.y);
    let mut lat = p.z.atan2(r * (1.0 - WGS84_E2));
    let mut h = 0.0;
    for _ in 0..50 {
        let n = WGS84_A / (1.0 - WGS84_E2 * lat.sin().powi(2)).sqrt();
        // Stable at every latitude, unlike r / cos(lat) - n near the poles.
        h = r * lat.cos() + p.z * lat.sin() - WGS84_A * (1.0 - WGS84_E2 * lat.sin().powi(2)).sqrt();
        let next = p.z.atan2(r * (1.0 - WGS84_E2 * n / (n + h)));
        let done = (next - lat).abs() < 1e-14;
        lat = next;
        if done {
            break;
        }
    }
    (LatLon::new(lat.to_degrees(), lon.to_degrees()), Metres(h))
}

/// A local east/north/up frame anchored at a geodetic origin.
#[derive(Clone, Debug)]
pub struct LocalFrame {
    origin_height: Metres,
    origin_ecef: Vector3<f64>,
    /// Rows: unit east, north and up vectors in ECEF.
    ecef_to_enu: Matrix3<f64>,
}

impl LocalFrame {
    /// `height` is the origin's height above the ellipsoid; ground positions are taken there.
    pub fn new(origin: LatLon, height: Metres) -> Self {
        let (lat, lon) = (origin.lat_deg.to_radians(), origin.lon_deg.to_radians());
        let (sl, cl, so, co) = (lat.sin(), lat.cos(), lon.sin(), lon.cos());
        let ecef_to_enu = Matrix3::new(
            -so,
            co,
            0.0, //
            -sl * co,
            -sl * so,
            cl, //
            cl * co,
            cl * so,
            sl,
        );
        LocalFrame {
            origin_height: height,
            origin_ecef: geodetic_to_ecef(origin, height),
            ecef_to_enu,
        }
    }

    /// East, north, up of a geodetic position relative to the origin, metres.
    pub fn enu(&self, ll: LatLon, height: Metres) -> Vector3<f64> {
        self.ecef_to_enu * (geodetic_to_ecef(ll, height) - self.origin_ecef)
    }

    /// The geodetic position of an east/north/up offset (metres) from the origin.
    pub fn from_enu(&self, enu: Vector3<f64>) -> (LatLon, Metres) {
        ecef_to_geodetic(self.origin_ecef + self.ecef_to_enu.transpose() * enu)
    }

    /// The plane point of a ground position (taken at the origin's height).
    pub fn to_local(&self, ll: LatLon) -> Point2 {
        let enu = self.enu(ll, self.origin_height);
        Point2::new(enu.x / 1000.0, enu.y / 1000.0)
    }

    /// The ground position whose plane point is `p`: the inverse of [`LocalFrame::to_local`].
    pub fn to_latlon(&self, p: Point2) -> LatLon {
        let target = Vector2::new(p.x * 1000.0, p.y * 1000.0);
        // Start from the tangent-plane point pushed down its normal: within 0.2 % of the answer.
        let (mut ll, _) = self.from_enu(Vector3::new(target.x, target.y, 0.0));
        let residual = |ll: LatLon| {
            let e = self.enu(ll, self.origin_height);
            Vector2::new(e.x, e.y) - target
        };
        let step = 1e-7; // degrees: ~1 cm, small enough for a good Jacobian, large for f64
        for _ in 0..20 {
            let r = residual(ll);
            if r.norm() < 1e-7 {
                break;
            }
            let dlat = (residual(LatLon::new(ll.lat_deg + step, ll.lon_deg)) - r) / step;
            let dlon = (residual(LatLon::new(ll.lat_deg, ll.lon_deg + step)) - r) / step;
            let jac = Matrix2::from_columns(&[dlat, dlon]);
            let Some(inv) = jac.try_inverse() else { break };
            let delta = inv * r;
            ll = LatLon::new(ll.lat_deg - delta.x, ll.lon_deg - delta.y);
        }
        // Newton's steps may carry the longitude past ±180° (a theatre across the antimeridian);
        // every reader of a position wants it within.
        LatLon::new(ll.lat_deg, (ll.lon_deg + 180.0).rem_euclid(360.0) - 180.0)
    }

    /// Straight-line (chord) distance between two geodetic positions at given heights.
    /// Over a leg of L km it is shorter than the surface arc by about L³/(24 R²): 1 m at 100 km.
    pub fn chord(a: LatLon, ha: Metres, b: LatLon, hb: Metres) -> Km {
        Km((geodetic_to_ecef(a, ha) - geodetic_to_ecef(b, hb)).norm() / 1000.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn canberra() -> LocalFrame {
        LocalFrame::new(LatLon::new(-35.363262, 149.165237), Metres(584.0))
    }

    #[test]
    fn a_point_across_the_antimeridian_has_a_longitude_within_180_degrees() {
        // 3 000 km east of Canberra lies past 180°E: a generated 5 000-target theatre wrote
        // -180.0002° there, which every mission reader refuses.
        let f = canberra();
        for x in [2_500.0, 3_000.0, 3_500.0] {
            let p = Point2::new(x, -200.0);
            let ll = f.to_latlon(p);
            assert!((-180.0..180.0).contains(&ll.lon_deg), "{x} km: {ll:?}");
            assert!(f.to_local(ll).distance(p).0 < 1e-6, "{x} km: {ll:?}");
        }
    }

    #[test]
    fn plane_round_trip_is_sub_millimetre_1000_km_out() {
        let frame = canberra();
        for (x, y) in [
            (1000.0, 0.0),
            (0.0, 1000.0),
            (-707.1, -707.1),
            (600.0, -800.0),
            (368.0, 319.0),
            (0.001, -0.002),
        ] {
            let p = Point2::new(x, y);
            let back = frame.to_local(frame.to_latlon(p));
            let err_m = p.distance(back).to_metres().0;
            assert!(err_m < 1e-3, "({x}, {y}) came back {err_m} m off");
        }
    }

    #[test]
    fn latlon_round_trip_is_exact() {
        let frame = canberra();
        for ll in [
            LatLon::new(-30.0, 150.0),
            LatLon::new(-44.0, 140.5),
            LatLon::new(-35.363262, 149.165237),
        ] {
            let back = frame.to_latlon(frame.to_local(ll));
            assert!((back.lat_deg - ll.lat_deg).abs() < 1e-10);
            assert!((back.lon_deg - ll.lon_deg).abs() < 1e-10);
        }
    }

    #[test]
    fn ecef_round_trip() {
        for (lat, lon, h) in [
            (0.0, 0.0, 0.0),
            (89.9, 10.0, 5000.0),
            (-35.0, 149.0, 80_000.0),
        ] {
            let (ll, hh) = ecef_to_geodetic(geodetic_to_ecef(LatLon::new(lat, lon), Metres(h)));
            assert!(
                (ll.lat_deg - lat).abs() < 1e-11 && (ll.lon_deg - lon).abs() < 1e-11,
                "{lat} {lon} {h}: {ll:?} {hh:?}"
            );
            assert!((hh.0 - h).abs() < 1e-6);
        }
    }
}
