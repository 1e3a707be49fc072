//! Every robot's five-bar has the same `[mechanism]` keys; the keys older bistable-fish files
//! used are refused with a message naming the new ones. The registry reads every bundled robot.

use caudal_robots::builder::RENAMED_FIVE_BAR_KEYS;
use caudal_robots::robot::KINDS;
use caudal_robots::{load_robot, robot_from_table, RobotError};
use std::path::{Path, PathBuf};

fn bundled(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{name}"))
}

fn table(name: &str) -> toml::Table {
    let text = std::fs::read_to_string(bundled(name)).expect("bundled file");
    toml::from_str(&text).expect("TOML")
}

#[test]
fn old_five_bar_keys_are_refused_naming_the_new_ones() {
    for file in ["bistable-fish.toml", "stiffness-fish.toml"] {
        for (old, new) in RENAMED_FIVE_BAR_KEYS {
            let mut t = table(file);
            let Some(toml::Value::Table(m)) = t.get_mut("mechanism") else {
                panic!("{file} has a [mechanism] table")
            };
            // The old key beside the new one or instead of it: both are refused.
            if let Some(v) = m.remove(new) {
                m.insert(old.into(), v);
            } else {
                m.insert(old.into(), toml::Value::Float(0.01));
            }
            let e = robot_from_table(t, &bundled(file)).expect_err("old key refused");
            let msg = e.to_string();
            assert!(matches!(e, RobotError::Parse { .. }), "{msg}");
            assert!(
                msg.contains(&format!("mechanism.{old}"))
                    && msg.contains(&format!("mechanism.{new}")),
                "{file}: {msg}"
            );
        }
    }
}

#[test]
fn both_fishes_read_the_same_five_bar_keys() {
    let keys = |file: &str| {
        let t = table(file);
        let Some(toml::Value::Table(m)) = t.get("mechanism") else {
            panic!("{file} has a [mechanism] table")
        };
        let mut k: Vec<String> = m
            .keys()
            .filter(|k| !k.starts_with("phi"))
            .cloned()
            .collect();
        k.sort();
        k
    };
    assert_eq!(keys("stiffness-fish.toml"), keys("bistable-fish.toml"));
}

#[test]
fn every_bundled_robot_loads_as_the_kind_its_file_names() {
    let mut n = 0;
    for e in std::fs::read_dir(bundled("")).expect("robots/") {
        let p = e.expect("entry").path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let t: toml::Table =
            toml::from_str(&std::fs::read_to_string(&p).expect("read")).expect("TOML");
        let key = t
            .get("kind")
            .and_then(|v| v.as_str())
            .unwrap_or(KINDS[0].key)
            .to_string();
        let r = load_robot(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!(r.kind(), key, "{}", p.display());
        n += 1;
    }
    assert!(n >= 4, "bundled robots found: {n}");
    let mut keys: Vec<&str> = KINDS.iter().map(|k| k.key).collect();
    keys.sort_unstable();
    keys.dedup();
    assert_eq!(keys.len(), KINDS.len(), "registry keys are unique");
}

#[test]
fn an_unknown_kind_is_refused_listing_the_registered_ones() {
    let mut t = table("tadpole-n3.toml");
    t.insert("kind".into(), toml::Value::String("submarine".into()));
    let msg = robot_from_table(t, &bundled("tadpole-n3.toml"))
        .expect_err("unknown kind")
        .to_string();
    for k in KINDS {
        assert!(msg.contains(k.key), "{msg}");
    }
}
