//! The notes of a plan: what bound it (endurance, capacity, reuse, sensor geometry) and the
//! reference tours it is measured against, with the gaps. They go into `plan.json`'s `notes`
//! and the report's last section.

use super::{CLIMB_ANGLE_DEG, Ctx, FLOWN_ALLOWANCE, Observation, Progress, Sortie, routes};
use crate::scenario::SensorKind;
use crate::units::{Km, Point2};
use std::collections::BTreeMap;

/// The exact (Held–Karp) reference tour is computed up to this many subgroups.
const EXACT_TOUR_MAX: usize = 13;

/// Reference tours start from this many bases nearest the middle of the targets.
const REFERENCE_BASES: usize = 3;

/// The single-tour reference through the subgroup points is computed up to this many.
const SUBGROUP_TOUR_MAX: usize = 2000;

/// The single-tour reference through all targets is computed up to this many targets.
const TARGET_TOUR_MAX: usize = 1000;

impl Ctx<'_> {
    /// What bound the plan: endurance, capacity, reuse, sensor geometry.
    pub(crate) fn binding_notes(&self, sorties: &[Sortie]) -> Vec<String> {
        let mut notes = Vec::new();
        // Endurance: the longest sortie per type against its usable endurance.
        for (t, a) in self.sc.airframes.iter().enumerate() {
            if let Some(s) = sorties
                .iter()
                .filter(|s| s.airframe_type == a.name)
                .max_by(|x, y| x.time_h.0.total_cmp(&y.time_h.0))
            {
                let needed = self.needed(t, s.time_h);
                notes.push(format!(
                    "endurance (Eq. 10): longest {} sortie {} flies {:.2} h, {:.2} h counting the climb and descent \
                     ({:.0}°) and {:.0} % for turns and WGS84 legs, of {:.2} h usable ({} h less the {:.0} % reserve): \
                     margin {:.2} h",
                    a.name,
                    s.id,
                    s.time_h.0,
                    needed.0,
                    CLIMB_ANGLE_DEG,
                    FLOWN_ALLOWANCE * 100.0,
                    self.usable(t).0,
                    a.endurance.0,
                    self.sc.options.reserve_fraction * 100.0,
                    self.usable(t).0 - needed.0
                ));
            }
        }
        // Capacity: peak airframes in the air per base and type.
        for b in &self.sc.bases {
            for a in &self.sc.airframes {
                let mine: Vec<&Sortie> = sorties
                    .iter()
                    .filter(|s| s.base == b.name && s.airframe_type == a.name)
                    .collect();
                if mine.is_empty() {
                    continue;
                }
                let (peak, at) = peak_in_air(&mine);
                let owned = b.owns(&a.name);
                let mut line = format!(
                    "capacity (Eq. 9): {} owns {} {}: at most {} in the air at once (at {:.2} h)",
                    b.name, owned, a.name, peak, at
                );
                if peak as u32 > owned {
                    line.push_str(&format!(" — OVER CAPACITY by {}", peak as u32 - owned));
                } else if peak as u32 == owned {
                    line.push_str(" — all of them: this binds");
                }
                notes.push(line);
                let mut by_airframe: BTreeMap<&str, Vec<&Sortie>> = BTreeMap::new();
                for s in &mine {
                    by_airframe.entry(&s.airframe_id).or_default().push(s);
                }
                let again: Vec<String> = by_airframe
                    .iter()
                    .filter(|(_, ss)| ss.len() > 1)
                    .map(|(id, ss)| {
                        let first_landing = ss.iter().map(|s| s.landing_h.0).fold(f64::INFINITY, f64::min);
                        let second = ss
                            .iter()
                            .map(|s| s.takeoff_h.0)
                            .filter(|&t| t > first_landing)
                            .fold(f64::INFINITY, f64::min);
                        format!(
                            "{id} flies {} sorties (lands {first_landing:.2} h, off again {second:.2} h)",
                            ss.len()
                        )
                    })
                    .collect();
                if !again.is_empty() {
                    notes.push(format!(
                        "reuse at {} ({:.2} h turnaround): {}",
                        b.name,
                        self.sc.options.turnaround.0,
                        again.join("; ")
                    ));
                }
            }
        }
        // Sensors.
        for &s in &self.sensors {
            let sensor = &self.sc.sensors[s];
            match &sensor.kind {
                SensorKind::SideLooking { side, swath } => notes.push(format!(
                    "sensor {}: every target imaged abeam on the {} at {:.2} km (the centre of the {:.2} km swath) \
                     from the middle of its own {:.2} km straight imaging leg",
                    sensor.name,
                    match side {
                        crate::scenario::Side::Right => "right",
                        crate::scenario::Side::Left => "left",
                    },
                    swath.0 / 2.0,
                    swath.0,
                    self.leg.0
                )),
                SensorKind::Optical { range } => {
                    let obs: Vec<(&Sortie, &Observation)> = sorties
                        .iter()
                        .flat_map(|so| so.observations.iter().map(move |o| (so, o)))
                        .filter(|(_, o)| o.sensor == sensor.name)
                        .collect();
                    let far = obs
                        .iter()
                        .map(|(_, o)| {
                            self.target_position(&o.target)
                                .map_or(0.0, |p| p.distance(o.at_km).0)
                        })
                        .fold(0.0, f64::max);
                    let vertices: usize = sorties
                        .iter()
                        .filter(|so| so.sensor.as_deref() == Some(&sensor.name))
                        .map(|so| so.path_km.len().saturating_sub(2))
                        .sum();
                    notes.push(format!(
                        "sensor {}: {} targets photographed within {:.2} km (first sight at up to {:.2} km from the \
                         target); the routes touch the discs rather than visit the centres, with {} turn points \
                         for {} targets",
                        sensor.name,
                        obs.len(),
                        range.0,
                        far,
                        vertices,
                        obs.len()
                    ));
                }
            }
        }
        notes
    }

    fn target_position(&self, name: &str) -> Option<Point2> {
        self.sc
            .groups
            .iter()
            .flat_map(|g| &g.targets)
            .find(|t| t.name == name)
            .map(|t| t.position)
    }

    /// Reference tours the plan is measured against, and the gaps.
    pub(crate) fn bounds(
        &self,
        sorties: &[Sortie],
        external: &BTreeMap<String, f64>,
        progress: &(dyn Fn(Progress) + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Vec<String> {
        let mut notes = Vec::new();
        let mut bases: Vec<usize> = self.recon.iter().map(|r| r.0).collect();
        bases.dedup();
        if bases.is_empty() {
            bases = (0..self.sc.bases.len()).collect();
        }
        // One tour through everything: the bases nearest the middle of the targets.
        let n = self.reps.len().max(1) as f64;
        let mid = Point2::new(
            self.reps.iter().map(|p| p.x).sum::<f64>() / n,
            self.reps.iter().map(|p| p.y).sum::<f64>() / n,
        );
        bases.sort_by(|&a, &b| {
            let d = |i: usize| self.sc.bases[i].position.distance(mid).0;
            d(a).total_cmp(&d(b)).then(a.cmp(&b))
        });
        bases.truncate(REFERENCE_BASES);
        progress(Progress::Stage {
            name: "reference tours".into(),
            total: bases.len(),
        });
        // Through the subgroup points: exact when small.
        let mut best_ext: Option<(f64, usize, bool)> = None;
        for &b in bases
            .iter()
            .filter(|_| self.reps.len() <= SUBGROUP_TOUR_MAX)
        {
            let base = self.sc.bases[b].position;
            let (len, exact) = match routes::exact_tour(base, &self.reps, EXACT_TOUR_MAX) {
                Some(l) => (l, true),
                None => {
                    let order = routes::global_order(base, &self.reps, &self.params, stop);
                    (
                        routes::tour_length(base, order.iter().map(|&g| self.reps[g])),
                        false,
                    )
                }
            };
            if best_ext.is_none_or(|e| len < e.0) {
                best_ext = Some((len, b, exact));
            }
        }
        let speed = self
            .recon
            .first()
            .map(|r| (self.sc.airframes[r.1].speed, self.usable(r.1)));
        if let Some((len, b, exact)) = best_ext {
            for (sensor, plan_ext) in external {
                notes.push(format!(
                    "bound: the plan's tours through the subgroup points total {:.2} km for {}; one tour from {} \
                     through all {} of them, endurance aside, is {:.2} km ({}){}: gap {:+.1} %",
                    plan_ext,
                    sensor,
                    self.sc.bases[b].name,
                    self.reps.len(),
                    len,
                    if exact { "exact, Held–Karp" } else { "route engine, not proven optimal" },
                    speed.map_or(String::new(), |(v, u)| {
                        let h = Km(len) / v;
                        format!(
                            ", {:.2} h{}",
                            h.0,
                            if h.0 <= u.0 { " — would fit one sortie" } else { "" }
                        )
                    }),
                    (plan_ext / len - 1.0) * 100.0
                ));
            }
        }
        // Through all targets, one tour from the best base: a yardstick per sensor.
        let all: Vec<Point2> = self.targets.iter().flatten().copied().collect();
        if all.len() <= TARGET_TOUR_MAX {
            let mut best: Option<(f64, usize)> = None;
            for (done, &b) in bases.iter().enumerate() {
                let base = self.sc.bases[b].position;
                let order = routes::global_order(base, &all, &self.params, stop);
                let len = routes::tour_length(base, order.iter().map(|&i| all[i]));
                if best.is_none_or(|x| len < x.0) {
                    best = Some((len, b));
                }
                progress(Progress::Routes { done: done + 1 });
            }
            if let Some((len, b)) = best {
                for &s in &self.sensors {
                    let name = &self.sc.sensors[s].name;
                    let plan_len: f64 = sorties
                        .iter()
                        .filter(|so| so.sensor.as_deref() == Some(name))
                        .map(|so| so.length_km.0)
                        .sum();
                    notes.push(format!(
                        "bound: {} sorties fly {:.2} km in all; one tour from {} over all {} targets, endurance \
                         aside, is {:.2} km (route engine): gap {:+.1} %",
                        name,
                        plan_len,
                        self.sc.bases[b].name,
                        all.len(),
                        len,
                        (plan_len / len - 1.0) * 100.0
                    ));
                }
            }
        }
        notes
    }
}

/// The largest number of sorties in the air at once, and when.
fn peak_in_air(sorties: &[&Sortie]) -> (usize, f64) {
    let mut events: Vec<(f64, i32)> = Vec::new();
    for s in sorties {
        events.push((s.takeoff_h.0, 1));
        events.push((s.landing_h.0, -1));
    }
    // Landings before take-offs at the same instant: an airframe that lands frees its slot.
    events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let (mut cur, mut peak, mut at) = (0i32, 0i32, 0.0);
    for (t, d) in events {
        cur += d;
        if cur > peak {
            peak = cur;
            at = t;
        }
    }
    (peak.max(0) as usize, at)
}
