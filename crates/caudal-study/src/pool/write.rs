//! Writing a run folder ([`write_run`]): the recordings, `fin_tip_lateral.csv`, `truth.json`
//! and `run.toml`.

use super::options::quantize;
use super::recordings::fin_tip_lateral;
use super::{PoolError, PoolRun};
use crate::identify::{self, normalize, Quantity};
use caudal_lab::motive::write_motive;
use std::path::{Path, PathBuf};

/// Write a run folder (see the module docs): `take.csv`, `power.csv`, `loadcell.csv` (with a
/// load cell), `fin_tip_lateral.csv` (rig runs), `truth.json` and `run.toml`, whose `robot`
/// is `robot_file` expressed relative to `dir`. Creates `dir`.
pub fn write_run(run: &PoolRun, robot_file: &Path, dir: &Path) -> Result<(), PoolError> {
    std::fs::create_dir_all(dir).map_err(|source| PoolError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let put = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| PoolError::Write { path, source })
    };
    put(
        "take.csv",
        &write_motive(&run.take, &run.truth.options.motive),
    )?;
    put("power.csv", &caudal_lab::power::write_power(&run.power))?;
    if let Some(f) = &run.force {
        put("loadcell.csv", &caudal_lab::loadcell::write_loadcell(f))?;
    }
    if run.conditions.thrust_test {
        if let Some(mut s) = fin_tip_lateral(&run.take) {
            if run.truth.options.quantize {
                // 1 µm: finer than the tracker, and short numbers in the file.
                s.y.iter_mut().for_each(|v| *v = quantize(*v, 1e-6, true));
            }
            identify::write_measurement(
                &dir.join("fin_tip_lateral.csv"),
                Quantity::FinTipDisplacement,
                &s,
            )?;
        }
    }
    put("truth.json", &run.truth.to_json())?;
    let mut c = run.conditions.clone();
    c.robot = relative_to(dir, robot_file);
    put("run.toml", &c.to_toml())?;
    Ok(())
}

/// `target` relative to the folder `dir` (both made absolute first; the absolute target when
/// they share no root).
fn relative_to(dir: &Path, target: &Path) -> PathBuf {
    let abs = |p: &Path| {
        std::fs::canonicalize(p).unwrap_or_else(|_| {
            if p.is_absolute() {
                normalize(p)
            } else {
                normalize(&std::env::current_dir().unwrap_or_default().join(p))
            }
        })
    };
    let (d, t) = (abs(dir), abs(target));
    let dc: Vec<_> = d.components().collect();
    let tc: Vec<_> = t.components().collect();
    let common = dc.iter().zip(&tc).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return t;
    }
    let mut out = PathBuf::new();
    for _ in common..dc.len() {
        out.push("..");
    }
    for c in &tc[common..] {
        out.push(c.as_os_str());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths() {
        let r = relative_to(Path::new("/a/b/c"), Path::new("/a/x/y.toml"));
        assert_eq!(r, PathBuf::from("../../x/y.toml"));
    }
}
