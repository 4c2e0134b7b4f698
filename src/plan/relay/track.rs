//! A relay's track: the position, sample by sample, from which one relay serves a set of jobs
//! (the centroid of the UAVs it serves projected onto the intersection of their range discs, at
//! no more than its speed), and the timed polyline it becomes.

use super::RelayOptions;
use crate::units::Point2;

pub(super) struct Job {
    pub(super) recon: usize,
    pub(super) start: usize,
    pub(super) end: usize,
}

pub(super) struct Problem<'a> {
    pub(super) opts: &'a RelayOptions,
    pub(super) t0: f64,
    /// Position of each reconnaissance sortie at every sample.
    pub(super) pos: Vec<Vec<Point2>>,
    pub(super) jobs: Vec<Job>,
    pub(super) range: f64,
    pub(super) step_km: f64,
}

impl Problem<'_> {
    pub(super) fn time(&self, k: usize) -> f64 {
        self.t0 + k as f64 * self.opts.step_h
    }

    /// A quick necessary condition for one relay to serve `job` with `duty`: wherever their
    /// windows overlap, the UAVs are within twice the range of each other (checked each
    /// minute), so that the full track is only built for plausible pairs.
    pub(super) fn may_share(&self, duty: &[usize], job: usize) -> bool {
        let b = &self.jobs[job];
        let reach = 2.0 * (self.range - self.opts.margin_km);
        let stride = ((1.0 / 60.0) / self.opts.step_h).max(1.0) as usize;
        duty.iter().all(|&i| {
            let a = &self.jobs[i];
            let (s, e) = (a.start.max(b.start), a.end.min(b.end));
            s > e
                || (s..=e)
                    .step_by(stride)
                    .all(|k| self.pos[a.recon][k].distance(self.pos[b.recon][k]).0 <= reach)
        })
    }

    /// The relay's track serving `jobs` (indices into `self.jobs`), from the first job's start to
    /// the last job's end, or None when one relay cannot serve them all.
    pub(super) fn track(&self, jobs: &[usize]) -> Option<(usize, Vec<Point2>)> {
        self.track_from(jobs, None)
    }

    /// [`Self::track`], reusing `prior` — the track (from its first sample) of `jobs` less its
    /// last, which starts no earlier than any other — up to where the last job can change it:
    /// a lookahead before its start, or the old track's end if it starts after that.
    pub(super) fn track_from(
        &self,
        jobs: &[usize],
        prior: Option<(usize, &[Point2])>,
    ) -> Option<(usize, Vec<Point2>)> {
        let k0 = jobs.iter().map(|&j| self.jobs[j].start).min()?;
        let k1 = jobs.iter().map(|&j| self.jobs[j].end).max()?;
        let r = self.range - self.opts.margin_km;
        let look = (self.opts.lookahead_h / self.opts.step_h).max(1.0);
        let look_k = look.ceil() as usize;
        let mut out = Vec::with_capacity(k1 - k0 + 1);
        let mut from = k0;
        if let (Some((p0, old)), Some((&last, rest))) = (prior, jobs.split_last()) {
            let added = self.jobs[last].start;
            let latest = rest.iter().map(|&j| self.jobs[j].start).max();
            if p0 == k0 && latest.is_some_and(|l| l <= added) {
                let resume = added.saturating_sub(look_k).min(p0 + old.len()).max(k0);
                out.extend_from_slice(&old[..resume - k0]);
                from = resume;
            }
        }
        // A sweep in order of start: only the jobs under way or starting within the lookahead
        // are looked at each sample, which keeps long duties of many short pieces cheap.
        let mut order: Vec<usize> = jobs.to_vec();
        order.sort_by_key(|&j| self.jobs[j].start);
        let mut queued = 0;
        let mut live: Vec<usize> = Vec::new();
        let mut cur: Option<Point2> = out.last().copied();
        let mut discs = Vec::new();
        for k in from..=k1 {
            while queued < order.len() && self.jobs[order[queued]].start <= k + look_k {
                live.push(order[queued]);
                queued += 1;
            }
            live.retain(|&j| self.jobs[j].end >= k);
            discs.clear();
            let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
            let mut next_start: Option<(usize, Point2)> = None;
            for &j in &live {
                let job = &self.jobs[j];
                let p = &self.pos[job.recon];
                if job.start <= k {
                    discs.push(p[k]);
                    (sx, sy, sw) = (sx + p[k].x, sy + p[k].y, sw + 1.0);
                } else {
                    let ahead = (job.start - k) as f64;
                    if ahead <= look {
                        let w = 1.0 - ahead / look;
                        let q = p[job.start];
                        (sx, sy, sw) = (sx + w * q.x, sy + w * q.y, sw + w);
                    }
                    if next_start.is_none_or(|(s, _)| job.start < s) {
                        next_start = Some((job.start, p[job.start]));
                    }
                }
            }
            if next_start.is_none()
                && discs.is_empty()
                && let Some(&j) = order.get(queued)
            {
                let job = &self.jobs[j];
                next_start = Some((job.start, self.pos[job.recon][job.start]));
            }
            // Serving someone: the centroid (with the ones about to start ramping in). Serving
            // no one: head for the next start at the pace that arrives just in time, so the
            // relay never waits on a spot.
            let preferred = if !discs.is_empty() && sw > 0.0 {
                Point2::new(sx / sw, sy / sw)
            } else if let Some((s, q)) = next_start {
                // Between jobs: head for the next one, arriving just in time.
                // Reaching `q` at sample `s` itself (not one before) keeps the relay moving.
                let c = cur.unwrap_or(q);
                let left = (s - k) as f64 + 1.0;
                c.lerp(q, 1.0 / left)
            } else {
                cur.unwrap_or_default()
            };
            let target = project(preferred, &discs, r)?;
            let next = match cur {
                None => target,
                Some(c) => {
                    let d = c.distance(target).0;
                    if d <= self.step_km {
                        target
                    } else {
                        let moved = c.lerp(target, self.step_km / d);
                        if discs.iter().any(|q| q.distance(moved).0 > r + 1e-9) {
                            return None;
                        }
                        moved
                    }
                }
            };
            out.push(next);
            cur = Some(next);
        }
        Some((k0, out))
    }
}

