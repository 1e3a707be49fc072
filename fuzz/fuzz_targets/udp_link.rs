//! The UDP link's packet decoders on arbitrary bytes, with and without a token: never panic,
//! and every packet they accept re-encodes to exactly the bytes it came from.
#![no_main]

use caudal_runtime::link::{self, Token};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(token) = Token::new(b"the fuzzer's shared token") else {
        return;
    };
    let mut again = Vec::new();
    for tok in [None, Some(&token)] {
        if let Ok(goals) = link::decode_goals(data, tok) {
            assert!((1..=link::MAX_SERVOS).contains(&goals.count()));
            assert!(goals.goals().iter().all(|g| g.is_finite()));
            link::encode_goals(&goals, tok, &mut again);
            assert_eq!(again, data, "goals round trip");
        }
        if let Ok(telemetry) = link::decode_telemetry(data, tok) {
            assert_eq!(telemetry.ids().len(), telemetry.feedback().len());
            link::encode_telemetry(&telemetry, tok, &mut again);
            assert_eq!(again, data, "telemetry round trip");
        }
    }
    // A replay guard fed the sequence numbers in the data only ever moves up.
    let mut guard = link::ReplayGuard::new();
    let mut last = None;
    for chunk in data.chunks_exact(8) {
        let mut b = [0u8; 8];
        b.copy_from_slice(chunk);
        let seq = u64::from_le_bytes(b);
        let ok = guard.accept(seq).is_ok();
        assert_eq!(ok, last.is_none_or(|l| seq > l));
        if ok {
            last = Some(seq);
        }
    }
});
