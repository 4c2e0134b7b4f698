//! Delaying reconnaissance take-offs when that lets fewer relay airframes serve.

use super::{RelayError, RelayOptions, RelayPlan, plan_relays_until};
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
///
/// When no plan exists within `max_delay_h`, the refusal says the smallest delay (found on a
/// quarter-hour grid, then trimmed to the delays applied) that lets relays serve, if one does
/// within [`SEARCH_CAP_H`]: [`RelayError::NeedsDelay`].
pub fn plan_relays_shifting(
    scenario: &Scenario,
    recon: &mut Vec<Sortie>,
    opts: &RelayOptions,
    max_delay_h: f64,
) -> Result<(RelayPlan, Vec<(String, f64)>), RelayError> {
    plan_relays_shifting_until(scenario, recon, opts, max_delay_h, &|| false)
}

/// [`plan_relays_shifting`] within a time limit: once `stop` returns true the delays found so
/// far are kept and the search for fewer airframes, or for the delay a refusal names, ends.
pub fn plan_relays_shifting_until(
    scenario: &Scenario,
    recon: &mut Vec<Sortie>,
    opts: &RelayOptions,
    max_delay_h: f64,
    stop: &dyn Fn() -> bool,
) -> Result<(RelayPlan, Vec<(String, f64)>), RelayError> {
    match shifting(scenario, recon, opts, max_delay_h, stop) {
        Err(e @ RelayError::Uncoverable { .. }) if recon.len() <= MAX_SHIFTED && !stop() => {
            match smallest_delay(scenario, recon, opts, max_delay_h, stop) {
                Some((delay_h, delays)) => Err(RelayError::NeedsDelay {
                    refused: Box::new(e),
                    allowed_h: max_delay_h,
                    delay_h,
                    delays,
                }),
                None => Err(e),
            }
        }
        other => other,
    }
}

/// Sorties beyond this many are not shifted: each candidate delay is a full relay plan.
const MAX_SHIFTED: usize = 12;
/// The longest take-off delay searched for when the allowed one gives no relay plan.
pub const SEARCH_CAP_H: f64 = 48.0;

/// The smallest largest-delay above `allowed_h` with which [`shifting`] plans relays, and the
/// delays it applies. Doubling, then halving the bracket to a quarter-hour; a plan found at a
/// grid value is retried at the largest delay it applied, which is what the user must allow.
fn smallest_delay(
    scenario: &Scenario,
    recon: &[Sortie],
    opts: &RelayOptions,
    allowed_h: f64,
    stop: &dyn Fn() -> bool,
) -> Option<(f64, Vec<(String, f64)>)> {
    let works = |d: f64| -> Option<Vec<(String, f64)>> {
        let mut trial = recon.to_vec();
        shifting(scenario, &mut trial, opts, d, stop)
            .ok()
            .map(|(_, delays)| delays)
    };
    let (mut lo, mut hi) = (allowed_h, (allowed_h * 2.0).max(1.0));
    let mut found = loop {
        if let Some(d) = works(hi) {
            break (hi, d);
        }
        if hi >= SEARCH_CAP_H || stop() {
            return None;
        }
        lo = hi;
        hi = (hi * 2.0).min(SEARCH_CAP_H);
    };
    while hi - lo > 0.25 {
        let mid = ((lo + hi) / 2.0 * 4.0).round() / 4.0;
        if mid <= lo || mid >= hi {
            break;
        }
        match works(mid) {
            Some(d) => {
                hi = mid;
                found = (mid, d);
            }
            None => lo = mid,
        }
    }
    // The largest delay applied, rounded up to the hundredth the message shows.
    let applied = found.1.iter().map(|(_, d)| *d).fold(0.0, f64::max);
    let trimmed = (applied * 100.0).ceil() / 100.0;
    if trimmed > allowed_h
        && trimmed < found.0
        && let Some(d) = works(trimmed)
    {
        found = (trimmed, d);
    }
    Some(found)
}

fn shifting(
    scenario: &Scenario,
    recon: &mut Vec<Sortie>,
    opts: &RelayOptions,
    max_delay_h: f64,
    stop: &dyn Fn() -> bool,
) -> Result<(RelayPlan, Vec<(String, f64)>), RelayError> {
    // The first plan is made whatever the clock says (its work is bounded by the input), so a
    // limit that has run out still gives relays; only the search for better ones stops.
    let mut best = plan_relays_until(scenario, recon, opts, &|| false);
    let mut delays: Vec<(String, f64)> = Vec::new();
    if recon.len() > MAX_SHIFTED || max_delay_h <= 0.0 {
        return best.map(|p| (p, delays));
    }
    let mut so_far = vec![0.0; recon.len()];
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
                // Delays add up over the passes; their sum is what the limit bounds.
                if delay <= 0.0 || so_far[i] + delay > max_delay_h + 1e-9 {
                    continue;
                }
                let mut trial = recon.clone();
                trial[i] = delayed(&recon[i], delay);
                if !airframes_keep_turnaround(scenario, &trial) {
                    continue;
                }
                if stop() {
                    break;
                }
                let Ok(plan) = plan_relays_until(scenario, &trial, opts, stop) else {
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
                so_far[i] += delay;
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
