//! A study file from arbitrary bytes (its robot one of the bundled files): parse, validate,
//! count the cases and build the robot of its first and last cases. Never panics, never
//! allocates from a count in the file (a study of 10¹² cases is refused, not materialised).
#![no_main]

use caudal_study::study::{Study, DEFAULT_MAX_CASES};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../studies/fuzz.toml"));
    let study = match Study::parse(&text, path) {
        Ok(s) => s,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    let n = study.n_cases();
    if n == 0 || n > DEFAULT_MAX_CASES {
        return;
    }
    for k in [0, n - 1] {
        let _ = study.case_robot(k);
    }
});
