//! The local frame against an independent implementation.
//!
//! Reference values computed outside the project with pymap3d 3.2.0 (PyPI), on 2026-12-12:
//! `pymap3d.geodetic2enu(lat, lon, 584.0, -35.363262, 149.165237, 584.0)` and
//! `pymap3d.enu2geodetic(e, n, u, -35.363262, 149.165237, 584.0)`, WGS84 ellipsoid.

use nalgebra::Vector3;
use sortie::geo::LocalFrame;
use sortie::units::{LatLon, Metres, Point2};

type Pair = (f64, f64);
type Triple = (f64, f64, f64);

fn frame() -> LocalFrame {
    LocalFrame::new(LatLon::new(-35.363262, 149.165237), Metres(584.0))
}

/// (lat, lon) → ENU metres, from pymap3d.geodetic2enu.
const GEODETIC_TO_ENU: &[(Pair, Triple)] = &[
    ((-32.5, 153.2), (378895.3039, 309769.2461, -18818.1212)),
    ((-29.0, 152.0), (276128.7963, 700286.4727, -44711.8106)),
    ((-44.0, 140.5), (-692422.5606, -985748.3499, -114942.9370)),
    ((-35.0, 149.5), (30562.5227, 40253.4636, -200.5801)),
    ((-26.4, 149.2), (3468.8381, 989787.0222, -77561.5901)),
];

/// ENU metres → (lat, lon, h), from pymap3d.enu2geodetic.
const ENU_TO_GEODETIC: &[(Triple, Triple)] = &[
    (
        (368000.0, 319000.0, 0.0),
        (-32.4294493117, 153.0693556978, 19166.6100),
    ),
    (
        (-500000.0, 700000.0, -2000.0),
        (-28.9781092759, 144.0731861948, 56471.0900),
    ),
];

#[test]
fn enu_matches_pymap3d_to_a_millimetre() {
    let f = frame();
    for &((lat, lon), (e, n, u)) in GEODETIC_TO_ENU {
        let got = f.enu(LatLon::new(lat, lon), Metres(584.0));
        let err = (got - Vector3::new(e, n, u)).norm();
        assert!(
            err < 1e-3,
            "({lat}, {lon}): {got:?} is {err} m from pymap3d"
        );
        // The plane point is the ENU east/north of the ground position.
        let p = f.to_local(LatLon::new(lat, lon));
        assert!((p.x * 1000.0 - e).abs() < 1e-3 && (p.y * 1000.0 - n).abs() < 1e-3);
    }
}

#[test]
fn inverse_matches_pymap3d() {
    let f = frame();
    for &((e, n, u), (lat, lon, h)) in ENU_TO_GEODETIC {
        let (ll, hh) = f.from_enu(Vector3::new(e, n, u));
        // 1e-9 degrees is 0.1 mm; the reference is printed to 1e-10.
        assert!(
            (ll.lat_deg - lat).abs() < 1e-9,
            "{e},{n},{u}: lat {}",
            ll.lat_deg
        );
        assert!(
            (ll.lon_deg - lon).abs() < 1e-9,
            "{e},{n},{u}: lon {}",
            ll.lon_deg
        );
        assert!((hh.0 - h).abs() < 1e-3, "{e},{n},{u}: h {}", hh.0);
    }
}

#[test]
fn plane_points_come_back_from_wgs84_within_a_millimetre_1000_km_out() {
    let f = frame();
    for k in 0..36 {
        let a = f64::from(k) * 10f64.to_radians();
        let p = Point2::new(1000.0 * a.cos(), 1000.0 * a.sin());
        let ll = f.to_latlon(p);
        let back = f.to_local(ll);
        assert!(
            p.distance(back).to_metres().0 < 1e-3,
            "bearing {k}0°: {p:?} → {ll:?} → {back:?}"
        );
    }
}
