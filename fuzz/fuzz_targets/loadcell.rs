//! parse_loadcell on arbitrary bytes (the first byte picks the lever-ratio argument): never
//! panics; what it reads satisfies the invariants and survives write_loadcell →
//! parse_loadcell.
#![no_main]

use caudal_lab::loadcell::{parse_loadcell, write_loadcell};
use caudal_lab_fuzz::{force_ok, same, text};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (ratio, rest) = match data.split_first() {
        Some((&b, rest)) if b < 64 => (None, rest),
        Some((&b, rest)) if b < 250 => (Some(f64::from(b) / 32.0 - 2.0), rest),
        Some((_, rest)) => (Some(f64::NAN), rest),
        None => (None, data),
    };
    let text = text(rest);
    if let Ok(log) = parse_loadcell(&text, ratio) {
        force_ok(&log);
        let written = write_loadcell(&log);
        let back = parse_loadcell(&written, None)
            .unwrap_or_else(|e| panic!("written file refused: {e}\n{written}"));
        assert_eq!(back.lever_ratio, log.lever_ratio);
        same(&log.t, &back.t, false, "t");
        same(&log.force_n, &back.force_n, false, "force");
    }
});
