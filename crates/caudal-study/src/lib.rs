//! # caudal-study
//!
//! Studies on top of the robots: [`case`] runs one simulation case (what `caudal simulate`
//! does) and [`tadpole`] reproduces the chapter-3 results of the thesis for `caudal validate
//! tadpole`, [`stiffness_fish`] the chapter-4 results for `caudal validate stiffness-fish`. Sweeps run on rayon; every case is a pure function of its inputs, so results do
//! not depend on the thread count.

pub mod bistable_fish;
pub mod case;
pub mod error;
pub mod experiment;
pub mod folder;
pub mod identify;
pub mod modulation;
pub mod optimize;
pub mod pool;
pub mod simulate;
pub mod stepper;
pub mod stiffness_fish;
pub mod study;
pub mod tadpole;

pub use case::{run_case, run_robot, Case, CaseOutput};
pub use error::StudyError;
pub use modulation::{
    run_protocol, run_study, stiffness_rule, stiffness_rule_with, ModulationStudy, Phase,
    ProtocolOptions, ProtocolResult, RuleResult,
};
pub use study::PowerModel;
