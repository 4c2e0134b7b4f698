//! Lower bounds on the relays any plan needs: UAVs working at once too far apart to share one,
//! and work windows too long for one relay to cover from take-off to landing.

use super::track::Problem;
use crate::plan::model::Sortie;
use crate::units::Point2;

/// The largest set of UAVs working at one instant pairwise more than 2 × range apart.
pub(super) fn lower_bound(p: &Problem<'_>, recon: &[Sortie]) -> (u32, String) {
    let mut best: (usize, usize, Vec<usize>) = (0, 0, vec![]);
    let samples = p.pos.first().map_or(0, Vec::len);
    for k in 0..samples {
        let working: Vec<usize> = p
            .jobs
            .iter()
            .filter(|j| j.start <= k && k <= j.end)
            .map(|j| j.recon)
            .collect();
        if working.len() <= best.0 {
            continue;
        }
        let far = |a: usize, b: usize| p.pos[a][k].distance(p.pos[b][k]).0 > 2.0 * p.range;
        let clique = largest_far_set(&working, &far);
        if clique.len() > best.0 {
            best = (clique.len(), k, clique);
        }
    }
    let (n, k, set) = best;
    let ids: Vec<&str> = set.iter().map(|&i| recon[i].id.as_str()).collect();
    let reason = match n {
        0 => "no reconnaissance sortie needs a relay".to_owned(),
        1 => format!("{} works at {:.2} h and needs a relay", ids[0], p.time(k)),
        _ => format!(
            "at {:.2} h, {} work pairwise more than {:.0} km (twice the relay range) apart, so each needs its own relay",
            p.time(k),
            ids.join(", "),
            2.0 * p.range
        ),
    };
    (n as u32, reason)
}

/// A work window no single relay can cover from take-off to landing needs a relief, and the
/// relief must be airborne while the first relay still serves: two airframes at least, whatever
/// the schedule.
pub(super) fn endurance_bound(
    p: &Problem<'_>,
    recon: &[Sortie],
    homes: &[Point2],
    speed: f64,
    budget: f64,
) -> Option<String> {
    p.jobs.iter().find_map(|job| {
        let track = &p.pos[job.recon];
        let (a, b) = (track[job.start], track[job.end]);
        let work = p.time(job.end) - p.time(job.start);
        let transit = homes
            .iter()
            .map(|h| (h.distance(a).0 + h.distance(b).0) / speed)
            .fold(f64::INFINITY, f64::min);
        (work + transit > budget).then(|| {
            format!(
                "{} needs a relay for {work:.2} h, and the nearest base adds {transit:.2} h of transit: more than the {budget:.2} h one relay may fly, so a second must take over while the first is still up",
                recon[job.recon].id
            )
        })
    })
}

/// Exact for up to 16 candidates, greedy beyond (still a valid bound: any such set is one).
fn largest_far_set(items: &[usize], far: &dyn Fn(usize, usize) -> bool) -> Vec<usize> {
    if items.len() <= 16 {
        let n = items.len();
        let mut best = 0u32;
        for mask in 1u32..(1 << n) {
            if mask.count_ones() <= best.count_ones() {
                continue;
            }
            let members: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
            if members
                .iter()
                .enumerate()
                .all(|(x, &a)| members[x + 1..].iter().all(|&b| far(items[a], items[b])))
            {
                best = mask;
            }
        }
        (0..n)
            .filter(|i| best & (1 << i) != 0)
            .map(|i| items[i])
            .collect()
    } else {
        let mut set: Vec<usize> = Vec::new();
        for &a in items {
            if set.iter().all(|&b| far(a, b)) {
                set.push(a);
            }
        }
        set
    }
}
