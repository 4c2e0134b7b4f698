//! Physical quantities and frames as types, so that a kilometre never meets a metre unnoticed.
//!
//! Two frames exist in sortie: the scenario's local plane ([`Point2`], kilometres east/north of
//! the scenario's geodetic origin) and WGS84 ([`LatLon`], degrees). Converting between them is
//! [`crate::geo`]'s job; nothing else does it.

use serde::{Deserialize, Serialize};
use std::iter::Sum;
use std::ops::{Add, AddAssign, Div, Mul, Sub};

macro_rules! quantity {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Copy, Clone, Debug, Default, PartialEq, PartialOrd, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub f64);

        impl Add for $name {
            type Output = $name;
            fn add(self, rhs: $name) -> $name {
                $name(self.0 + rhs.0)
            }
        }
        impl AddAssign for $name {
            fn add_assign(&mut self, rhs: $name) {
                self.0 += rhs.0;
            }
        }
        impl Sub for $name {
            type Output = $name;
            fn sub(self, rhs: $name) -> $name {
                $name(self.0 - rhs.0)
            }
        }
        impl Mul<f64> for $name {
            type Output = $name;
            fn mul(self, rhs: f64) -> $name {
                $name(self.0 * rhs)
            }
        }
        impl Sum for $name {
            fn sum<I: Iterator<Item = $name>>(iter: I) -> $name {
                $name(iter.map(|q| q.0).sum())
            }
        }
        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                std::fmt::Display::fmt(&self.0, f)
            }
        }
    };
}

quantity!(
    /// A length in kilometres (the planner's unit).
    Km
);
quantity!(
    /// A length in metres (the autopilot's unit: altitudes, turn radii, tolerances).
    Metres
);
quantity!(
    /// A duration in hours (endurance, flight times).
    Hours
);
quantity!(
    /// A speed in kilometres per hour.
    KmPerHour
);
quantity!(
    /// An angle in degrees (bank angles, as people and autopilot parameters state them).
    Degrees
);

impl Km {
    pub fn to_metres(self) -> Metres {
        Metres(self.0 * 1000.0)
    }
}

impl Metres {
    pub fn to_km(self) -> Km {
        Km(self.0 / 1000.0)
    }
}

impl KmPerHour {
    /// Metres per second, as MAVLink's DO_CHANGE_SPEED wants it.
    pub fn to_metres_per_second(self) -> f64 {
        self.0 / 3.6
    }
}

impl Div<KmPerHour> for Km {
    type Output = Hours;
    fn div(self, rhs: KmPerHour) -> Hours {
        Hours(self.0 / rhs.0)
    }
}

impl Mul<Hours> for KmPerHour {
    type Output = Km;
    fn mul(self, rhs: Hours) -> Km {
        Km(self.0 * rhs.0)
    }
}

impl Degrees {
    pub fn to_radians(self) -> f64 {
        self.0.to_radians()
    }
}

/// A point of the scenario's local plane: `x` km east and `y` km north of the origin.
///
/// Serialised as `[x, y]`, the form `plan.json` uses for paths.
#[derive(Copy, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct Point2 {
    pub x: f64,
    pub y: f64,
}

impl Point2 {
    pub const fn new(x: f64, y: f64) -> Self {
        Point2 { x, y }
    }

    /// Straight-line distance in the local plane. A plain square root: `hypot`'s guard
    /// against overflow costs several times as much, and plane coordinates are kilometres.
    pub fn distance(self, other: Point2) -> Km {
        let (dx, dy) = (self.x - other.x, self.y - other.y);
        Km((dx * dx + dy * dy).sqrt())
    }

    pub fn lerp(self, other: Point2, t: f64) -> Point2 {
        Point2::new(
            self.x + (other.x - self.x) * t,
            self.y + (other.y - self.y) * t,
        )
    }
}

impl From<[f64; 2]> for Point2 {
    fn from(a: [f64; 2]) -> Self {
        Point2::new(a[0], a[1])
    }
}

impl From<Point2> for [f64; 2] {
    fn from(p: Point2) -> Self {
        [p.x, p.y]
    }
}

/// A WGS84 position in degrees. Serialised as `[lat, lon]` (MAVLink's order, not GeoJSON's).
#[derive(Copy, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct LatLon {
    pub lat_deg: f64,
    pub lon_deg: f64,
}

impl LatLon {
    pub const fn new(lat_deg: f64, lon_deg: f64) -> Self {
        LatLon { lat_deg, lon_deg }
    }
}

impl From<[f64; 2]> for LatLon {
    fn from(a: [f64; 2]) -> Self {
        LatLon::new(a[0], a[1])
    }
}

impl From<LatLon> for [f64; 2] {
    fn from(p: LatLon) -> Self {
        [p.lat_deg, p.lon_deg]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_is_distance_over_speed() {
        let t = Km(600.0) / KmPerHour(200.0);
        assert_eq!(t, Hours(3.0));
        assert_eq!(KmPerHour(200.0) * Hours(1.5), Km(300.0));
        assert_eq!(Km(1.5).to_metres(), Metres(1500.0));
        assert!((KmPerHour(72.0).to_metres_per_second() - 20.0).abs() < 1e-12);
    }

    #[test]
    fn points_serialise_as_pairs() {
        let p = Point2::new(1.5, -2.0);
        assert_eq!(serde_json::to_string(&p).unwrap(), "[1.5,-2.0]");
        let q: LatLon = serde_json::from_str("[-35.3,149.1]").unwrap();
        assert_eq!(q, LatLon::new(-35.3, 149.1));
    }
}
