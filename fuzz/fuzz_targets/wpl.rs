//! The QGC WPL 110 reader on any text; what it accepts, it writes back to the same items.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sortie::formats::wpl;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(items) = wpl::parse(text) {
        // Compared as written: NaN parameters make the items unequal to themselves.
        let again = wpl::parse(&wpl::write(&items)).expect("what was read, written, reads");
        assert_eq!(wpl::write(&again), wpl::write(&items));
    }
});
