//! Where a sortie is at a given time: its path, timed by `times_h` when it has them, else flown
//! at its airframe's cruise speed from take-off. This is the timing rule of `plan.json`.

use super::exposure;
use super::model::Sortie;
use crate::scenario::Radar;
use crate::units::{Hours, KmPerHour, Point2};

/// A sortie's path with a time (hours) at every point.
#[derive(Clone, Debug)]
pub struct Timeline {
    pub(super) points: Vec<Point2>,
    pub(super) times: Vec<f64>,
}

impl Timeline {
    /// The timeline `plan.json` defines for `sortie` flown at `speed`.
    pub fn of(sortie: &Sortie, speed: KmPerHour) -> Timeline {
        match &sortie.times_h {
            Some(times) if times.len() == sortie.path_km.len() => Timeline {
                points: sortie.path_km.clone(),
                times: times.iter().map(|t| t.0).collect(),
            },
            _ => Self::at_speed(&sortie.path_km, sortie.takeoff_h, speed),
        }
    }

    /// `points` flown at constant `speed` from `start`.
    pub fn at_speed(points: &[Point2], start: Hours, speed: KmPerHour) -> Timeline {
        let mut times = Vec::with_capacity(points.len());
        let mut t = start.0;
        for (i, p) in points.iter().enumerate() {
            if i > 0 {
                t += points[i - 1].distance(*p).0 / speed.0;
            }
            times.push(t);
        }
        Timeline {
            points: points.to_vec(),
            times,
        }
    }

    /// `points` reached at `times_h` (hours, one per point, never decreasing): a track as it
    /// was flown. `None` when the two do not pair up or a time runs backwards.
    pub fn timed(points: &[Point2], times_h: &[f64]) -> Option<Timeline> {
        let ordered = times_h.windows(2).all(|w| w[0] <= w[1]);
        (points.len() == times_h.len() && ordered && times_h.iter().all(|t| t.is_finite())).then(
            || Timeline {
                points: points.to_vec(),
                times: times_h.to_vec(),
            },
        )
    }

    pub fn start(&self) -> f64 {
        self.times.first().copied().unwrap_or(0.0)
    }

    pub fn end(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// Position at time `t` (hours), held at the ends outside the flight.
    pub fn position(&self, t: f64) -> Point2 {
        let n = self.points.len();
        if n == 0 {
            return Point2::default();
        }
        if t <= self.times[0] {
            return self.points[0];
        }
        if t >= self.times[n - 1] {
            return self.points[n - 1];
        }
        // First index whose time is > t; the segment is (i - 1, i).
        let i = self.times.partition_point(|&x| x <= t);
        let (t0, t1) = (self.times[i - 1], self.times[i]);
        let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        self.points[i - 1].lerp(self.points[i], f)
    }

    /// Whether the sortie is in the air at `t`.
    pub fn flying(&self, t: f64) -> bool {
        t >= self.start() && t <= self.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_speed_positions() {
        let path = [
            Point2::new(0.0, 0.0),
            Point2::new(200.0, 0.0),
            Point2::new(200.0, 100.0),
        ];
        let tl = Timeline::at_speed(&path, Hours(1.0), KmPerHour(200.0));
        assert_eq!(tl.end(), 2.5);
        assert_eq!(tl.position(1.5), Point2::new(100.0, 0.0));
        assert_eq!(tl.position(2.25), Point2::new(200.0, 50.0));
        assert_eq!(tl.position(0.0), path[0]);
        assert_eq!(tl.position(9.0), path[2]);
    }
}

impl Timeline {
    /// Time (hours) spent inside the union of the radars' discs, exact for the
    /// piecewise-linear motion (each segment's share inside, [`exposure::share_inside`], times
    /// its duration; a wait inside a disc counts whole).
    pub fn time_inside(&self, radars: &[Radar]) -> f64 {
        (1..self.points.len())
            .map(|i| {
                let (a, b) = (self.points[i - 1], self.points[i]);
                let share = if a == b {
                    f64::from(u8::from(
                        radars.iter().any(|r| r.position.distance(a) <= r.radius),
                    ))
                } else {
                    exposure::share_inside(a, b, radars)
                };
                share * (self.times[i] - self.times[i - 1])
            })
            .sum()
    }
}

#[cfg(test)]
mod exposure_tests {
    use super::*;
    use crate::units::Km;

    #[test]
    fn time_inside_overlapping_discs_counts_once() {
        // 400 km east at 200 km/h; discs of radius 50 centred at x=100 and x=150 overlap on
        // 100..200 km... union covers x in 50..200: 150 km = 0.75 h.
        let tl = Timeline::at_speed(
            &[Point2::new(0.0, 0.0), Point2::new(400.0, 0.0)],
            Hours(0.0),
            KmPerHour(200.0),
        );
        let discs = [
            Radar {
                position: Point2::new(100.0, 0.0),
                radius: Km(50.0),
            },
            Radar {
                position: Point2::new(150.0, 0.0),
                radius: Km(50.0),
            },
        ];
        assert!((tl.time_inside(&discs) - 0.75).abs() < 1e-12);
        // A chord 30 km off-centre of a 50 km disc: half-length 40 km → 80 km inside.
        let tl = Timeline::at_speed(
            &[Point2::new(0.0, 30.0), Point2::new(400.0, 30.0)],
            Hours(0.0),
            KmPerHour(100.0),
        );
        assert!((tl.time_inside(&discs[..1]) - 0.8).abs() < 1e-12);
    }
}
