//! What a vehicle flew, measured as the plan measures its sorties. Pure.
//!
//! The plan's exposure of a sortie (`exposure_h`, the paper's t1) is the time it spends inside
//! any radar's disc, measured in the scenario's local plane. The flown exposure is the same
//! measure on the track the vehicle reported: each position projected into that plane with the
//! scenario's [`LocalFrame`], timed by the vehicle's own clock, and handed to the planner's
//! [`Timeline::time_inside`] (the union of the discs, exact on each straight piece between two
//! positions). No second formula: what differs between planned and flown is the track alone.

use crate::geo::LocalFrame;
use crate::plan::timeline::Timeline;
use crate::scenario::Radar;
use crate::units::{Hours, LatLon, Point2};

/// One position of a flown track, and when by the vehicle's clock (seconds from any origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    pub at: LatLon,
    pub t_s: f64,
}

/// Time inside radar range flying `track`; `None` for a track of fewer than two positions (it
/// did not fly) or one whose clock runs backwards.
pub fn exposure(track: &[TrackPoint], frame: &LocalFrame, radars: &[Radar]) -> Option<Hours> {
    if track.len() < 2 {
        return None;
    }
    let points: Vec<Point2> = track.iter().map(|p| frame.to_local(p.at)).collect();
    let times: Vec<f64> = track.iter().map(|p| p.t_s / 3600.0).collect();
    Timeline::timed(&points, &times).map(|tl| Hours(tl.time_inside(radars)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::exposure;
    use crate::units::{Km, KmPerHour, Metres};

    fn frame() -> LocalFrame {
        LocalFrame::new(LatLon::new(-35.363262, 149.165237), Metres(584.0))
    }

    fn radar(x: f64, y: f64, r: f64) -> Radar {
        Radar {
            position: Point2::new(x, y),
            radius: Km(r),
        }
    }

    /// A track flown at constant speed through discs: the planner's t1 for the same path.
    #[test]
    fn a_track_at_constant_speed_has_the_planners_exposure() {
        let f = frame();
        let path = [
            Point2::new(-100.0, 10.0),
            Point2::new(0.0, 12.0),
            Point2::new(80.0, -20.0),
            Point2::new(150.0, 0.0),
        ];
        let radars = [radar(0.0, 0.0, 40.0), radar(60.0, -10.0, 30.0)];
        let speed = KmPerHour(180.0);
        let (t1, _) = exposure::exposure(&path, &radars, speed);
        let mut t = 0.0;
        let track: Vec<TrackPoint> = path
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if i > 0 {
                    t += path[i - 1].distance(*p).0 / speed.0 * 3600.0;
                }
                TrackPoint {
                    at: f.to_latlon(*p),
                    t_s: t,
                }
            })
            .collect();
        let flown = exposure(&track, &f, &radars).unwrap();
        assert!(t1.0 > 0.3, "the path crosses the discs: {t1:?}");
        assert!((flown.0 - t1.0).abs() < 1e-9, "{flown:?} vs {t1:?}");
    }

    /// Time is the vehicle's: a wait inside counts whole, a single position is no flight, and a
    /// clock running backwards is refused.
    #[test]
    fn exposure_follows_the_vehicles_clock() {
        let f = frame();
        let radars = [radar(0.0, 0.0, 50.0)];
        let p = |x: f64, t_s: f64| TrackPoint {
            at: f.to_latlon(Point2::new(x, 0.0)),
            t_s,
        };
        // 200 km in an hour, 100 km of it inside; then a repeat of the last position.
        let track = [p(-100.0, 0.0), p(100.0, 3600.0), p(100.0, 3600.0)];
        let h = exposure(&track, &f, &radars).unwrap().0;
        assert!((h - 0.5).abs() < 1e-6, "{h}");
        let waiting = [p(-100.0, 0.0), p(0.0, 1800.0), p(0.0, 2400.0)];
        let h = exposure(&waiting, &f, &radars).unwrap().0;
        assert!((h - (900.0 + 600.0) / 3600.0).abs() < 1e-6, "{h}");
        assert_eq!(exposure(&track[..1], &f, &radars), None);
        assert_eq!(exposure(&[p(0.0, 5.0), p(1.0, 4.0)], &f, &radars), None);
    }
}
