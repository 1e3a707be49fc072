//! The derived study key `fin_vortex` switches a case's fin between the Morison strips (0) and
//! the unsteady vortex fin (1), and refuses anything else naming the allowed values.

use caudal_robots::BistableFile;
use caudal_study::study::Study;
use std::path::Path;

#[test]
fn fin_vortex_switches_the_fin_model_per_case() {
    let file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../studies/bistable-fish-vortex.toml");
    let s = Study::load(&file).expect("study");
    for (v, want) in [(0.0, "Strip"), (1.0, "Vortex")] {
        let r = s
            .robot_with(&[("fin_vortex".into(), v)])
            .unwrap_or_else(|e| panic!("fin_vortex = {v}: {e}"));
        let fish = r.get::<BistableFile>().expect("a bistable fish");
        assert_eq!(format!("{:?}", fish.fin.fluid), want);
    }
    let Err(e) = s.robot_with(&[("fin_vortex".into(), 0.5)]) else {
        panic!("fin_vortex = 0.5 accepted")
    };
    assert!(e.to_string().contains("fin_vortex"), "{e}");
}
