//! What a planner reads off `map.svg`, checked on the parsed document: the paper scenario, a
//! 200-target generated theatre, and a constructed fleet of 48 airframes.

use super::write;
use crate::flight::{FlightOptions, fly_plan};
use crate::plan::{Plan, PlanOptions, Sortie, Totals, plan};
use crate::scenario::generate::{GenerateParams, generate};
use crate::scenario::{Role, Scenario};
use crate::units::{Hours, Km, Point2};
use roxmltree::{Document, Node};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::OnceLock;

struct Drawn {
    plan: Plan,
    svg: String,
}

fn drawn(plan: Plan) -> Drawn {
    let flown = fly_plan(&plan, &FlightOptions::default()).expect("flies");
    let svg = write(&plan, &flown);
    Drawn { plan, svg }
}

fn planned(sc: &Scenario) -> Plan {
    plan(sc, &PlanOptions::default(), &|_| {}, &|| false).expect("plans")
}

fn paper() -> &'static Drawn {
    static D: OnceLock<Drawn> = OnceLock::new();
    D.get_or_init(|| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml");
        drawn(planned(
            &crate::scenario::load(&path).expect("paper scenario"),
        ))
    })
}

fn theatre_200() -> &'static Drawn {
    static D: OnceLock<Drawn> = OnceLock::new();
    D.get_or_init(|| {
        drawn(planned(
            &generate(&GenerateParams::for_targets(200, 1)).expect("generates"),
        ))
    })
}

/// 36 reconnaissance and 12 relay airframes, each flying once out to a group and back, and the
/// first of them flying a second sortie.
fn fleet_48() -> &'static Drawn {
    static D: OnceLock<Drawn> = OnceLock::new();
    D.get_or_init(|| {
        let sc = generate(&GenerateParams {
            targets: 60,
            groups: 8,
            bases: 6,
            airframes: 36,
            relays: 12,
            seed: 3,
        })
        .expect("generates");
        let frame = sc.frame();
        let mut sorties = Vec::new();
        let mut k = 0;
        for b in &sc.bases {
            for (ty, n) in &b.fleet {
                for i in 1..=*n {
                    let g = &sc.groups[k % sc.groups.len()];
                    let relay = ty == "FY-2";
                    let out = Point2::new(
                        g.radar.position.x + (k % 5) as f64,
                        g.radar.position.y + (k % 7) as f64,
                    );
                    let airframe_id = format!("{}-{ty}-{i}", b.name);
                    let trips = if k == 0 { 2 } else { 1 };
                    for trip in 1..=trips {
                        let path_km = vec![b.position, out, b.position];
                        sorties.push(Sortie {
                            id: format!("{airframe_id}-{}{trip}", if relay { "R" } else { "S" }),
                            airframe_type: ty.clone(),
                            airframe_id: airframe_id.clone(),
                            base: b.name.clone(),
                            role: if relay { Role::Relay } else { Role::Recon },
                            sensor: (!relay).then(|| "S-2".to_string()),
                            takeoff_h: Hours(0.0),
                            landing_h: Hours(1.0),
                            path_latlon: path_km.iter().map(|&p| frame.to_latlon(p)).collect(),
                            length_km: Km(2.0 * b.position.distance(out).0),
                            path_km,
                            times_h: None,
                            observations: Vec::new(),
                            time_h: Hours(1.0),
                            exposure_h: Hours(0.0),
                            covers: Vec::new(),
                            flown: None,
                        });
                    }
                    k += 1;
                }
            }
        }
        drawn(Plan {
            schema: crate::plan::PLAN_SCHEMA.to_string(),
            seed: 1,
            scenario: sc,
            clusters: Vec::new(),
            sorties,
            totals: Totals::default(),
            notes: Vec::new(),
            relays: None,
            start_utc: None,
        })
    })
}

/// A graticule line as drawn: parallel or not, its degrees, its points.
type GratLine = (bool, f64, Vec<(f64, f64)>);

fn doc(svg: &str) -> Document<'_> {
    Document::parse(svg).expect("map.svg is well-formed XML")
}

fn has_class(n: &Node, c: &str) -> bool {
    n.attribute("class")
        .is_some_and(|v| v.split_whitespace().any(|x| x == c))
}

fn num(n: &Node, a: &str) -> f64 {
    n.attribute(a)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{a} on {n:?}"))
}

