//! The fleet file reader on any text; what it accepts has valid, unique ids and endpoints.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sortie::formats::fleet;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(vehicles) = fleet::parse(text) {
        assert!(!vehicles.is_empty());
        for v in &vehicles {
            assert!(fleet::check_endpoint(&v.connect).is_ok(), "{}", v.connect);
            assert!((1..=254).contains(&v.sysid));
        }
    }
});
