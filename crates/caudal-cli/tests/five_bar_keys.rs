//! A robot file with the five-bar keys older bistable-fish files used is refused by
//! `caudal simulate` with exit code 2 and a message naming the new key.

use std::process::Command;

#[test]
fn old_five_bar_key_exits_2_naming_the_new_key() {
    let src = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/bistable-fish-wide.toml"
    );
    let text = std::fs::read_to_string(src).expect("bundled robot");
    assert!(
        text.contains("\nservo_half_spacing_m ="),
        "the bundled file uses the new key"
    );
    let old = text.replace("\nservo_half_spacing_m =", "\nservo_y_m =");
    let dir = std::env::temp_dir().join(format!("caudal-five-bar-keys-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("old-keys.toml");
    std::fs::write(&path, old).expect("write");
    let out = Command::new(env!("CARGO_BIN_EXE_caudal"))
        .args(["simulate", path.to_str().expect("utf-8 path"), "--json"])
        .output()
        .expect("runs");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(out.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        msg.contains("mechanism.servo_y_m") && msg.contains("mechanism.servo_half_spacing_m"),
        "{msg}"
    );
}