fn text_of<'a>(n: &Node<'a, 'a>) -> String {
    n.descendants()
        .filter(|d| d.is_text())
        .filter_map(|d| d.text())
        .collect()
}

/// The points of a `points` or `d` attribute (only M and L commands are written).
fn points(n: &Node) -> Vec<(f64, f64)> {
    let raw = n.attribute("points").or(n.attribute("d")).unwrap_or("");
    raw.replace(['M', 'L'], " ")
        .split_whitespace()
        .filter_map(|p| {
            let (x, y) = p.split_once(',')?;
            Some((x.parse().ok()?, y.parse().ok()?))
        })
        .collect()
}

fn group<'a>(d: &'a Document<'a>, class: &str) -> Vec<Node<'a, 'a>> {
    d.descendants()
        .filter(|n| n.has_tag_name("g") && has_class(n, class))
        .collect()
}

#[test]
fn relay_routes_lie_under_every_reconnaissance_route_thinner_and_dashed() {
    for d in [paper(), theatre_200()] {
        let doc = doc(&d.svg);
        let mut layers = group(&doc, "map");
        layers.extend(group(&doc, "panel"));
        assert!(layers.len() > 1, "a map and panels");
        let mut relays_seen = 0;
        for layer in layers {
            let routes: Vec<Node> = layer
                .descendants()
                .filter(|n| has_class(n, "route") || has_class(n, "climb-out"))
                .collect();
            let last_relay = routes.iter().rposition(|n| has_class(n, "relay"));
            let first_recon = routes.iter().position(|n| has_class(n, "recon"));
            if let (Some(r), Some(c)) = (last_relay, first_recon) {
                assert!(r < c, "a relay drawn over a reconnaissance route");
            }
            for n in &routes {
                let w = num(n, "stroke-width");
                if has_class(n, "relay") {
                    relays_seen += 1;
                    assert!(n.attribute("stroke-dasharray").is_some());
                    assert!(w < 1.8, "relay {w} px wide");
                } else if has_class(n, "route") {
                    assert!(w >= 1.8);
                }
            }
        }
        let relay_sorties = d.plan.sorties.iter().filter(|s| s.role == Role::Relay);
        assert!(relays_seen >= relay_sorties.count().max(1));
    }
}

/// Every base, target group and sortie is labelled on the map or named in the legend's list
/// of labels left off; on the paper scenario there is room for all of them.
#[test]
fn bases_groups_and_sorties_are_labelled_or_listed() {
    for (d, all_on_map) in [(paper(), true), (theatre_200(), false)] {
        let doc = doc(&d.svg);
        let label = |kind: &str| -> BTreeSet<String> {
            doc.descendants()
                .filter(|n| has_class(n, "label") && has_class(n, kind))
                .map(|n| text_of(&n))
                .collect()
        };
        let notes: Vec<String> = doc
            .descendants()
            .filter(|n| has_class(n, "legend-note"))
            .skip(1)
            .map(|n| text_of(&n))
            .collect();
        let listed: BTreeSet<&str> = notes.iter().flat_map(|l| l.split(", ")).collect();
        let sc = &d.plan.scenario;
        for (kind, names) in [
            (
                "base",
                sc.bases.iter().map(|b| b.name.clone()).collect::<Vec<_>>(),
            ),
            ("group", sc.groups.iter().map(|g| g.name.clone()).collect()),
            (
                "sortie",
                d.plan.sorties.iter().map(|s| s.id.clone()).collect(),
            ),
        ] {
            let on_map = label(kind);
            for n in names {
                let listed = listed.contains(format!("{kind} {n}").as_str());
                assert!(
                    on_map.contains(&n) != listed,
                    "{kind} {n}: on the map {}, in the legend's list {listed}",
                    on_map.contains(&n)
                );
                if all_on_map {
                    assert!(on_map.contains(&n), "{kind} {n} has room on the paper map");
                }
            }
        }
        // Most of a large theatre's labels do find room.
        assert!(label("group").len() * 10 >= sc.groups.len() * 7);
    }
}

