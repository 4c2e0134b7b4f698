//! Clock times for people: hour `h` of a plan as a UTC time of day beside its hours from the
//! mission start, the one place plans' hours become instants.

use crate::units::Hours;
use time::{Duration, OffsetDateTime, UtcOffset};

/// The instant `h` hours after `start`.
pub fn at(start: OffsetDateTime, h: Hours) -> OffsetDateTime {
    start + Duration::seconds_f64(h.0 * 3600.0)
}

/// Hour `h` as a UTC time of day, "HH:MM", with "+Nd" (or "-Nd") when it falls on another day
/// than the start: "06:00", "02:15 +1d". Rounded to the minute.
pub fn time_of_day(start: OffsetDateTime, h: Hours) -> String {
    let start = start.to_offset(UtcOffset::UTC);
    // Round to the minute first, so that 05:59:30 reads 06:00 on the right day.
    let t = at(start, h) + Duration::seconds(30);
    let days = (t.date() - start.date()).whole_days();
    let hm = format!("{:02}:{:02}", t.hour(), t.minute());
    match days {
        0 => hm,
        d => format!("{hm} {d:+}d"),
    }
}

/// The instant, "2026-12-22 06:00:00 UTC".
pub fn instant(t: OffsetDateTime) -> String {
    let t = t.to_offset(UtcOffset::UTC);
    format!(
        "{} {:02}:{:02}:{:02} UTC",
        t.date(),
        t.hour(),
        t.minute(),
        t.second()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use time::macros::datetime;

    #[test]
    fn hours_become_clock_times_on_the_right_day() {
        let start = datetime!(2026-12-22 06:00:00 UTC);
        assert_eq!(time_of_day(start, Hours(0.0)), "06:00");
        assert_eq!(time_of_day(start, Hours(7.32)), "13:19");
        assert_eq!(time_of_day(start, Hours(20.25)), "02:15 +1d");
        assert_eq!(time_of_day(start, Hours(-6.5)), "23:30 -1d");
        // 59.5 s before the hour rounds up, onto the next day.
        let late = datetime!(2026-12-22 23:59:00 UTC);
        assert_eq!(time_of_day(late, Hours(59.5 / 3600.0)), "00:00 +1d");
        // An offset start is said in UTC.
        let east = datetime!(2026-12-22 08:00:00 +02:00);
        assert_eq!(time_of_day(east, Hours(1.0)), "07:00");
        assert_eq!(instant(east), "2026-12-22 06:00:00 UTC");
    }
}
