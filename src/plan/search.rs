//! Level 1's search for K: forced by `--clusters`, or the fewest target groups whose sorties
//! fit — by the K-cut of Eq. 12 as written (K = 1, 2, …, small scenarios) and by divisive
//! single linkage (split only the groups that do not fit, each at its longest link), the
//! smaller taken.

use super::{Cache, Ctx, Evaluation, PlanError, PlanOptions, Progress, aco, cluster};
use crate::words;

/// Above this many subgroups, the search for K uses a short colony run per route and only the
/// final K gets the full one.
const QUICK_SEARCH_ABOVE: usize = 16;

/// Level 1: the clustering (forced or the fewest groups that fit) and its evaluation, with
/// the notes on how K was chosen.
pub(crate) fn choose(
    ctx: &Ctx,
    opts: &PlanOptions,
    dendrogram: &cluster::Dendrogram,
    progress: &(dyn Fn(Progress) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<(Evaluation, Vec<String>), PlanError> {
    let n = ctx.groups.len();
    let mut cache = Cache::default();
    let mut notes = Vec::new();

    let chosen = if let Some(k) = opts.clusters {
        if k == 0 || k > n {
            return Err(PlanError::BadClusterCount {
                asked: k,
                groups: n,
            });
        }
        let ev = ctx.evaluate(&dendrogram.cut(k), &ctx.params, &mut cache, progress, stop);
        let ev = ev.map_err(|d| PlanError::Endurance(format!("with --clusters {k}: {}", d.why)))?;
        notes.push(format!("clusters: K = {k}, forced by --clusters"));
        ev
    } else {
        let quick = n > QUICK_SEARCH_ABOVE;
        let search_params = if quick {
            aco::Params {
                iterations: ctx.params.iterations.min(10),
                ants: ctx.params.ants.min(10),
                ..ctx.params.clone()
            }
        } else {
            ctx.params.clone()
        };
        // (a) Eq. 12 as written: the fewest K whose K-cut fits (small scenarios only: it
        // plans every K up to the answer).
        let mut global: Option<(Evaluation, String)> = None;
        let mut last_rejected: Option<(usize, String)> = None;
        // Once `stop` fires no further K is tried: the best found so far is kept (what was
        // cut short is said in a note and a stage line).
        let mut timed_out: Option<String> = None;
        let mut tried = 0usize;
        if !quick {
            for k in 1..=n {
                // The first split is always tried: with the limit already gone it is still
                // the cheapest plan to find (one group, when it fits).
                if tried > 0 && stop() {
                    timed_out = Some(format!("after {} tried", words::of(tried, "split")));
                    break;
                }
                tried += 1;
                match ctx.evaluate(&dendrogram.cut(k), &ctx.params, &mut cache, progress, stop) {
                    Ok(ev) => {
                        let mut line = format!(
                            "clusters: K = {k}, the fewest single-linkage target groups (Eq. 12, cut at K) whose \
                             sorties fit the fleet and endurance"
                        );
                        if let Some((rk, why)) = &last_rejected {
                            line.push_str(&format!("; K = {rk} does not: {why}"));
                        }
                        global = Some((ev, line));
                        break;
                    }
                    Err(inf) => last_rejected = Some((k, inf.why)),
                }
            }
        }
        // (b) Divisive single linkage: split only the groups that do not fit, each at its
        // longest internal link. Single linkage chains (one giant group and many singletons
        // at any global cut), so this reaches a fitting plan with far fewer groups.
        let mut clusters = dendrogram.cut(1);
        let mut params = &search_params;
        let mut full_cache = Cache::default();
        let mut last_refusal: Option<String> = None;
        // A split that fits by the quick colony, awaiting the full one's confirmation.
        let mut unconfirmed: Option<Evaluation> = None;
        let divisive = loop {
            if (tried > 0 || global.is_some()) && stop() {
                let done = timed_out
                    .get_or_insert_with(|| format!("after {} tried", words::of(tried, "split")))
                    .clone();
                if global.is_some() {
                    break Err(super::Infeasible {
                        failing: vec![],
                        why: format!("the time limit ran out {done}"),
                    });
                }
                if let Some(ev) = unconfirmed.take() {
                    timed_out = Some(format!(
                        "{done}, so the last split that fits by the quick route search is kept unconfirmed"
                    ));
                    break Ok(ev);
                }
                // Nothing fits yet: the finest split (every subgroup its own target group)
                // needs no search and fits if any split does.
                timed_out = Some(format!(
                    "{done} with none that fits, so every subgroup is its own target group (K = {n})"
                ));
                break ctx.evaluate(&dendrogram.cut(n), params, &mut cache, progress, stop);
            }
            tried += 1;
            let c = if std::ptr::eq(params, &ctx.params) {
                &mut full_cache
            } else {
                &mut cache
            };
            match ctx.evaluate(&clusters, params, c, progress, stop) {
                Ok(ev) if quick && !std::ptr::eq(params, &ctx.params) => {
                    // Confirm with the full colony; continue splitting if it disagrees.
                    unconfirmed = Some(ev);
                    params = &ctx.params;
                }
                Ok(ev) => break Ok(ev),
                Err(inf) => {
                    unconfirmed = None;
                    last_refusal = Some(inf.why.clone());
                    let mut next = Vec::new();
                    let mut split = false;
                    for (i, c) in clusters.iter().enumerate() {
                        match inf
                            .failing
                            .contains(&i)
                            .then(|| dendrogram.split(c))
                            .flatten()
                        {
                            Some((a, b)) => {
                                next.push(a);
                                next.push(b);
                                split = true;
                            }
                            None => next.push(c.clone()),
                        }
                    }
                    if !split {
                        break Err(inf);
                    }
                    next.sort();
                    clusters = next;
                }
            }
        };
        if let Some(what) = &timed_out {
            let sensors: Vec<&str> = ctx
                .sensors
                .iter()
                .map(|&s| ctx.sc.sensors[s].name.as_str())
                .collect();
            let line = format!(
                "clusters ({}): the time limit ran out in the search for K {what}",
                sensors.join(", ")
            );
            progress(Progress::Step { name: line.clone() });
            notes.push(line);
        }
        match (global, divisive) {
            (Some((g, line)), Ok(d)) if g.clusters.len() <= d.clusters.len() => {
                notes.push(line);
                g
            }
            (g, Ok(d)) => {
                notes.push(format!(
                    "clusters: K = {}, by divisive single linkage (Eq. 12): starting from one group, each group \
                     whose sorties do not fit is split at its longest link{}{}",
                    d.clusters.len(),
                    match &g {
                        Some((g, _)) => format!(
                            "; the fewest fitting global cut needs K = {}",
                            g.clusters.len()
                        ),
                        None => String::new(),
                    },
                    last_refusal
                        .as_ref()
                        .map_or(String::new(), |w| format!("; the last split was because {w}"))
                ));
                d
            }
            (Some((g, line)), Err(_)) => {
                notes.push(line);
                g
            }
            (None, Err(inf)) => {
                return Err(PlanError::Endurance(format!(
                    "even with every subgroup its own target group (K = {n}){}: {}",
                    if timed_out.is_some() {
                        " (tried at once: the time limit ran out in the search for K)"
                    } else {
                        ""
                    },
                    inf.why
                )));
            }
        }
    };
    Ok((chosen, notes))
}
