//! The airframe of a lone mission, for the commands that check one (`validate FILE`,
//! `upload FILE`): a scenario's airframe type, or its figures as flags over it; and reading a
//! mission file of either format.

use super::Failure;
use anyhow::anyhow;
use mavlink::dialects::common::MISSION_ITEM_INT_DATA;
use sortie::flight::bank;
use sortie::flight::endurance::AirframeLimits;
use sortie::formats::{qgc_plan, wpl};
use sortie::scenario::limits;
use sortie::units::{Degrees, Hours, KmPerHour, Metres};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug, Clone, Default)]
pub struct AirframeArgs {
    /// For one mission: the scenario whose airframe type flies it (with --airframe).
    #[arg(long, value_name = "SCENARIO.toml", requires = "airframe")]
    pub scenario: Option<PathBuf>,
    /// For one mission: the airframe type (in --scenario) that flies it.
    #[arg(long, value_name = "TYPE", requires = "scenario")]
    pub airframe: Option<String>,
    /// For one mission: cruise speed, km/h (the speed where the mission sets none).
    #[arg(long, value_name = "KMH")]
    pub speed_kmh: Option<f64>,
    /// For one mission: endurance, hours.
    #[arg(long, value_name = "HOURS")]
    pub endurance_h: Option<f64>,
    /// For one mission: the airframe's minimum turn radius, metres.
    #[arg(long, value_name = "METRES")]
    pub turn_radius_m: Option<f64>,
    /// For one mission: the steepest bank the airframe flies, degrees (default 45).
    #[arg(long, value_name = "DEGREES")]
    pub max_bank_deg: Option<f64>,
    /// For one mission: share of endurance kept in reserve (default: the scenario's, else 0.10).
    #[arg(long, value_name = "FRACTION")]
    pub reserve: Option<f64>,
    /// Fail missions whose turns need more bank than the airframe's limit (default: the
    /// plan's or scenario's `strict` option).
    #[arg(long)]
    pub strict: bool,
}

impl AirframeArgs {
    /// Whether the airframe of a lone mission is given on the command line.
    pub fn describes_airframe(&self) -> bool {
        self.scenario.is_some()
            || self.speed_kmh.is_some()
            || self.endurance_h.is_some()
            || self.turn_radius_m.is_some()
            || self.max_bank_deg.is_some()
            || self.reserve.is_some()
    }

    /// The airframe of a lone mission: the scenario's type, then the flags over it.
    pub fn limits(&self, file: &Path) -> Result<(AirframeLimits, f64, bool), Failure> {
        let input = |m: String| Failure::input(anyhow!(m));
        let (mut name, mut speed, mut endurance, mut radius, mut max_bank, mut reserve, mut strict) =
            ("-".to_owned(), None, None, None, None, 0.10, false);
        if let (Some(path), Some(ty)) = (&self.scenario, &self.airframe) {
            let sc = sortie::scenario::load(path).map_err(Failure::input)?;
            let af = sc.airframe(ty).ok_or_else(|| {
                let known: Vec<&str> = sc.airframes.iter().map(|a| a.name.as_str()).collect();
                input(format!(
                    "--airframe {ty}: {} defines no such airframe type (it defines: {})",
                    path.display(),
                    known.join(", ")
                ))
            })?;
            name = af.name.clone();
            (speed, endurance, radius) = (
                Some(af.speed.0),
                Some(af.endurance.0),
                Some(af.turn_radius.0),
            );
            max_bank = Some(af.max_bank.0);
            reserve = sc.options.reserve_fraction;
            strict = sc.options.strict;
        }
        let speed = self.speed_kmh.or(speed);
        let endurance = self.endurance_h.or(endurance);
        let radius = self.turn_radius_m.or(radius);
        let max_bank = self
            .max_bank_deg
            .or(max_bank)
            .unwrap_or(bank::DEFAULT_MAX_BANK.0);
        let reserve = self.reserve.unwrap_or(reserve);
        let missing: Vec<&str> = [
            (speed.is_none(), "--speed-kmh"),
            (endurance.is_none(), "--endurance-h"),
            (radius.is_none(), "--turn-radius-m"),
        ]
        .into_iter()
        .filter_map(|(m, f)| m.then_some(f))
        .collect();
        let (Some(speed), Some(endurance), Some(radius)) = (speed, endurance, radius) else {
            return Err(input(format!(
                "{}: the airframe is not fully described: give {} (or --scenario SCENARIO.toml --airframe TYPE)",
                file.display(),
                missing.join(", ")
            )));
        };
        let within = |flag: &str, v: f64, lo: f64, lo_inclusive: bool, hi: f64, unit: &str| {
            let above_lo = if lo_inclusive { v >= lo } else { v > lo };
            if v.is_finite() && above_lo && v <= hi {
                Ok(())
            } else {
                let open = if lo_inclusive { "" } else { "above " };
                Err(input(format!(
                    "{flag} {v}: must be {open}{lo} to {hi} {unit}"
                )))
            }
        };
        within("--speed-kmh", speed, 0.0, false, limits::SPEED_KMH, "km/h")?;
        within(
            "--endurance-h",
            endurance,
            0.0,
            false,
            limits::ENDURANCE_H,
            "h",
        )?;
        let (r_lo, r_hi) = limits::TURN_RADIUS_M;
        within("--turn-radius-m", radius, r_lo, true, r_hi, "m")?;
        within(
            "--max-bank-deg",
            max_bank,
            0.0,
            false,
            bank::MAX_BANK_LIMIT.0,
            "degrees",
        )?;
        if !(reserve.is_finite() && (0.0..1.0).contains(&reserve)) {
            return Err(input(format!(
                "--reserve {reserve}: must be at least 0 and below 1 (0.1 = 10 %)"
            )));
        }
        let limits = AirframeLimits {
            airframe_type: name,
            cruise: KmPerHour(speed),
            endurance: Hours(endurance),
            turn_radius: Metres(radius),
            max_bank: Degrees(max_bank),
        };
        Ok((limits, reserve, strict || self.strict))
    }
}

/// A mission file, `.waypoints` (QGC WPL 110) or `.plan` (QGroundControl JSON), told apart by
/// content, not name: Mission Planner saves WPL files as .txt too.
pub fn read_mission(path: &Path) -> Result<Vec<MISSION_ITEM_INT_DATA>, Failure> {
    let text = sortie::formats::flight_files::read_text(path).map_err(Failure::input)?;
    let bad = |e: &dyn std::fmt::Display| Failure::input(anyhow!("{}: {e}", path.display()));
    if text.trim_start().starts_with('{') {
        qgc_plan::parse(&text).map_err(|e| bad(&e))
    } else {
        wpl::parse(&text).map_err(|e| bad(&e))
    }
}
