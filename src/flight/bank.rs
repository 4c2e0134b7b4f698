//! Can the airframe fly the turn? The bank a steady, level, coordinated turn needs.
//!
//! In such a turn lift tilts by the bank angle φ: its vertical part carries the weight and its
//! horizontal part pulls the airframe round the circle, so tan φ = v² / (g·R), and the wings
//! carry 1 / cos φ times the weight (the load factor, in g). Turned round, an airframe limited
//! to φ_max turns no tighter than R_min = v² / (g·tan φ_max). Wind is left out: the speed is the
//! one the mission flies (airspeed, as DO_CHANGE_SPEED sets it), and a tailwind only makes the
//! ground track wider for the same bank.

use crate::units::{Degrees, KmPerHour, Metres};

/// Standard gravity, m/s².
pub const G: f64 = 9.806_65;

/// The bank limit taken when an airframe type states none: 45°, a usual bank limit of a
/// fixed-wing autopilot (ArduPlane's ROLL_LIMIT_DEG).
pub const DEFAULT_MAX_BANK: Degrees = Degrees(45.0);

/// The steepest bank a scenario may state: tan φ grows without bound towards 90°, and no
/// fixed wing holds a 6 g turn.
pub const MAX_BANK_LIMIT: Degrees = Degrees(85.0);

/// What a turn of some radius at some speed asks of the airframe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bank {
    pub angle: Degrees,
    /// Lift over weight, 1 / cos φ.
    pub load_factor: f64,
}

/// The bank of a level, coordinated turn of `radius` at `speed`.
pub fn bank_for_turn(radius: Metres, speed: KmPerHour) -> Bank {
    let v = speed.to_metres_per_second();
    let phi = (v * v / (G * radius.0)).atan();
    Bank {
        angle: Degrees(phi.to_degrees()),
        load_factor: 1.0 / phi.cos(),
    }
}

/// The tightest level turn at `speed` within `max_bank`.
pub fn min_turn_radius(speed: KmPerHour, max_bank: Degrees) -> Metres {
    let v = speed.to_metres_per_second();
    Metres(v * v / (G * max_bank.to_radians().tan()))
}

/// What a person reads when a turn needs more bank than the airframe has, e.g. "70 m at
/// 55.6 m/s needs a 77.5° bank (4.6 g); max_bank_deg is 45: the airframe turns no tighter than
/// 315 m".
pub fn shortfall(radius: Metres, speed: KmPerHour, need: Bank, max_bank: Degrees) -> String {
    format!(
        "{} m at {:.1} m/s needs a {:.1}° bank ({:.1} g); max_bank_deg is {}: the airframe turns no tighter than {:.0} m",
        radius.0,
        speed.to_metres_per_second(),
        need.angle.0,
        need.load_factor,
        max_bank.0,
        min_turn_radius(speed, max_bank).0
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_turns() {
        // 200 km/h = 55.556 m/s; v² = 3086.42 m²/s²; g·R = 9.80665 × 70 = 686.466;
        // tan φ = 4.49610, φ = 77.461°; n = √(1 + 4.49610²) = 4.6060.
        let b = bank_for_turn(Metres(70.0), KmPerHour(200.0));
        assert!((b.angle.0 - 77.461).abs() < 1e-3, "{b:?}");
        assert!((b.load_factor - 4.6060).abs() < 1e-4, "{b:?}");
        // At 45° (tan = 1): R = 3086.42 / 9.80665 = 314.73 m.
        assert!((min_turn_radius(KmPerHour(200.0), Degrees(45.0)).0 - 314.73).abs() < 0.01);
        // 100 kt = 51.4444 m/s at 30°: 2646.53 / (9.80665 × 0.577350) = 467.43 m; a 60° bank
        // is 2 g whatever the speed.
        let kt100 = KmPerHour(185.2);
        assert!((min_turn_radius(kt100, Degrees(30.0)).0 - 467.43).abs() < 0.01);
        let r60 = min_turn_radius(kt100, Degrees(60.0));
        let b = bank_for_turn(r60, kt100);
        assert!((b.angle.0 - 60.0).abs() < 1e-9 && (b.load_factor - 2.0).abs() < 1e-9);
    }
}