#[test]
fn labels_do_not_overlap_one_another() {
    for d in [paper(), theatre_200(), fleet_48()] {
        let doc = doc(&d.svg);
        let boxes: Vec<(String, [f64; 4])> = doc
            .descendants()
            .filter(|n| has_class(n, "label"))
            .filter_map(|n| {
                let r = n.children().find(|c| c.has_tag_name("rect"))?;
                let (x, y) = (num(&r, "x"), num(&r, "y"));
                Some((
                    text_of(&n),
                    [x, y, x + num(&r, "width"), y + num(&r, "height")],
                ))
            })
            .collect();
        assert!(boxes.len() > 5);
        for (i, (a, ra)) in boxes.iter().enumerate() {
            for (b, rb) in &boxes[..i] {
                let overlap = ra[0] < rb[2] - 0.1
                    && rb[0] < ra[2] - 0.1
                    && ra[1] < rb[3] - 0.1
                    && rb[1] < ra[3] - 0.1;
                assert!(!overlap, "labels {a} and {b} overlap");
            }
        }
    }
}

/// Parallels and meridians are labelled, evenly spaced, and where they should be: each base
/// lies between the lines either side of its latitude and of its longitude.
#[test]
fn the_graticule_is_labelled_and_in_the_right_place() {
    for d in [paper(), theatre_200()] {
        let doc = doc(&d.svg);
        let g = group(&doc, "graticule");
        assert_eq!(g.len(), 1);
        let lines: Vec<GratLine> = g[0]
            .children()
            .filter(|n| n.has_tag_name("path"))
            .map(|n| (has_class(&n, "parallel"), num(&n, "data-deg"), points(&n)))
            .collect();
        let labels: BTreeMap<String, String> = doc
            .descendants()
            .filter(|n| has_class(n, "graticule-label"))
            .map(|n| {
                (
                    n.attribute("data-deg").unwrap_or("").to_string(),
                    text_of(&n),
                )
            })
            .collect();
        for parallel in [true, false] {
            let degs: Vec<f64> = lines
                .iter()
                .filter(|l| l.0 == parallel)
                .map(|l| l.1)
                .collect();
            assert!(degs.len() >= 2, "at least two lines of each kind");
            let step = degs[1] - degs[0];
            assert!(degs.windows(2).all(|w| ((w[1] - w[0]) - step).abs() < 1e-9));
            let labelled = degs
                .iter()
                .filter(|deg| labels.contains_key(&deg.to_string()))
                .count();
            assert!(labelled >= 2, "{labelled} of {} lines labelled", degs.len());
        }
        for text in labels.values() {
            let hemi = text.chars().last().unwrap_or(' ');
            assert!(text.contains('°') && "NSEW°".contains(hemi), "label {text}");
        }
        let frame = d.plan.scenario.frame();
        let bases: Vec<(f64, f64)> = doc
            .descendants()
            .filter(|n| has_class(n, "base") && n.has_tag_name("rect"))
            .filter(|n| n.ancestors().any(|a| has_class(&a, "map")))
            .map(|n| (num(&n, "x") + 5.0, num(&n, "y") + 5.0))
            .collect();
        assert_eq!(bases.len(), d.plan.scenario.bases.len());
        for (b, &(bx, by)) in d.plan.scenario.bases.iter().zip(&bases) {
            let ll = frame.to_latlon(b.position);
            for (parallel, deg, pts) in &lines {
                let near = pts.iter().min_by(|p, q| {
                    let (dp, dq) = if *parallel {
                        ((p.0 - bx).abs(), (q.0 - bx).abs())
                    } else {
                        ((p.1 - by).abs(), (q.1 - by).abs())
                    };
                    dp.total_cmp(&dq)
                });
                let Some(&(x, y)) = near else { continue };
                if *parallel {
                    // North up: a parallel north of the base is drawn above it.
                    assert_eq!(*deg > ll.lat_deg, y < by, "{} and {deg}°", b.name);
                } else {
                    assert_eq!(*deg > ll.lon_deg, x > bx, "{} and {deg}°", b.name);
                }
            }
        }
    }
}

#[test]
fn forty_eight_airframes_have_forty_eight_colours() {
    let d = fleet_48();
    let doc = doc(&d.svg);
    let mut colour_of: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for n in doc
        .descendants()
        .filter(|n| has_class(n, "route") && n.ancestors().any(|a| has_class(&a, "map")))
    {
        colour_of
            .entry(n.attribute("data-airframe").unwrap_or("").to_string())
            .or_default()
            .insert(n.attribute("stroke").unwrap_or("").to_string());
    }
    assert_eq!(colour_of.len(), 48);
    assert!(
        colour_of.values().all(|c| c.len() == 1),
        "one colour per airframe"
    );
    let distinct: BTreeSet<&String> = colour_of.values().flatten().collect();
    assert_eq!(distinct.len(), 48, "two airframes share a colour");
    // And the legend's swatches say the same: one per sortie, in its airframe's colour.
    let swatches: Vec<String> = doc
        .descendants()
        .filter(|n| has_class(n, "swatch"))
        .map(|n| n.attribute("stroke").unwrap_or("").to_string())
        .collect();
    assert_eq!(swatches.len(), d.plan.sorties.len());
    for (s, colour) in d.plan.sorties.iter().zip(&swatches) {
        assert!(colour_of[&s.airframe_id].contains(colour), "{}", s.id);
    }
}

