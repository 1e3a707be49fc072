//! parse_track on arbitrary bytes: never panics; what it reads satisfies the invariants and
//! survives write_track → parse_track.
#![no_main]

use caudal_lab::track::{parse_track, write_track};
use caudal_lab_fuzz::{pose_ok, same_pose, text};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = text(data);
    if let Ok(track) = parse_track(&text) {
        pose_ok(&track);
        let written = write_track(&track);
        let back = parse_track(&written)
            .unwrap_or_else(|e| panic!("written file refused: {e}\n{written}"));
        same_pose(&track, &back);
    }
});
