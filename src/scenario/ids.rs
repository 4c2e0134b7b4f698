//! Sortie ids, made from the scenario's names. The planner names its sorties with these, and
//! the loader makes sure that two airframes' sorties cannot end up in one file name.

/// An airframe: `<base>-<airframe type>-<n>`, n counting from 1 within the base and type.
pub fn airframe(base: &str, airframe_type: &str, n: u32) -> String {
    format!("{base}-{airframe_type}-{n}")
}

/// A sensor as a sortie id shows it: without its dashes (`S-1` → `S1`), so that the id's own
/// dashes still separate its parts.
pub fn sensor_tag(sensor: &str) -> String {
    sensor.replace('-', "")
}

/// A reconnaissance sortie: `<airframe>-<sensor tag>`, then `-f<flight>` from the second
/// flight of the airframe with that sensor on.
pub fn recon(airframe_id: &str, sensor: &str, flight: u32) -> String {
    let mut id = format!("{airframe_id}-{}", sensor_tag(sensor));
    if flight > 1 {
        id.push_str(&format!("-f{flight}"));
    }
    id
}

/// A relay sortie: `<airframe>-R<flight>`.
pub fn relay(airframe_id: &str, flight: u32) -> String {
    format!("{airframe_id}-R{flight}")
}
