//! Synthetic scenarios of any size, for benchmarks and scale tests (`sortie scenario generate`).
//!
//! The layout imitates the paper's battlefield at scale, as a front: target groups on a
//! jittered grid 40 km apart, at most six rows deep, starting 100 km north of the bases, each
//! defended by a 70 km radar at its centre, with its targets inside 12 km of the radar and at
//! least 2 km apart (as in the paper's data); bases spread evenly along the southern side,
//! outside radar range, so that every group is within reach of some base whatever the size;
//! reconnaissance and relay airframes dealt round-robin to the bases (by default two relays per
//! reconnaissance airframe: FY-1s working far apart each need their own FY-2, and a relay
//! that covers a long work window needs relief, so fewer make most large scenarios
//! infeasible for relays). Airframes
//! and sensors are the paper's (FY-1, FY-2, S-1, S-2). Seeded: the same parameters give the same
//! scenario.

use super::model::{
    AirframeType, Base, Options, Origin, Radar, Role, Scenario, Sensor, SensorKind, Side, Target,
    TargetGroup,
};
use crate::units::{Km, LatLon, Metres, Point2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::fmt::Write;

const GROUP_SPACING_KM: f64 = 40.0;
const GROUP_RADIUS_KM: f64 = 12.0;
const MIN_TARGET_GAP_KM: f64 = 2.0;
const MAX_ROWS: usize = 6;
const FRONT_KM: f64 = 100.0;
/// The most groups a front of [`MAX_ROWS`] rows holds within the loader's 5 000 km of the
/// origin (its south-west corner): 112 columns, 4 480 km wide.
const MAX_GROUPS: usize = MAX_ROWS * 112;

#[derive(Clone, Debug, PartialEq)]
pub struct GenerateParams {
    pub targets: usize,
    pub groups: usize,
    pub bases: usize,
    /// Reconnaissance airframes (FY-1) in all.
    pub airframes: usize,
    /// Relay airframes (FY-2) in all.
    pub relays: usize,
    pub seed: u64,
}

impl GenerateParams {
    /// Paper-like defaults for a number of targets: about 7 targets a group, a base per 4
    /// airframes, an airframe per 50 targets (at least 8).
    pub fn for_targets(targets: usize, seed: u64) -> Self {
        // Past the widest front the plane holds, groups grow instead of the front.
        let groups = targets.div_ceil(7).clamp(1, MAX_GROUPS);
        let airframes = (targets / 50).max(8);
        GenerateParams {
            targets,
            groups,
            bases: airframes.div_ceil(4).max(1),
            airframes,
            relays: 2 * airframes,
            seed,
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GenerateError {
    #[error("{0} must be at least 1")]
    Zero(&'static str),
    #[error("{groups} groups need at least {groups} targets, got {targets}")]
    TooFewTargets { groups: usize, targets: usize },
    #[error(
        "{groups} groups make a front {width_km:.0} km wide, and positions must lie within 5000 km of the origin: give at most {max} groups (--groups), with up to 81 targets each"
    )]
    TooWide {
        groups: usize,
        width_km: f64,
        max: usize,
    },
    #[error("{per_group} targets per group cannot be {gap} km apart within {radius} km")]
    Crowded {
        per_group: usize,
        gap: f64,
        radius: f64,
    },
}

/// A scenario with the given sizes.
pub fn generate(p: &GenerateParams) -> Result<Scenario, GenerateError> {
    for (v, name) in [
        (p.targets, "targets"),
        (p.groups, "groups"),
        (p.bases, "bases"),
        (p.airframes, "airframes"),
    ] {
        if v == 0 {
            return Err(GenerateError::Zero(name));
        }
    }
    if p.targets < p.groups {
        return Err(GenerateError::TooFewTargets {
            groups: p.groups,
            targets: p.targets,
        });
    }
    let per_group_max = p.targets.div_ceil(p.groups);
    // Packing bound: discs of radius gap/2 inside a disc of radius R + gap/2, at ~0.8 density.
    let cap =
        0.8 * ((GROUP_RADIUS_KM + MIN_TARGET_GAP_KM / 2.0) / (MIN_TARGET_GAP_KM / 2.0)).powi(2);
    if per_group_max as f64 > cap * 0.6 {
        return Err(GenerateError::Crowded {
            per_group: per_group_max,
            gap: MIN_TARGET_GAP_KM,
            radius: GROUP_RADIUS_KM,
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let rows = ((p.groups as f64).sqrt().ceil() as usize).clamp(1, MAX_ROWS);
    let cols = p.groups.div_ceil(rows);
    let width = cols as f64 * GROUP_SPACING_KM;
    // A scenario that `check` would refuse is no scenario to write.
    if p.groups > MAX_GROUPS {
        return Err(GenerateError::TooWide {
            groups: p.groups,
            width_km: width,
            max: MAX_GROUPS,
        });
    }
    let gw = digits(p.groups);
    let tw = digits(per_group_max);
    let mut groups = Vec::with_capacity(p.groups);
    for g in 0..p.groups {
        let (c, r) = (g % cols, g / cols);
        let jitter = GROUP_SPACING_KM * 0.2;
        let centre = Point2::new(
            (c as f64 + 0.5) * GROUP_SPACING_KM + rng.random_range(-jitter..jitter),
            FRONT_KM + (r as f64 + 0.5) * GROUP_SPACING_KM + rng.random_range(-jitter..jitter),
        );
        let n = p.targets / p.groups + usize::from(g < p.targets % p.groups);
        let name = format!("A{:0gw$}", g + 1);
        let mut pts: Vec<Point2> = Vec::with_capacity(n);
        let mut tries = 0;
        while pts.len() < n {
            tries += 1;
            let (rad, ang) = (
                GROUP_RADIUS_KM * rng.random::<f64>().sqrt(),
                rng.random::<f64>() * std::f64::consts::TAU,
            );
            let q = Point2::new(centre.x + rad * ang.cos(), centre.y + rad * ang.sin());
            if tries > 100_000 || pts.iter().all(|o| o.distance(q).0 >= MIN_TARGET_GAP_KM) {
                pts.push(q);
            }
        }
        groups.push(TargetGroup {
            targets: pts
                .into_iter()
                .enumerate()
                .map(|(i, position)| Target {
                    name: format!("{name}{:0tw$}", i + 1),
                    position: round(position),
                })
                .collect(),
            name,
            radar: Radar {
                position: round(centre),
                radius: Km(70.0),
            },
        });
    }
    let bw = digits(p.bases).max(2);
    let bases = (0..p.bases)
        .map(|b| {
            let cw = width / p.bases as f64;
            let mut fleet = BTreeMap::new();
            let recon = p.airframes / p.bases + usize::from(b < p.airframes % p.bases);
            if recon > 0 {
                fleet.insert("FY-1".to_string(), recon as u32);
            }
            let relays = p.relays / p.bases + usize::from(b < p.relays % p.bases);
            if relays > 0 {
                fleet.insert("FY-2".to_string(), relays as u32);
            }
            Base {
                name: format!("P{:0bw$}", b + 1),
                position: round(Point2::new(
                    (b as f64 + 0.5 + rng.random_range(-0.2..0.2)) * cw,
                    rng.random_range(-10.0..10.0),
                )),
                fleet,
            }
        })
        .collect();
    Ok(Scenario {
        name: format!("generated-{}-targets", p.targets),
        description: format!(
            "Synthetic: {} targets in {} groups, {} bases, {} FY-1, seed {}",
            p.targets, p.groups, p.bases, p.airframes, p.seed
        ),
        origin: Origin {
            position: LatLon::new(-35.363262, 149.165237),
            alt: Metres(584.0),
        },
        airframes: vec![AirframeType::paper_fy1(), AirframeType::paper_fy2()],
        sensors: vec![Sensor::paper_s1(), Sensor::paper_s2()],
        required_sensors: vec!["S-1".into(), "S-2".into()],
        bases,
        groups,
        options: Options {
            seed: p.seed,
            ..Options::default()
        },
        start: None,
    })
}

/// The scenario as a TOML file in the format of `docs/scenario.md` (local-plane positions).
pub fn to_toml(sc: &Scenario) -> String {
    let mut s = String::new();
    let q = |t: &str| format!("{t:?}");
    let _ = writeln!(s, "name = {}", q(&sc.name));
    let _ = writeln!(s, "description = {}\n", q(&sc.description));
    let _ = writeln!(
        s,
        "[origin]\nlat_deg = {}\nlon_deg = {}\nalt_m = {}\n",
        sc.origin.position.lat_deg, sc.origin.position.lon_deg, sc.origin.alt.0
    );
    let _ = writeln!(
        s,
        "[options]\nseed = {}\nturnaround_h = {}\nreserve_fraction = {}\nrelay_coverage = {}\nstrict = {}\n",
        sc.options.seed,
        sc.options.turnaround.0,
        sc.options.reserve_fraction,
        q(match sc.options.relay_coverage {
            super::RelayCoverage::InRadar => "in-radar",
            super::RelayCoverage::Always => "always",
        }),
        sc.options.strict
    );
    for a in &sc.airframes {
        let _ = writeln!(
            s,
            "[[airframes]]\nname = {}\nrole = {}\nspeed_kmh = {}\nendurance_h = {}\naltitude_m = {}\nturn_radius_m = {}\nmax_bank_deg = {}",
            q(&a.name),
            q(match a.role {
                Role::Recon => "recon",
                Role::Relay => "relay",
            }),
            a.speed.0,
            a.endurance.0,
            a.altitude.0,
            a.turn_radius.0,
            a.max_bank.0
        );
        if let Some(r) = a.relay_range {
            let _ = writeln!(s, "relay_range_km = {}", r.0);
        }
        s.push('\n');
    }
    for sensor in &sc.sensors {
        let _ = writeln!(s, "[[sensors]]\nname = {}", q(&sensor.name));
        match &sensor.kind {
            SensorKind::SideLooking { side, swath } => {
                let side = match side {
                    Side::Left => "left",
                    Side::Right => "right",
                };
                let _ = writeln!(
                    s,
                    "kind = \"side-looking\"\nside = {}\nswath_km = {}\n",
                    q(side),
                    swath.0
                );
            }
            SensorKind::Optical { range } => {
                let _ = writeln!(s, "kind = \"optical\"\nrange_km = {}\n", range.0);
            }
        }
    }
    let req: Vec<String> = sc.required_sensors.iter().map(|r| q(r)).collect();
    let _ = writeln!(s, "[requirements]\nobserve_with = [{}]\n", req.join(", "));
    for b in &sc.bases {
        let fleet: Vec<String> = b
            .fleet
            .iter()
            .map(|(k, v)| format!("{} = {v}", q(k)))
            .collect();
        let _ = writeln!(
            s,
            "[[bases]]\nname = {}\nx_km = {}\ny_km = {}\nfleet = {{ {} }}\n",
            q(&b.name),
            b.position.x,
            b.position.y,
            fleet.join(", ")
        );
    }
    for g in &sc.groups {
        let _ = writeln!(
            s,
            "[[groups]]\nname = {}\nradar = {{ x_km = {}, y_km = {}, radius_km = {} }}\ntargets = [",
            q(&g.name),
            g.radar.position.x,
            g.radar.position.y,
            g.radar.radius.0
        );
        for t in &g.targets {
            let _ = writeln!(
                s,
                "  {{ name = {}, x_km = {}, y_km = {} }},",
                q(&t.name),
                t.position.x,
                t.position.y
            );
        }
        s.push_str("]\n\n");
    }
    s
}

fn digits(n: usize) -> usize {
    n.to_string().len()
}

/// Positions to 10 m, so that files stay readable and round-trip exactly.
fn round(p: Point2) -> Point2 {
    Point2::new((p.x * 100.0).round() / 100.0, (p.y * 100.0).round() / 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_spacing_and_determinism() {
        let p = GenerateParams {
            targets: 100,
            groups: 12,
            bases: 3,
            airframes: 7,
            relays: 5,
            seed: 5,
        };
        let a = generate(&p).expect("generates");
        assert_eq!(a.target_count(), 100);
        assert_eq!(a.groups.len(), 12);
        assert_eq!(a.bases.len(), 3);
        assert_eq!(a.fleet_size("FY-1"), 7);
        assert_eq!(a.fleet_size("FY-2"), 5);
        for g in &a.groups {
            for (i, t) in g.targets.iter().enumerate() {
                assert!(t.position.distance(g.radar.position).0 <= GROUP_RADIUS_KM + 0.01);
                for u in &g.targets[i + 1..] {
                    assert!(t.position.distance(u.position).0 >= MIN_TARGET_GAP_KM - 0.02);
                }
            }
        }
        assert_eq!(generate(&p), Ok(a.clone()));
        assert_ne!(generate(&GenerateParams { seed: 6, ..p }), Ok(a));
    }

    #[test]
    fn the_toml_loads_back_to_the_same_scenario() {
        let sc = generate(&GenerateParams::for_targets(60, 3)).expect("generates");
        let text = to_toml(&sc);
        let back = crate::scenario::parse(&text, std::path::Path::new("generated.toml"))
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(back.groups, sc.groups);
        assert_eq!(back.bases, sc.bases);
        assert_eq!(back.airframes, sc.airframes);
        assert_eq!(back.sensors, sc.sensors);
        assert_eq!(back.required_sensors, sc.required_sensors);
        assert_eq!(back.options, sc.options);
    }

    #[test]
    fn impossible_sizes_are_refused() {
        let p = GenerateParams::for_targets(10, 1);
        assert!(matches!(
            generate(&GenerateParams {
                groups: 20,
                ..p.clone()
            }),
            Err(GenerateError::TooFewTargets { .. })
        ));
        assert!(matches!(
            generate(&GenerateParams {
                groups: 1,
                targets: 500,
                ..p
            }),
            Err(GenerateError::Crowded { .. })
        ));
    }
}
