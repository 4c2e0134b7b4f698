//! `report.md`: a plan for people, in the paper's layout — Table 4 (target groups and their
//! subgroups) and Table 5 (sorties: airframe, base, sensor, flight path, mileage, time), with
//! take-off and landing times, exposure, totals, and a line on every constraint that bound
//! the plan. Every figure here is also in `plan.json`; this module only formats.

use crate::flight::bank;
use crate::flight::endurance::Report;
use crate::plan::{Plan, Sortie};
use crate::scenario::Role;
use std::collections::HashMap;
use std::fmt::Write;

/// The report of a plan, as Markdown.
pub fn render(plan: &Plan) -> String {
    render_with(plan, None)
}

/// The report of a plan whose missions fail their pre-takeoff checks: the report of
/// [`render`] with, first, a section listing each failing mission and why.
pub fn render_rejected(plan: &Plan, checks: &Report) -> String {
    render_with(plan, Some(checks))
}

fn render_with(plan: &Plan, rejected: Option<&Report>) -> String {
    let mut out = String::new();
    let sc = &plan.scenario;
    let _ = writeln!(out, "# Mission plan: {}\n", sc.name);
    use crate::words::of;
    let relay_count = plan
        .sorties
        .iter()
        .filter(|s| s.role == Role::Relay)
        .count();
    let airframes: u32 = plan.totals.airframes_used.values().sum();
    let _ = writeln!(
        out,
        "Seed {}. {} targets in {} (one radar each), clustered into {}; {} and {} on {}.\n",
        plan.seed,
        sc.target_count(),
        of(sc.groups.len(), "target subgroup"),
        of(plan.clusters.len(), "target group"),
        of(plan.sorties.len() - relay_count, "reconnaissance sortie"),
        of(relay_count, "relay sortie"),
        of(airframes as usize, "airframe")
    );
    if let Some(start) = plan.start_utc {
        let _ = writeln!(
            out,
            "Hour 0 (mission start): {}, {}. Times are hours from it, with the UTC time of day beside them.\n",
            super::clock::instant(start),
            if sc.start.is_some() {
                "the scenario's [mission] start"
            } else {
                "the time the plan was made (the scenario gives no [mission] start)"
            }
        );
    }
    if let Some(checks) = rejected {
        failures(&mut out, checks);
    }

    let _ = writeln!(out, "## Table 4. Target groups\n");
    let _ = writeln!(
        out,
        "| Target group | Target subgroup (in route order) | Targets |"
    );
    let _ = writeln!(out, "|---|---|---:|");
    for c in &plan.clusters {
        for (i, g) in c.subgroups.iter().enumerate() {
            let n = sc.group(g).map_or(0, |g| g.targets.len());
            let name = if i == 0 { c.name.as_str() } else { "" };
            let _ = writeln!(out, "| {name} | {g} | {n} |");
        }
    }

    let _ = writeln!(out, "\n## Table 5. Sorties\n");
    let _ = writeln!(
        out,
        "| Airframe | Take-off base | Role | Sensor | Flight path | Mileage (km) | Flight time (h) | Endurance margin (h) | Take-off (h) | Landing (h) | Take-off–landing (UTC) | In radar range t1 (h) | Outside t2 (h) | Observations |"
    );
    let _ = writeln!(
        out,
        "|---|---|---|---|---|---:|---:|---:|---:|---:|---|---:|---:|---:|"
    );
    let group_of: HashMap<&str, &str> = sc
        .groups
        .iter()
        .flat_map(|g| {
            g.targets
                .iter()
                .map(move |t| (t.name.as_str(), g.name.as_str()))
        })
        .collect();
    for s in plan.sorties.iter().filter(|s| s.role == Role::Recon) {
        let (km, h, margin) = flown(s);
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {km} | {h:.4} | {margin} | {:.2} | {:.2} | {} | {:.4} | {:.4} | {} |",
            s.airframe_id,
            s.base,
            match s.role {
                Role::Recon => "recon",
                Role::Relay => "relay",
            },
            s.sensor.as_deref().unwrap_or("—"),
            flight_path(s, &group_of),
            s.takeoff_h.0,
            s.landing_h.0,
            utc_span(plan, s),
            s.exposure_h.0,
            h - s.exposure_h.0,
            s.observations.len()
        );
    }
    let _ = writeln!(
        out,
        "\n{FLOWN_NOTE} Endurance margin: endurance less its reserve, less the flight time. t1 and t2 split the flight time at the radars' detection radii (the paper's Eq. 11).{}",
        if plan.sorties.iter().any(|s| s.flown.is_none()) {
            " Where no margin is given the mission was not built: the figures are the planner's model of the route."
        } else {
            ""
        }
    );
    relays(&mut out, plan);
    let t = &plan.totals;
    let _ = writeln!(
        out,
        "\n## Totals (reconnaissance sorties; relays in Table 6)\n"
    );
    let _ = writeln!(out, "| | |\n|---|---:|");
    let distance = t.flown_km.unwrap_or(t.distance_km).0;
    let time = t.flown_time_h.unwrap_or(t.flight_time_h).0;
    let _ = writeln!(out, "| Distance flown | {distance:.3} km |");
    let _ = writeln!(out, "| Flight time (Eq. 11, t1 + t2) | {time:.4} h |");
    let _ = writeln!(out, "| Inside radar range (t1) | {:.4} h |", t.exposure_h.0);
    let _ = writeln!(
        out,
        "| Outside radar range (t2) | {:.4} h |",
        time - t.exposure_h.0
    );
    let _ = writeln!(out, "| Makespan (last landing) | {:.2} h |", t.makespan_h.0);
    for (ty, n) in &t.airframes_used {
        let owned = sc.fleet_size(ty);
        let _ = writeln!(out, "| {ty} airframes flown | {n} of {owned} owned |");
    }

    turns(&mut out, plan);

    let (bounds, notes): (Vec<&String>, Vec<&String>) =
        plan.notes.iter().partition(|n| n.starts_with(BOUND_NOTE));
    if !bounds.is_empty() {
        let _ = writeln!(out, "\n## Lower bounds per sensor\n");
        let _ = writeln!(
            out,
            "No set of sorties from these bases can see every target with the sensor and fly less (proof: `src/plan/bounds.rs`); the gap is the plan's own sorties, in the scenario's plane, above that length.\n"
        );
        for n in bounds {
            let _ = writeln!(out, "- {n}");
        }
    }
    if !notes.is_empty() {
        let _ = writeln!(out, "\n## What bound the plan, and readings taken\n");
        for n in notes {
            let _ = writeln!(out, "- {n}");
        }
    }
    out
}

