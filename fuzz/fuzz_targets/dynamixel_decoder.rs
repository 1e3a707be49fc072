//! The Dynamixel Protocol 2.0 decoder on arbitrary bytes, pushed in pieces: never panics,
//! stays bounded, takes each packet within the length limit, and every packet it returns
//! survives encode → decode unchanged.
#![no_main]

use caudal_runtime::protocol::Decoder;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The first byte sets the decoder's length limit and the size of the pieces pushed.
    let Some((&knob, bytes)) = data.split_first() else {
        return;
    };
    let max_length = 3 + u16::from(knob) * 8;
    let piece = 1 + usize::from(knob % 17);
    let mut decoder = Decoder::with_max_length(max_length);
    let mut pushed = 0u64;
    let mut in_packets = 0u64;
    for chunk in bytes.chunks(piece) {
        decoder.push(chunk);
        pushed += chunk.len() as u64;
        loop {
            let (dropped, buffered) = (decoder.dropped_bytes(), decoder.buffered() as u64);
            let Some(next) = decoder.next_packet() else {
                break;
            };
            let newly_dropped = decoder.dropped_bytes() - dropped;
            let taken = buffered - decoder.buffered() as u64 - newly_dropped;
            let Ok(packet) = next else {
                assert!(newly_dropped > 0 && taken == 0, "an error drops bytes");
                continue;
            };
            // Bytes taken by this packet: a whole packet, within the limit.
            assert!((10..=7 + u64::from(max_length)).contains(&taken), "{taken}");
            in_packets += taken;
            let wire = packet.encode().expect("a decoded packet encodes");
            let mut again = Decoder::with_max_length(u16::MAX);
            again.push(&wire);
            assert_eq!(again.next_packet(), Some(Ok(packet)), "round trip");
            assert_eq!(again.next_packet(), None);
        }
        assert!(decoder.buffered() <= 7 + usize::from(max_length) + piece);
    }
    let accounted = in_packets + decoder.dropped_bytes() + decoder.buffered() as u64;
    assert_eq!(
        accounted, pushed,
        "every byte in a packet, dropped, or buffered"
    );
});
