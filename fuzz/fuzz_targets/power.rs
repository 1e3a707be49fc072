//! parse_power on arbitrary bytes: never panics; what it reads satisfies the invariants and
//! survives write_power → parse_power.
#![no_main]

use caudal_lab::power::{parse_power, write_power};
use caudal_lab_fuzz::{power_ok, same, text};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = text(data);
    if let Ok(log) = parse_power(&text) {
        power_ok(&log);
        let written = write_power(&log);
        let back = parse_power(&written)
            .unwrap_or_else(|e| panic!("written file refused: {e}\n{written}"));
        same(&log.t, &back.t, false, "t");
        assert_eq!(log.motors.len(), back.motors.len());
        for (a, b) in log.motors.iter().zip(&back.motors) {
            assert_eq!(a.name, b.name);
            same(&a.voltage_v, &b.voltage_v, false, "voltage");
            same(&a.current_a, &b.current_a, false, "current");
        }
    }
});
