//! Reproduction mode (`sortie plan --paper`): the paper as written, for comparison.
//!
//! What it does, following Section 4:
//! - the clusters of Table 4 (A = A01, A08, A02; B = A09, A03, A10, A04; C = A05, A06, A07),
//!   not the single-linkage result (which chains on these points);
//! - the bases of Table 5 (P01 for A and B, P06 for C);
//! - the global route through the radar points (subgroups as points), by the route engine,
//!   so its external mileage is comparable to the paper's (928.70, 756.80, 737.46 km);
//! - entries, exits and local routes as in the planner, and **one route shared by S-1 and
//!   S-2**: the S-1 route (imaging legs, which also pass within S-2 range of every target),
//!   flown by two airframes, as the paper's Section 4.2 does;
//! - capacity **not** enforced: every sortie takes off at 0 h on its own airframe, so P01 has
//!   four FY-1 in the air (it owns two) and P06 two (it owns none), exactly as Table 5; the
//!   report says so. Endurance is reported, not enforced.

use super::{Cluster, Ctx, PlanError, Progress, Sortie, cluster, exposure, sensors};
use crate::scenario::SensorKind;
use crate::units::Hours;
use std::collections::BTreeMap;

/// Table 4 and the bases of Table 5.
pub const TABLE4: [(&str, &[&str], &str); 3] = [
    ("A", &["A01", "A08", "A02"], "P01"),
    ("B", &["A09", "A03", "A10", "A04"], "P01"),
    ("C", &["A05", "A06", "A07"], "P06"),
];

/// The paper's external mileage per route (Table 6's "external" for C; README cross-check).
pub const PAPER_EXTERNAL_KM: [f64; 3] = [928.70, 756.80, 737.46];

