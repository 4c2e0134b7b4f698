//! The QGroundControl .plan reader on any text.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = sortie::formats::qgc_plan::parse(text);
    }
});
