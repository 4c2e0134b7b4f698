//! Level 1 (Algorithm 1, step 1): single-linkage clustering of target subgroups into target
//! groups, the paper's Eq. 12 (`D_pq = min d_ij`, i ∈ G_p, j ∈ G_q).
//!
//! The elements clustered are the scenario's groups (the paper's subgroups); a subgroup is
//! never split. Between two subgroups, D is the shortest distance between any of their
//! points: their targets by default, or one representative point each (the paper's radar
//! points, in reproduction mode). Agglomerating by the shortest inter-class distance until K
//! classes remain is the same as cutting the K − 1 longest edges of the minimum spanning tree,
//! which is how it is computed (Prim, O(G²)).
//!
//! Single linkage chains: on the paper's radar points K = 3 gives {A01}, {A06} and the rest,
//! not the paper's Table 4 — the planner reports that rather than imitating the table.

use crate::units::Point2;

/// A minimum spanning tree over subgroups, cut to any number of clusters.
#[derive(Clone, Debug)]
pub struct Dendrogram {
    n: usize,
    /// MST edges (a, b, length), longest first; ties broken by the edge's indices.
    edges: Vec<(usize, usize, f64)>,
}

impl Dendrogram {
    /// Single linkage over sets of points: `sets[i]` are the points of subgroup i.
    pub fn new(sets: &[Vec<Point2>]) -> Self {
        let n = sets.len();
        let d = |i: usize, j: usize| -> f64 {
            let mut best = f64::INFINITY;
            for p in &sets[i] {
                for q in &sets[j] {
                    best = best.min(p.distance(*q).0);
                }
            }
            best
        };
        // Prim's algorithm on the dense graph.
        let mut in_tree = vec![false; n];
        let mut dist = vec![f64::INFINITY; n];
        let mut from = vec![usize::MAX; n];
        let mut edges = Vec::with_capacity(n.saturating_sub(1));
        if n > 0 {
            dist[0] = 0.0;
        }
        for _ in 0..n {
            let Some(u) = (0..n)
                .filter(|&i| !in_tree[i])
                .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
            else {
                break;
            };
            in_tree[u] = true;
            if from[u] != usize::MAX {
                let (a, b) = (from[u].min(u), from[u].max(u));
                edges.push((a, b, dist[u]));
            }
            for v in 0..n {
                if !in_tree[v] {
                    let duv = d(u, v);
                    if duv < dist[v] {
                        dist[v] = duv;
                        from[v] = u;
                    }
                }
            }
        }
        edges.sort_by(|x, y| y.2.total_cmp(&x.2).then((x.0, x.1).cmp(&(y.0, y.1))));
        Dendrogram { n, edges }
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The `k` clusters (1 ≤ k ≤ len), each a sorted list of subgroup indices; clusters are
    /// ordered by their first subgroup.
    pub fn cut(&self, k: usize) -> Vec<Vec<usize>> {
        let k = k.clamp(1, self.n.max(1));
        let mut parent: Vec<usize> = (0..self.n).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        // Keep all but the k − 1 longest edges.
        for &(a, b, _) in self.edges.iter().skip(k - 1) {
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
        let mut clusters: Vec<Vec<usize>> = Vec::new();
        let mut slot = vec![usize::MAX; self.n];
        for i in 0..self.n {
            let r = find(&mut parent, i);
            if slot[r] == usize::MAX {
                slot[r] = clusters.len();
                clusters.push(Vec::new());
            }
            clusters[slot[r]].push(i);
        }
        clusters
    }

    /// Split a connected set of subgroups (a cluster of some cut, or of earlier splits) at its
    /// longest internal MST link: two clusters, each sorted. `None` for a single subgroup.
    pub fn split(&self, members: &[usize]) -> Option<(Vec<usize>, Vec<usize>)> {
        let inside: Vec<bool> = {
            let mut v = vec![false; self.n];
            for &m in members {
                v[m] = true;
            }
            v
        };
        let internal: Vec<&(usize, usize, f64)> = self
            .edges
            .iter()
            .filter(|e| inside[e.0] && inside[e.1])
            .collect();
        let (&&cut, rest) = internal.split_first()?;
        let mut parent: Vec<usize> = (0..self.n).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        for e in rest {
            let (ra, rb) = (find(&mut parent, e.0), find(&mut parent, e.1));
            if ra != rb {
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
        let side = find(&mut parent, cut.0);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for &m in members {
            if find(&mut parent, m) == side {
                a.push(m);
            } else {
                b.push(m);
            }
        }
        a.sort();
        b.sort();
        if a.first() > b.first() {
            std::mem::swap(&mut a, &mut b);
        }
        Some((a, b))
    }

    /// The linkage distance cut to go from k − 1 to k clusters, for the report.
    pub fn split_distance(&self, k: usize) -> Option<f64> {
        if k < 2 {
            return None;
        }
        self.edges.get(k - 2).map(|e| e.2)
    }
}

/// The name of the i-th target group: A, B, …, Z, AA, AB, …
pub fn cluster_name(mut i: usize) -> String {
    let mut s = Vec::new();
    loop {
        s.push(b'A' + (i % 26) as u8);
        if i < 26 {
            break;
        }
        i = i / 26 - 1;
    }
    s.reverse();
    String::from_utf8_lossy(&s).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_linkage_cuts_the_longest_gaps() {
        // Three tight pairs on a line with gaps 10 and 30.
        let pts = [0.0, 1.0, 11.0, 12.0, 42.0, 43.0];
        let sets: Vec<Vec<Point2>> = pts.iter().map(|&x| vec![Point2::new(x, 0.0)]).collect();
        let d = Dendrogram::new(&sets);
        assert_eq!(d.cut(1), vec![vec![0, 1, 2, 3, 4, 5]]);
        assert_eq!(d.cut(2), vec![vec![0, 1, 2, 3], vec![4, 5]]);
        assert_eq!(d.cut(3), vec![vec![0, 1], vec![2, 3], vec![4, 5]]);
        assert_eq!(d.cut(6).len(), 6);
        assert_eq!(d.split_distance(2), Some(30.0));
    }

    #[test]
    fn linkage_is_the_closest_pair_of_members() {
        // Sets far apart by centre but touching at one member.
        let sets = vec![
            vec![Point2::new(0.0, 0.0), Point2::new(9.0, 0.0)],
            vec![Point2::new(10.0, 0.0), Point2::new(30.0, 0.0)],
            vec![Point2::new(0.0, 5.0)],
        ];
        let d = Dendrogram::new(&sets);
        // 0–1 are 1 km apart (9 to 10), 0–2 are 5 km: the centres would say otherwise.
        assert_eq!(d.cut(2), vec![vec![0, 1], vec![2]]);
    }

    #[test]
    fn split_cuts_a_cluster_at_its_longest_link() {
        let pts = [0.0, 1.0, 11.0, 12.0, 42.0, 43.0];
        let sets: Vec<Vec<Point2>> = pts.iter().map(|&x| vec![Point2::new(x, 0.0)]).collect();
        let d = Dendrogram::new(&sets);
        assert_eq!(d.split(&[0, 1, 2, 3]), Some((vec![0, 1], vec![2, 3])));
        assert_eq!(d.split(&[4, 5]), Some((vec![4], vec![5])));
        assert_eq!(d.split(&[4]), None);
    }

    #[test]
    fn names_run_like_spreadsheet_columns() {
        assert_eq!(cluster_name(0), "A");
        assert_eq!(cluster_name(25), "Z");
        assert_eq!(cluster_name(26), "AA");
    }
}