/// The legend box ends a row below its last entry (it was three times taller than its
/// content), and a long legend goes into columns rather than past the map.
#[test]
fn the_legend_is_as_tall_as_its_entries() {
    for d in [paper(), theatre_200(), fleet_48()] {
        let doc = doc(&d.svg);
        let legend = group(&doc, "legend");
        assert_eq!(legend.len(), 1);
        let rect = legend[0]
            .children()
            .find(|n| has_class(n, "legend-box"))
            .expect("legend box");
        let (top, bottom) = (num(&rect, "y"), num(&rect, "y") + num(&rect, "height"));
        let texts: Vec<Node> = legend[0]
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .collect();
        let ys: Vec<f64> = texts.iter().map(|n| num(n, "y")).collect();
        let mut per_col: BTreeMap<&str, usize> = BTreeMap::new();
        for n in &texts {
            *per_col
                .entry(n.attribute("data-col").unwrap_or(""))
                .or_default() += 1;
        }
        let rows = per_col.values().copied().max().unwrap_or(0);
        let last = ys.iter().copied().fold(f64::MIN, f64::max);
        assert!(ys.iter().all(|&y| y > top && y < bottom));
        assert!(
            bottom - last < 18.0,
            "{:.0} px below the last entry",
            bottom - last
        );
        assert!((bottom - top - rows as f64 * 18.0).abs() < 20.0);
        let map = group(&doc, "map")[0]
            .children()
            .find(|n| n.has_tag_name("rect"))
            .expect("map frame");
        assert!(bottom <= num(&map, "y") + num(&map, "height") + 1.0);
        // A sortie is one entry.
        assert!(texts.len() > d.plan.sorties.len());
    }
}

/// On a large theatre every target group gets a zoomed panel: its targets crossed and named,
/// its own radar, and the routes of the sorties that observe it.
#[test]
fn a_large_theatre_has_a_zoomed_panel_per_target_group() {
    let d = theatre_200();
    let doc = doc(&d.svg);
    let panels = group(&doc, "panel");
    let sc = &d.plan.scenario;
    assert_eq!(panels.len(), sc.groups.len());
    for (p, g) in panels.iter().zip(&sc.groups) {
        assert_eq!(p.attribute("data-group"), Some(g.name.as_str()));
        let crosses = p.descendants().filter(|n| has_class(n, "target")).count();
        assert!(crosses >= g.targets.len(), "{}: {crosses} crosses", g.name);
        let names: BTreeSet<String> = p
            .descendants()
            .filter(|n| has_class(n, "target-name"))
            .map(|n| text_of(&n))
            .collect();
        let own = g.targets.iter().filter(|t| names.contains(&t.name)).count();
        assert!(
            own * 2 >= g.targets.len(),
            "{}: {own} targets named",
            g.name
        );
        let routes: BTreeSet<&str> = p
            .descendants()
            .filter(|n| has_class(n, "route"))
            .filter_map(|n| n.attribute("data-sortie"))
            .collect();
        for s in &d.plan.sorties {
            if s.observations
                .iter()
                .any(|o| g.targets.iter().any(|t| t.name == o.target))
            {
                assert!(routes.contains(s.id.as_str()), "{} in {}", s.id, g.name);
            }
        }
    }
}

#[test]
fn a_theatre_of_one_group_beside_its_base_has_no_panels() {
    let mut sc = generate(&GenerateParams {
        targets: 7,
        groups: 1,
        bases: 1,
        airframes: 2,
        relays: 1,
        seed: 1,
    })
    .expect("generates");
    sc.bases[0].position = sc.groups[0].radar.position;
    let d = drawn(planned(&sc));
    assert!(group(&doc(&d.svg), "panel").is_empty());
    assert_eq!(group(&doc(&d.svg), "map").len(), 1);
}