/// The point of the intersection of discs (centres, common radius) nearest to `p`.
pub(super) fn project(p: Point2, centres: &[Point2], r: f64) -> Option<Point2> {
    let inside = |x: Point2| centres.iter().all(|c| c.distance(x).0 <= r + 1e-9);
    if inside(p) {
        return Some(p);
    }
    let onto = |x: Point2, c: Point2| {
        let d = c.distance(x).0;
        if d <= r { x } else { c.lerp(x, r / d) }
    };
    if centres.len() == 1 {
        return Some(onto(p, centres[0]));
    }
    // Dykstra's algorithm: alternating projections with corrections converge to the projection
    // onto the intersection of convex sets.
    let mut x = p;
    let mut corr = vec![(0.0, 0.0); centres.len()];
    for _ in 0..500 {
        let before = x;
        for (i, c) in centres.iter().enumerate() {
            let y = Point2::new(x.x + corr[i].0, x.y + corr[i].1);
            let z = onto(y, *c);
            corr[i] = (y.x - z.x, y.y - z.y);
            x = z;
        }
        if before.distance(x).0 < 1e-9 {
            break;
        }
    }
    centres
        .iter()
        .all(|c| c.distance(x).0 <= r + 1e-6)
        .then_some(x)
}

/// Drop samples that lie, in space and time, within `tol_km` of the straight motion between
/// the samples kept either side (Douglas–Peucker on the timed track).
pub(super) fn simplify(track: &[(f64, Point2)], tol_km: f64) -> Vec<(f64, Point2)> {
    if track.len() <= 2 {
        return track.to_vec();
    }
    let mut keep = vec![false; track.len()];
    keep[0] = true;
    keep[track.len() - 1] = true;
    let mut stack = vec![(0, track.len() - 1)];
    while let Some((i, j)) = stack.pop() {
        let (ti, pi) = track[i];
        let (tj, pj) = track[j];
        let mut worst = (0.0, 0);
        for (k, &(tk, pk)) in track.iter().enumerate().take(j).skip(i + 1) {
            let f = if tj > ti { (tk - ti) / (tj - ti) } else { 0.0 };
            let d = pi.lerp(pj, f).distance(pk).0;
            if d > worst.0 {
                worst = (d, k);
            }
        }
        if worst.0 > tol_km {
            keep[worst.1] = true;
            stack.push((i, worst.1));
            stack.push((worst.1, j));
        }
    }
    track
        .iter()
        .zip(keep)
        .filter(|(_, k)| *k)
        .map(|(s, _)| *s)
        .collect()
}
