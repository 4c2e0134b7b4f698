//! The scenario loader on any text: a result, never a panic or a hang; a refusal names a
//! problem.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(sortie::scenario::ScenarioError::Invalid { problems, .. }) =
        sortie::scenario::parse_with_warnings(text, Path::new("fuzz.toml"))
    {
        assert!(!problems.is_empty(), "refused without a problem");
    }
});
