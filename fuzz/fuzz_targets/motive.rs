//! parse_motive on arbitrary bytes: never panics; what it reads satisfies the recording
//! invariants and survives write_motive → parse_motive unchanged (metres, so no overflow).
#![no_main]

use caudal_lab::motive::{
    parse_motive, write_motive, EulerOrder, LengthUnit, MotiveWriteOptions, RotationType, UpAxis,
};
use caudal_lab_fuzz::{same_take, take_ok, text};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = text(data);
    if let Ok(take) = parse_motive(&text) {
        take_ok(&take);
        let pick = data.len();
        let rotation = match pick % 7 {
            0 => RotationType::Quaternion,
            k => RotationType::Euler(EulerOrder::ALL[k - 1]),
        };
        let opts = MotiveWriteOptions {
            rotation,
            length_unit: LengthUnit::Meters,
            up_axis: if pick % 2 == 0 { UpAxis::Y } else { UpAxis::Z },
            ..MotiveWriteOptions::default()
        };
        let written = write_motive(&take, &opts);
        let back = parse_motive(&written)
            .unwrap_or_else(|e| panic!("written file refused: {e}\n{written}"));
        same_take(&take, &back);
    }
});
