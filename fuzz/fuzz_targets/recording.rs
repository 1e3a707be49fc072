//! sniff and parse_recording on arbitrary bytes: never panic, agree with each other, and
//! what is read satisfies the invariants.
#![no_main]

use caudal_lab::detect::{parse_recording, sniff};
use caudal_lab::LabError;
use caudal_lab_fuzz::{recording_ok, text};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = text(data);
    let sniffed = sniff(&text);
    match parse_recording(&text, Some(2.0)) {
        Ok((format, recording)) => {
            assert_eq!(Some(format), sniffed);
            recording_ok(&recording);
        }
        Err(LabError::Unrecognised { .. }) => assert_eq!(sniffed, None),
        Err(e) => {
            assert!(sniffed.is_some(), "{e}");
            // Every error renders.
            let _ = e.to_string();
        }
    }
});