/// How the planner's notes on a sensor's lower bound begin (src/plan/notes.rs).
const BOUND_NOTE: &str = "lower bound, sensor ";

/// REJECTED: each mission that fails its pre-takeoff checks, and why.
fn failures(out: &mut String, checks: &Report) {
    let failing: Vec<_> = checks.failures().collect();
    let _ = writeln!(
        out,
        "## REJECTED: missions that fail the pre-takeoff checks\n\n\
         {} of {} missions fail; this plan is not flyable as it stands, and was kept only to be \
         looked at.\n",
        failing.len(),
        checks.missions.len()
    );
    for m in failing {
        let _ = writeln!(
            out,
            "- **{}** ({} {}): {}",
            m.sortie,
            m.airframe_type,
            m.airframe_id,
            m.reasons(checks.reserve_fraction).join("; ")
        );
    }
    let _ = writeln!(out);
}

/// The bank each airframe type's turns need: at its cruise speed (the speed its missions
/// fly) and turn radius, against its bank limit.
fn turns(out: &mut String, plan: &Plan) {
    let sc = &plan.scenario;
    let flying: Vec<_> = sc
        .airframes
        .iter()
        .filter(|a| plan.sorties.iter().any(|s| s.airframe_type == a.name))
        .collect();
    if flying.is_empty() {
        return;
    }
    let _ = writeln!(out, "\n## Turns: the bank each airframe type needs\n");
    let _ = writeln!(
        out,
        "| Airframe type | Speed (m/s) | Turn radius (m) | Bank needed | Load factor | Bank limit (max_bank_deg) | Tightest turn at the limit (m) | |"
    );
    let _ = writeln!(out, "|---|---:|---:|---:|---:|---:|---:|---|");
    for a in flying {
        let need = bank::bank_for_turn(a.turn_radius, a.speed);
        let verdict = if need.angle <= a.max_bank {
            "within the limit"
        } else if sc.options.strict {
            "**beyond the limit**: refused (strict = true)"
        } else {
            "**beyond the limit**: the airframe cannot fly these turns"
        };
        let _ = writeln!(
            out,
            "| {} | {:.1} | {} | {:.1}° | {:.1} g | {}° | {:.0} | {verdict} |",
            a.name,
            a.speed.to_metres_per_second(),
            a.turn_radius.0,
            need.angle.0,
            need.load_factor,
            a.max_bank.0,
            bank::min_turn_radius(a.speed, a.max_bank).0
        );
    }
}

