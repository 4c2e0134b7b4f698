//! Delaying reconnaissance take-offs when that lets fewer relay airframes serve.

use super::{RelayError, RelayOptions, RelayPlan, plan_relays};
use crate::plan::model::Sortie;
use crate::plan::timeline::Timeline;
use crate::scenario::{RelayCoverage, Scenario};
use crate::units::Hours;

/// When a reconnaissance sortie first and last needs a relay, sampled every `step_h`.
fn work_window(scenario: &Scenario, sortie: &Sortie, step_h: f64) -> Option<(f64, f64)> {
    let speed = scenario.airframe(&sortie.airframe_type)?.speed;
    let tl = Timeline::of(sortie, speed);
    let mut window: Option<(f64, f64)> = None;
    let mut t = tl.start();
    while t <= tl.end() {
        let p = tl.position(t);
        let works = match scenario.options.relay_coverage {
            RelayCoverage::Always => true,
            RelayCoverage::InRadar => scenario
                .groups
                .iter()
                .any(|g| g.radar.position.distance(p).0 <= g.radar.radius.0),
        };
        if works {
            window = Some((window.map_or(t, |w| w.0), t));
        }
        t += step_h;
    }
    window
}

fn delayed(s: &Sortie, by: f64) -> Sortie {
    let mut s = s.clone();
    s.takeoff_h = Hours(s.takeoff_h.0 + by);
    s.landing_h = Hours(s.landing_h.0 + by);
    if let Some(times) = &mut s.times_h {
        for t in times {
            t.0 += by;
        }
    }
    s
}

/// Whether every airframe's sorties keep apart by the turnaround.
fn airframes_keep_turnaround(scenario: &Scenario, sorties: &[Sortie]) -> bool {
    let gap = scenario.options.turnaround.0;
    sorties.iter().enumerate().all(|(i, a)| {
        sorties[i + 1..]
            .iter()
            .filter(|b| b.airframe_id == a.airframe_id)
            .all(|b| {
                a.landing_h.0 + gap <= b.takeoff_h.0 + 1e-9
                    || b.landing_h.0 + gap <= a.takeoff_h.0 + 1e-9
            })
    })
}

/// Relays for `recon`, delaying reconnaissance take-offs (by at most `max_delay_h` each) where
/// that lets fewer relay airframes serve — only then: a delay costs the makespan. Returns the
/// plan and the delays applied (sortie id, hours); `recon` is updated in place. The search is
/// greedy: one sortie at a time, the smallest of the candidate delays (lining its work up after
/// another's, or on a half-hour grid) that gives the fewest airframes; it only runs for up to
/// `MAX_SHIFTED` sorties, as each candidate is a full relay plan.
pub fn plan_relays_shifting(
    scenario: &Scenario,
    recon: &mut Vec<Sortie>,
    opts: &RelayOptions,
    max_delay_h: f64,
) -> Result<(RelayPlan, Vec<(String, f64)>), RelayError> {
    const MAX_SHIFTED: usize = 12;
    let mut best = plan_relays(scenario, recon, opts);
    let mut delays: Vec<(String, f64)> = Vec::new();
    if recon.len() > MAX_SHIFTED || max_delay_h <= 0.0 {
        return best.map(|p| (p, delays));
    }
    for _pass in 0..3 {
        let mut improved = false;
        let windows: Vec<Option<(f64, f64)>> = recon
            .iter()
            .map(|s| work_window(scenario, s, opts.step_h))
            .collect();
        for i in 0..recon.len() {
            let Some((start_i, _)) = windows[i] else {
                continue;
            };
            let mut candidates: Vec<f64> = windows
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .filter_map(|(_, w)| w.map(|(_, end_j)| end_j - start_i + opts.step_h))
                .collect();
            candidates.extend((1..=(2.0 * max_delay_h) as usize).map(|k| k as f64 * 0.5));
            // The smallest delay that gives the fewest airframes for this sortie, if fewer than now.
            let mut pick: Option<(f64, Vec<Sortie>, RelayPlan)> = None;
            for delay in candidates {
                if delay <= 0.0 || delay > max_delay_h {
                    continue;
                }
                let mut trial = recon.clone();
                trial[i] = delayed(&recon[i], delay);
                if !airframes_keep_turnaround(scenario, &trial) {
                    continue;
                }
                let Ok(plan) = plan_relays(scenario, &trial, opts) else {
                    continue;
                };
                let fewer = match &best {
                    Ok(b) => plan.airframes < b.airframes,
                    Err(_) => true,
                };
                let smaller = pick
                    .as_ref()
                    .is_none_or(|(d, _, p)| (plan.airframes, delay) < (p.airframes, *d));
                if fewer && smaller {
                    pick = Some((delay, trial, plan));
                }
            }
            if let Some((delay, trial, plan)) = pick {
                *recon = trial;
                delays.push((recon[i].id.clone(), delay));
                best = Ok(plan);
                improved = true;
            }
        }
        if !improved {
            break;
        }
    }
    let mut total: Vec<(String, f64)> = Vec::new();
    for (id, d) in delays {
        match total.iter_mut().find(|(t, _)| *t == id) {
            Some(entry) => entry.1 += d,
            None => total.push((id, d)),
        }
    }
    best.map(|mut p| {
        for (id, d) in &total {
            p.notes.push(format!(
                "{id} takes off {d:.2} h later than planned so that fewer relays serve"
            ));
        }
        (p, total)
    })
}
