//! UTC times for the schedule: `--start-at` parsed, Unix seconds printed as `HH:MM:SS`. By hand
//! (civil-from-days, Howard Hinnant's algorithm) rather than a date crate for two conversions.

use std::time::{SystemTime, UNIX_EPOCH};

pub fn now_unix() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

fn civil_from_days(z: i64) -> (i64, i64, i64) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    (if m <= 2 { y + 1 } else { y }, m, d)
}

fn hms(s: &str) -> Option<f64> {
    let parts: Vec<&str> = s.split(':').collect();
    if !(2..=3).contains(&parts.len()) {
        return None;
    }
    let h: u32 = parts[0].parse().ok()?;
    let m: u32 = parts[1].parse().ok()?;
    let sec: f64 = parts.get(2).map_or(Some(0.0), |p| p.parse().ok())?;
    (h < 24 && m < 60 && (0.0..60.0).contains(&sec)).then(|| f64::from(h * 3600 + m * 60) + sec)
}

/// `now`, `now+SECONDS`, `YYYY-MM-DDTHH:MM[:SS]Z` or `HH:MM[:SS]` (the next such UTC time) as
/// Unix seconds.
pub fn parse_start(text: &str, now: f64) -> Result<f64, String> {
    let bad = || {
        format!(
            "`{text}` is not a start time: now, now+SECONDS, YYYY-MM-DDTHH:MM[:SS]Z or HH:MM[:SS] (UTC)"
        )
    };
    if text == "now" {
        return Ok(now);
    }
    if let Some(s) = text.strip_prefix("now+") {
        let s: f64 = s.trim_end_matches('s').parse().map_err(|_| bad())?;
        return if (0.0..=7.0 * 86_400.0).contains(&s) {
            Ok(now + s)
        } else {
            Err(format!("{}: at most a week ahead", bad()))
        };
    }
    if let Some((date, time)) = text.trim_end_matches('Z').split_once('T') {
        if !text.ends_with('Z') {
            return Err(format!("{}: say it is UTC with a final Z", bad()));
        }
        let d: Vec<&str> = date.split('-').collect();
        let [y, m, dd] = d.as_slice() else {
            return Err(bad());
        };
        let (y, m, dd): (i64, i64, i64) = (
            y.parse().map_err(|_| bad())?,
            m.parse().map_err(|_| bad())?,
            dd.parse().map_err(|_| bad())?,
        );
        if !(1..=12).contains(&m) || !(1..=31).contains(&dd) {
            return Err(bad());
        }
        let t = hms(time).ok_or_else(bad)?;
        return Ok(days_from_civil(y, m, dd) as f64 * 86_400.0 + t);
    }
    let t = hms(text).ok_or_else(bad)?;
    let day = (now / 86_400.0).floor();
    let at = day * 86_400.0 + t;
    Ok(if at < now { at + 86_400.0 } else { at })
}

/// `YYYY-MM-DD HH:MM:SS` UTC.
pub fn format(unix: f64) -> String {
    let secs = unix.floor() as i64;
    let (y, m, d) = civil_from_days(secs.div_euclid(86_400));
    let s = secs.rem_euclid(86_400);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}",
        s / 3600,
        s / 60 % 60,
        s % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_forms() {
        let t = parse_start("2026-12-22T07:35:00Z", 0.0).unwrap();
        assert_eq!(format(t), "2026-12-22 07:35:00");
        // 2000-03-01 is day 11 017 of the Unix era.
        assert_eq!(
            parse_start("2000-03-01T00:00Z", 0.0).unwrap(),
            11_017.0 * 86_400.0
        );
        assert_eq!(parse_start("now+30", 100.0).unwrap(), 130.0);
        // 06:00 when it is 07:00: tomorrow.
        let seven = 7.0 * 3600.0;
        assert_eq!(parse_start("06:00", seven).unwrap(), 30.0 * 3600.0);
        assert!(parse_start("2026-12-22T07:35:00", 0.0).is_err());
        assert!(parse_start("25:00", 0.0).is_err());
    }
}
