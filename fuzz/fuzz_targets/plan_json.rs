//! The plan.json reader on any text (schema, structure, ranges).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = sortie::formats::flight_files::parse_plan(text, Path::new("plan.json"));
    }
});
