//! Reproduction mode: the paper's clusters, bases and route orders, and its external mileage.

mod common;

use sortie::plan::{PlanOptions, plan};
use sortie::units::Point2;

fn tour(base: Point2, pts: &[Point2]) -> f64 {
    let mut all = vec![base];
    all.extend_from_slice(pts);
    all.push(base);
    common::length(&all)
}

#[test]
fn paper_mode_gives_the_papers_external_mileage() {
    let sc = common::paper();
    let p = plan(
        &sc,
        &PlanOptions {
            paper: true,
            ..PlanOptions::default()
        },
        &|_| {},
        &|| false,
    )
    .expect("paper mode plans");
    let expected = [
        ("A", "P01", 928.70, vec!["A01", "A08", "A02"]),
        ("B", "P01", 756.80, vec!["A04", "A03", "A09", "A10"]),
        ("C", "P06", 737.46, vec!["A05", "A07", "A06"]),
    ];
    assert_eq!(p.clusters.len(), 3);
    for (cluster, (name, base, km, order)) in p.clusters.iter().zip(&expected) {
        assert_eq!(&cluster.name, name);
        // The route order, either way round (a closed tour has the same length both ways).
        let mut rev = order.clone();
        rev.reverse();
        assert!(
            cluster.subgroups == *order || cluster.subgroups == rev,
            "{name}: {:?}",
            cluster.subgroups
        );
        // External mileage recomputed from the radar points, in the plan's order, from the
        // base of the sorties that observe this cluster's targets.
        let groups: Vec<&sortie::scenario::TargetGroup> = cluster
            .subgroups
            .iter()
            .map(|g| sc.group(g).expect("group"))
            .collect();
        let first_target = &groups[0].targets[0].name;
        let flying: Vec<&sortie::plan::Sortie> = p
            .sorties
            .iter()
            .filter(|s| s.observations.iter().any(|o| &o.target == first_target))
            .collect();
        assert_eq!(flying.len(), 2, "one S-1 and one S-2 sortie per cluster");
        assert!(flying.iter().all(|s| s.base == *base));
        // One route shared by S-1 and S-2.
        assert_eq!(flying[0].path_km, flying[1].path_km);
        let radar: Vec<Point2> = groups.iter().map(|g| g.radar.position).collect();
        let ext = tour(sc.base(base).expect("base").position, &radar);
        assert!((ext - km).abs() < 0.1, "{name}: {ext:.2} km, paper {km}");
    }
    // Every target still observed by both sensors on the shared routes.
    assert!(common::violations(&p, false).is_empty());
    // Capacity is not enforced, as in the paper: P01 has four FY-1 in the air at 0 h and the
    // plan says so.
    let p01 = p.sorties.iter().filter(|s| s.base == "P01").count();
    assert_eq!(p01, 4);
    assert!(p.sorties.iter().all(|s| s.takeoff_h.0 == 0.0));
    assert!(
        p.notes
            .iter()
            .any(|n| n.contains("P01") && n.contains("OVER CAPACITY by 2")),
        "{:#?}",
        p.notes
    );
    assert!(!common::violations(&p, true).is_empty());
}

#[test]
fn single_linkage_on_the_radar_points_chains() {
    // The finding: K = 3 on the radar points gives {A01}, {A06}, {the rest}.
    let sc = common::paper();
    let sets: Vec<Vec<Point2>> = sc.groups.iter().map(|g| vec![g.radar.position]).collect();
    let cut = sortie::plan::cluster::Dendrogram::new(&sets).cut(3);
    let names: Vec<Vec<&str>> = cut
        .iter()
        .map(|c| c.iter().map(|&i| sc.groups[i].name.as_str()).collect())
        .collect();
    assert_eq!(names.len(), 3);
    assert!(names.contains(&vec!["A01"]), "{names:?}");
    assert!(names.contains(&vec!["A06"]), "{names:?}");
}
