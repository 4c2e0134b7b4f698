//! `report.md`: a plan for people, in the paper's layout — Table 4 (target groups and their
//! subgroups) and Table 5 (sorties: airframe, base, sensor, flight path, mileage, time), with
//! take-off and landing times, exposure, totals, and a line on every constraint that bound
//! the plan. Every figure here is also in `plan.json`; this module only formats.

use crate::plan::{Plan, Sortie};
use crate::scenario::Role;
use std::collections::HashMap;
use std::fmt::Write;

/// The report of a plan, as Markdown.
pub fn render(plan: &Plan) -> String {
    let mut out = String::new();
    let sc = &plan.scenario;
    let _ = writeln!(out, "# Mission plan: {}\n", sc.name);
    let _ = writeln!(
        out,
        "Seed {}. {} targets in {} subgroups, {} target groups, {} sorties on {} airframes.\n",
        plan.seed,
        sc.target_count(),
        sc.groups.len(),
        plan.clusters.len(),
        plan.sorties.len(),
        plan.totals.airframes_used.values().sum::<u32>()
    );

    let _ = writeln!(out, "## Table 4. Target groups\n");
    let _ = writeln!(
        out,
        "| Target group | Target sub-group (in route order) | Targets |"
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
        "| Airframe | Take-off base | Role | Sensor | Flight path | Mileage (km) | Flight time (h) | Take-off (h) | Landing (h) | In radar range t1 (h) | Outside t2 (h) | Observations |"
    );
    let _ = writeln!(
        out,
        "|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|"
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
    for s in &plan.sorties {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {:.2} | {:.4} | {:.2} | {:.2} | {:.4} | {:.4} | {} |",
            s.airframe_id,
            s.base,
            match s.role {
                Role::Recon => "recon",
                Role::Relay => "relay",
            },
            s.sensor.as_deref().unwrap_or("—"),
            flight_path(s, &group_of),
            s.length_km.0,
            s.time_h.0,
            s.takeoff_h.0,
            s.landing_h.0,
            s.exposure_h.0,
            s.time_h.0 - s.exposure_h.0,
            s.observations.len()
        );
    }
    let t = &plan.totals;
    let _ = writeln!(out, "\n## Totals\n");
    let _ = writeln!(out, "| | |\n|---|---:|");
    let _ = writeln!(out, "| Distance flown | {:.2} km |", t.distance_km.0);
    let _ = writeln!(
        out,
        "| Flight time (Eq. 11, t1 + t2) | {:.4} h |",
        t.flight_time_h.0
    );
    let _ = writeln!(out, "| Inside radar range (t1) | {:.4} h |", t.exposure_h.0);
    let _ = writeln!(out, "| Outside radar range (t2) | {:.4} h |", t.outside_h.0);
    let _ = writeln!(out, "| Makespan (last landing) | {:.2} h |", t.makespan_h.0);
    for (ty, n) in &t.airframes_used {
        let owned = sc.fleet_size(ty);
        let _ = writeln!(out, "| {ty} airframes flown | {n} of {owned} owned |");
    }

    if !plan.notes.is_empty() {
        let _ = writeln!(out, "\n## What bound the plan, and readings taken\n");
        for n in &plan.notes {
            let _ = writeln!(out, "- {n}");
        }
    }
    out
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