pub(crate) fn plan(
    ctx: &Ctx,
    progress: &(dyn Fn(Progress) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<super::Plan, PlanError> {
    let sc = ctx.sc;
    let find_group = |name: &str| {
        ctx.groups
            .iter()
            .position(|&g| sc.groups[g].name == name)
            .ok_or_else(|| {
                PlanError::Paper(format!(
                    "the paper's Table 4 needs target group {name}, which this scenario lacks (or it has no targets)"
                ))
            })
    };
    let recon_type = sc
        .airframes
        .iter()
        .position(|a| a.role == crate::scenario::Role::Recon)
        .ok_or(PlanError::NoRecon)?;
    let side_looking = ctx
        .sensors
        .iter()
        .position(|&s| matches!(sc.sensors[s].kind, SensorKind::SideLooking { .. }))
        .ok_or_else(|| {
            PlanError::Paper(
                "the shared route is the S-1 route; no side-looking sensor is required".into(),
            )
        })?;
    progress(Progress::Stage {
        name: "paper routes".into(),
        total: TABLE4.len(),
    });
    let frame = sc.frame();
    let local_cache = std::sync::Mutex::new(std::collections::HashMap::new());
    let local = ctx.local_solver(&ctx.params, &local_cache, stop);
    let mut sorties: Vec<Sortie> = Vec::new();
    let mut clusters = Vec::new();
    let mut next_airframe: BTreeMap<usize, u32> = BTreeMap::new();
    let mut notes = vec![
        "reproduction mode (--paper): Table 4's clusters, Table 5's bases, global routes through the radar \
         points, one route shared by S-1 and S-2, capacity not enforced"
            .to_string(),
    ];
    let mut external = BTreeMap::new();
    for (ci, (name, members, base_name)) in TABLE4.iter().enumerate() {
        let members: Vec<usize> = members
            .iter()
            .map(|m| find_group(m))
            .collect::<Result<_, _>>()?;
        let b = sc
            .bases
            .iter()
            .position(|x| x.name == *base_name)
            .ok_or_else(|| {
                PlanError::Paper(format!("the paper's Table 5 needs base {base_name}"))
            })?;
        let base = sc.bases[b].position;
        let order = ctx.cluster_order(b, &members, &ctx.params, &local, stop);
        let shared = ctx.sensor_routes_as_ordered(base, &order)[side_looking].clone();
        progress(Progress::Routes { done: ci + 1 });
        let route_name: Vec<&str> = std::iter::once(*base_name)
            .chain(
                order
                    .subgroups
                    .iter()
                    .map(|&g| sc.groups[ctx.groups[g]].name.as_str()),
            )
            .chain(std::iter::once(*base_name))
            .collect();
        let length = exposure::path_length(&shared.path);
        notes.push(format!(
            "paper route {}: {:.2} km through the radar points (paper: {:.2} km), {:.2} km flown with the \
             targets (paper's Table 5: {} km)",
            route_name.join("-"),
            order.external_km,
            PAPER_EXTERNAL_KM[ci],
            length.0,
            ["1101.16", "915.05", "865.92"][ci]
        ));
        for &s in &ctx.sensors {
            let sensor = &sc.sensors[s];
            let observations = match &sensor.kind {
                SensorKind::SideLooking { .. } => shared.observations.clone(),
                SensorKind::Optical { range } => order
                    .targets
                    .iter()
                    .filter_map(|&(g, t)| {
                        let target = &sc.groups[ctx.groups[g]].targets[t];
                        sensors::first_within(&shared.path, target.position, *range).map(
                            |(at, along)| super::Observation {
                                target: target.name.clone(),
                                sensor: sensor.name.clone(),
                                at_km: at,
                                along_km: along,
                            },
                        )
                    })
                    .collect(),
            };
            let route = sensors::SensorRoute {
                path: shared.path.clone(),
                observations,
            };
            let no = next_airframe.entry(b).or_insert(0);
            *no += 1;
            sorties.push(ctx.sortie(
                b,
                recon_type,
                *no,
                1,
                &sensor.name,
                &route,
                Hours(0.0),
                &frame,
            ));
            *external.entry(sensor.name.clone()).or_insert(0.0) += order.external_km;
        }
        clusters.push(Cluster {
            name: name.to_string(),
            subgroups: order
                .subgroups
                .iter()
                .map(|&g| sc.groups[ctx.groups[g]].name.clone())
                .collect(),
        });
    }
    // Where the paper's single linkage would have put the subgroups, for the record.
    let points: Vec<Vec<crate::units::Point2>> = ctx.reps.iter().map(|p| vec![*p]).collect();
    let d = cluster::Dendrogram::new(&points);
    let k3: Vec<String> = d
        .cut(3)
        .iter()
        .map(|c| {
            format!(
                "{{{}}}",
                c.iter()
                    .map(|&g| sc.groups[ctx.groups[g]].name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    notes.push(format!(
        "clusters: Table 4 as published; single linkage (Eq. 12) on the radar points with K = 3 gives {} instead",
        k3.join(", ")
    ));
    let usable = ctx.usable(recon_type);
    if let Some(worst) = sorties
        .iter()
        .max_by(|a, b| a.time_h.0.total_cmp(&b.time_h.0))
        && ctx.needed(recon_type, worst.time_h).0 > usable.0
    {
        notes.push(format!(
            "endurance (Eq. 10) NOT MET: {} flies {:.2} h, {:.2} h usable",
            worst.id, worst.time_h.0, usable.0
        ));
    }
    progress(Progress::Step {
        name: "relays".into(),
    });
    let relays = ctx.add_relays(&mut sorties, &mut notes, stop)?;
    notes.extend(ctx.binding_notes(&sorties));
    let recon: Vec<_> = sorties
        .iter()
        .filter(|s| s.role == crate::scenario::Role::Recon)
        .cloned()
        .collect();
    notes.extend(ctx.bounds(&recon, &external, progress, stop));
    Ok(super::finish(ctx, sorties, clusters, notes, relays))
}

/// On the paper's own scenario, how this plan compares with the paper's Table 5, and where
/// Table 5 breaks its own constraints. Empty for other scenarios.
pub(crate) fn comparison(ctx: &Ctx, sorties: &[Sortie]) -> Vec<String> {
    let sc = ctx.sc;
    let is_paper = TABLE4.iter().all(|(_, groups, base)| {
        groups.iter().all(|g| sc.group(g).is_some()) && sc.base(base).is_some()
    });
    if !is_paper {
        return vec![];
    }
    let recon = sc
        .airframes
        .iter()
        .find(|a| a.role == crate::scenario::Role::Recon)
        .map(|a| a.name.clone())
        .unwrap_or_default();
    let owned = |b: &str| sc.base(b).map_or(0, |b| b.owns(&recon));
    let km: f64 = sorties.iter().map(|s| s.length_km.0).sum();
    let h: f64 = sorties.iter().map(|s| s.time_h.0).sum();
    vec![format!(
        "the paper's Table 5 flies 6 {recon} sorties, 5764.26 km, 28.82 h, all at once: 4 from P01, which owns {}, and 2 \
         from P06, which owns {} — it breaks its own Eq. 9. This plan keeps every base within what it owns and flies \
         {}, {km:.2} km, {h:.2} h ({:+.1} % distance)",
        owned("P01"),
        owned("P06"),
        crate::words::of(sorties.len(), "sortie"),
        (km / 5764.26 - 1.0) * 100.0
    )]
}