/// Table 6: the relay sorties, in the paper's layout (base, relay, mileage outside and inside
/// radar range, flight time), with what each covers and the lower bound.
fn relays(out: &mut String, plan: &Plan) {
    let Some(r) = &plan.relays else { return };
    let radars: Vec<_> = plan
        .scenario
        .groups
        .iter()
        .map(|g| g.radar.clone())
        .collect();
    let _ = writeln!(out, "\n## Table 6. Communication relays\n");
    let _ = writeln!(
        out,
        "| Take-off base | Relay | Mileage (km) | External flight mileage (km) | Internal flight mileage (km) | Flight time (h) | Endurance margin (h) | Take-off (h) | Landing (h) | Take-off–landing (UTC) | Covers (sortie, from–to h) |"
    );
    let _ = writeln!(out, "|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|");
    let (mut all_km, mut all_h) = (0.0, 0.0);
    for s in plan.sorties.iter().filter(|s| s.role == Role::Relay) {
        let (km, h, margin) = flown(s);
        all_km += mileage(s);
        all_h += h;
        let inside = crate::plan::exposure::inside_length(&s.path_km, &radars).0;
        let covers: Vec<String> = s
            .covers
            .iter()
            .map(|c| format!("{} {:.2}–{:.2}", c.sortie, c.from_h.0, c.to_h.0))
            .collect();
        let _ = writeln!(
            out,
            "| {} | {} | {km} | {:.2} | {:.2} | {h:.4} | {margin} | {:.2} | {:.2} | {} | {} |",
            s.base,
            s.id,
            (s.length_km.0 - inside).max(0.0),
            inside,
            s.takeoff_h.0,
            s.landing_h.0,
            utc_span(plan, s),
            covers.join("; ")
        );
    }
    let _ = writeln!(
        out,
        "\n{FLOWN_NOTE} External flight mileage: the length of the relay's route outside every radar's detection radius; internal flight mileage: the length inside one (the paper's Table 6). Both are measured on the planner's model of the route (straight legs between its turn points, no Dubins arcs), so together they are a little less than the mileage flown.\n\n{}, {all_km:.3} km, {all_h:.4} h in all. Lower bound: {} — {}.",
        crate::words::of(r.airframes as usize, "relay airframe"),
        r.lower_bound,
        r.bound_reason
    );
    for d in &r.delays {
        let _ = writeln!(
            out,
            "\n{} takes off {:.2} h later than the allocation put it, so that fewer relays serve.",
            d.sortie, d.by_h.0
        );
    }
}

/// "P01-A01-A08-A02-P01": the base, the subgroups in the order the sortie first observes
/// them, the base.
fn flight_path(s: &Sortie, group_of: &HashMap<&str, &str>) -> String {
    let mut obs: Vec<_> = s.observations.iter().collect();
    obs.sort_by(|a, b| a.along_km.0.total_cmp(&b.along_km.0));
    let mut parts = vec![s.base.as_str()];
    for o in obs {
        if let Some(g) = group_of.get(o.target.as_str())
            && parts.last() != Some(g)
            && !parts[1..].contains(g)
        {
            parts.push(g);
        }
    }
    parts.push(s.base.as_str());
    parts.join("-")
}

/// What Table 5 and 6 say their mileage and flight time are.
const FLOWN_NOTE: &str = "Mileage and flight time are the mission as flown: its ground track on WGS84 with every Dubins arc, and the time that track, the climb and descent and the loiters take at cruise speed (what `sortie validate` prints).";

/// A sortie's mileage (to the metre), flight time and endurance margin as its mission flies
/// them, or the planner's model when the mission was not built.
fn flown(s: &crate::plan::Sortie) -> (String, f64, String) {
    match &s.flown {
        Some(f) => (
            format!("{:.3}", f.length_km.0),
            f.time_h.0,
            format!("{:.3}", f.margin_h.0),
        ),
        None => (format!("{:.2}", s.length_km.0), s.time_h.0, "—".into()),
    }
}

/// The mileage [`flown`] prints, as a number.
fn mileage(s: &crate::plan::Sortie) -> f64 {
    s.flown.as_ref().map_or(s.length_km, |f| f.length_km).0
}

/// "06:00–13:19" (UTC), or "—" for a plan with no start.
fn utc_span(plan: &Plan, s: &Sortie) -> String {
    match plan.start_utc {
        Some(start) => format!(
            "{}–{}",
            super::clock::time_of_day(start, s.takeoff_h),
            super::clock::time_of_day(start, s.landing_h)
        ),
        None => "—".into(),
    }
}
