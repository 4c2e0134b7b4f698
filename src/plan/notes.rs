//! The notes of a plan: what bound it (endurance, capacity, reuse, sensor geometry) and the
//! true lower bounds per sensor ([`bounds`]) it is measured against, with the gaps. They go into `plan.json`'s `notes`
//! and the report's last section.

use super::{CLIMB_ANGLE_DEG, Ctx, FLOWN_ALLOWANCE, Observation, Progress, Sortie, bounds};
use crate::scenario::SensorKind;
use crate::units::Point2;
use std::collections::BTreeMap;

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

    /// The plan against true lower bounds, per sensor ([`bounds`]).
    pub(crate) fn bounds(
        &self,
        sorties: &[Sortie],
        _external: &BTreeMap<String, f64>,
        progress: &(dyn Fn(Progress) + Sync),
        _stop: &(dyn Fn() -> bool + Sync),
    ) -> Vec<String> {
        progress(Progress::Stage {
            name: "lower bounds".into(),
            total: 0,
        });
        bounds::sensor_bounds(self.sc, sorties)
            .iter()
            .map(|b| bound_note(self.sc, b))
            .collect()
    }
}

/// A lower bound in words, with the plan's gap to it.
pub(crate) fn bound_note(sc: &crate::scenario::Scenario, b: &bounds::SensorBound) -> String {
    let seen = match sc.sensor(&b.sensor).map(|s| &s.kind) {
        Some(SensorKind::SideLooking { .. }) => format!(
            "image every target abeam within the {:.2} km swath",
            b.reach_km.0
        ),
        _ => format!("photograph every target within {:.2} km", b.reach_km.0),
    };
    format!(
        "lower bound, sensor {}: any sorties from the bases that {seen} fly at least {:.1} km in the scenario's \
         plane (Held–Karp relaxation: targets and the bases as one node, distances less the sensor's reach, at \
         least {} sortie{} by endurance); the plan's {} sorties fly {:.1} km there: {:.1} % above the bound",
        b.sensor,
        b.bound_km.0,
        b.sorties_at_least,
        if b.sorties_at_least == 1 { "" } else { "s" },
        b.sensor,
        b.plan_km.0,
        b.gap() * 100.0
    )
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
