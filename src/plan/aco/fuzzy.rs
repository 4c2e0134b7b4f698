//! The paper's fuzzy deposit controller (Section 3.2, Eq. 15, Tables 2–3).
//!
//! Inputs, both normalised to [0, 1] by Eq. 15: `f1` the iteration counter (0 = first
//! iteration, 1 = the iteration or time limit) and `f2` the ant's tour length within this
//! iteration's range (0 = the best ant, 1 = the worst). Output: how much the ant deposits, in
//! [K/5, K] (Table 3).
//!
//! The paper leaves the membership functions and the defuzzification open. Chosen here:
//! - five triangular sets per input, S, M−, M, M+, B, peaking at 0, ¼, ½, ¾, 1 with half-width
//!   ¼ (S and B are shoulders). Neighbouring sets cross at ½, so memberships sum to 1 and at
//!   most four rules fire;
//! - rule strength = min of the two memberships (Mamdani AND);
//! - output sets are singletons at Table 3's values, defuzzified by the strength-weighted mean
//!   (height method). With a partition of unity this is bilinear interpolation of Table 2, so
//!   the output is continuous in both inputs and exactly Table 2 at the peaks.

/// The five linguistic values, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    S,
    MMinus,
    M,
    MPlus,
    B,
}

use Level::*;

/// Table 2: row = iteration counter, column = tour quality (normalised length, S = best).
pub const RULES: [[Level; 5]; 5] = [
    [B, B, B, MPlus, M],
    [B, B, MPlus, M, MMinus],
    [B, MPlus, M, MMinus, S],
    [MPlus, M, MMinus, S, S],
    [M, MMinus, S, S, S],
];

impl Level {
    pub const ALL: [Level; 5] = [S, MMinus, M, MPlus, B];

    /// Table 3: the actual value of the level, as a fraction of K (K/5 … K).
    pub fn fraction(self) -> f64 {
        match self {
            S => 0.2,
            MMinus => 0.4,
            M => 0.6,
            MPlus => 0.8,
            B => 1.0,
        }
    }

    /// Where this level's membership function peaks.
    pub fn peak(self) -> f64 {
        match self {
            S => 0.0,
            MMinus => 0.25,
            M => 0.5,
            MPlus => 0.75,
            B => 1.0,
        }
    }
}

/// Membership of `x` (clamped to [0, 1]) in each of the five sets.
pub fn memberships(x: f64) -> [f64; 5] {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    Level::ALL.map(|l| (1.0 - (x - l.peak()).abs() * 4.0).max(0.0))
}

/// Eq. 15: `value` mapped from `[min, max]` to [0, 1] (0 when the range is empty).
pub fn normalise(value: f64, min: f64, max: f64) -> f64 {
    if max > min {
        ((value - min) / (max - min)).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The controller's deposit for iteration input `f1` and quality input `f2`, given Table 3's K.
pub fn deposit(f1: f64, f2: f64, k: f64) -> f64 {
    let (m1, m2) = (memberships(f1), memberships(f2));
    let (mut num, mut den) = (0.0, 0.0);
    for (r, &a) in m1.iter().enumerate() {
        for (c, &b) in m2.iter().enumerate() {
            let w = a.min(b);
            if w > 0.0 {
                num += w * RULES[r][c].fraction();
                den += w;
            }
        }
    }
    // den > 0 always: both inputs have a set with membership ≥ ½.
    k * num / den
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn early_iteration_best_tour_deposits_the_most() {
        assert_eq!(deposit(0.0, 0.0, 10.0), 10.0);
    }

    #[test]
    fn late_iteration_worst_tour_deposits_the_least() {
        assert!((deposit(1.0, 1.0, 10.0) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn every_rule_of_table_2_at_its_peaks() {
        // Written out from the paper, independently of RULES.
        let table = [
            "B B B M+ M",
            "B B M+ M M-",
            "B M+ M M- S",
            "M+ M M- S S",
            "M M- S S S",
        ];
        let value = |s: &str| match s {
            "S" => 0.2,
            "M-" => 0.4,
            "M" => 0.6,
            "M+" => 0.8,
            "B" => 1.0,
            _ => unreachable!(),
        };
        for (r, row) in table.iter().enumerate() {
            for (c, cell) in row.split(' ').enumerate() {
                let got = deposit(r as f64 / 4.0, c as f64 / 4.0, 1.0);
                assert!((got - value(cell)).abs() < 1e-12, "row {r} col {c}: {got}");
            }
        }
    }

    #[test]
    fn output_stays_within_table_3_and_falls_with_worse_tours() {
        for i in 0..=20 {
            let f1 = i as f64 / 20.0;
            let mut last = f64::INFINITY;
            for j in 0..=20 {
                let d = deposit(f1, j as f64 / 20.0, 5.0);
                assert!((1.0 - 1e-12..=5.0 + 1e-12).contains(&d));
                assert!(d <= last + 1e-12, "not monotone at f1={f1} f2={j}");
                last = d;
            }
        }
    }

    #[test]
    fn between_peaks_the_output_interpolates() {
        // Among (S,S), (S,M−), (M−,S), (M−,M−), all B: still B.
        assert!((deposit(0.125, 0.125, 1.0) - 1.0).abs() < 1e-12);
        // Halfway between (M,M) = M and (M,M+) = M−: their mean.
        assert!((deposit(0.5, 0.625, 1.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn memberships_are_a_partition_of_unity() {
        for i in 0..=100 {
            let s: f64 = memberships(i as f64 / 100.0).iter().sum();
            assert!((s - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn eq_15_normalises_into_the_unit_interval() {
        assert_eq!(normalise(5.0, 0.0, 10.0), 0.5);
        assert_eq!(normalise(3.0, 3.0, 3.0), 0.0);
        assert_eq!(normalise(12.0, 0.0, 10.0), 1.0);
    }
}
