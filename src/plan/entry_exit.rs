//! Algorithm 3: the entry and exit target of each subgroup along a cluster's global route.
//!
//! Reading: the paper picks the subgroup's first target as its entry by the distance from the
//! previous subgroup, and "the exit is consistent with the entry" (the local route is then an
//! open path). We take, in route order, the entry as the target nearest the point the UAV
//! arrives from (the previous subgroup's exit, or the base), and the exit as the other target
//! nearest the next subgroup's representative point (or the base). A subgroup of one target
//! enters and leaves at it.

use crate::units::Point2;

/// For each subgroup in route order (`targets[i]` its target positions, `reps[i]` its
/// representative point), the (entry, exit) target indices.
pub fn entries_exits(
    base: Point2,
    targets: &[Vec<Point2>],
    reps: &[Point2],
) -> Vec<(usize, usize)> {
    let mut out = Vec::with_capacity(targets.len());
    let mut from = base;
    for (i, ts) in targets.iter().enumerate() {
        if ts.is_empty() {
            out.push((0, 0));
            continue;
        }
        let entry = nearest(ts, from, None);
        let next = reps.get(i + 1).copied().unwrap_or(base);
        let exit = if ts.len() == 1 {
            entry
        } else {
            nearest(ts, next, Some(entry))
        };
        out.push((entry, exit));
        from = ts[exit];
    }
    out
}

fn nearest(ts: &[Point2], p: Point2, except: Option<usize>) -> usize {
    (0..ts.len())
        .filter(|&i| Some(i) != except)
        .min_by(|&a, &b| ts[a].distance(p).0.total_cmp(&ts[b].distance(p).0))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entry_faces_the_arrival_and_exit_the_next_subgroup() {
        let base = Point2::new(0.0, 0.0);
        let g1 = vec![
            Point2::new(10.0, 0.0),
            Point2::new(12.0, 0.0),
            Point2::new(11.0, 3.0),
        ];
        let g2 = vec![Point2::new(11.0, 20.0)];
        let reps = [Point2::new(11.0, 1.0), Point2::new(11.0, 20.0)];
        let ee = entries_exits(base, &[g1, g2], &reps);
        assert_eq!(ee, vec![(0, 2), (0, 0)]);
    }
}
