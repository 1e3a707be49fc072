//! Identification of hydrodynamic coefficients from measurements (Sec. 3.4 of the thesis).
//!
//! The thesis fits the fin's drag and added-mass coefficients C_df, C_mf to the measured
//! fin-tip displacement (eq. 3.22), the links' C_d1, C_f1, C_m1 to the measured rig thrust
//! (eq. 3.23) and, in chapter 4, coefficients to the measured swimming speed (eq. 4.34). In
//! each case the objective is the mean over the χ test cases of the root-mean-square error
//! between measurement and simulation:
//!
//! ```text
//! Δ = (1/χ) Σ_cases sqrt( (1/N) Σ_i (y_e(i) − y_s(i))² )
//! ```
//!
//! An [`Identification`] is read from a TOML file (see `docs/identification.md`): the robot
//! file, the measured [`Quantity`], the [`Coefficient`]s with their ranges and grid steps, and
//! the test cases, each a gait (A, f, ξ) and a CSV file of the measured time series. Simulated
//! series are linearly interpolated at the measured times; samples before `compare_from_s`
//! (the start-up transient) are left out of the RMSE.
//!
//! Two methods minimise the objective over the box of coefficient ranges:
//! - [`grid_search`]: the thesis's brute force over every grid point, in parallel on rayon,
//!   deterministic (the best point is the first minimum in grid order);
//! - [`nelder_mead`]: argmin's Nelder–Mead simplex on the coefficients scaled to [0, 1], box
//!   constraints by clamping plus a quadratic penalty outside the box, started from the centre
//!   of the box or from the best point of a coarse grid.
//!
//! [`synthesize`] makes measurements from known coefficients plus Gaussian noise (a small
//! deterministic PRNG and Box–Muller), so the tool can be tried and tested end to end.

mod data;
mod error;
mod objective;
mod quantity;
mod report;
mod search;
mod spec;
mod synthetic;

pub use data::{read_measurement, read_recording_as, write_measurement, Series};
pub use error::IdentifyError;
pub use objective::{Evaluation, Problem, Progress};
pub use quantity::{parse_assignments, with_coefficients, Coefficient, Quantity};
pub use report::{identify_json, rmse_column, write_identify_outputs};
pub use search::{grid_search, identify, nelder_mead, Fit, Method, Surface, MAX_GRID_POINTS};
pub use spec::{
    CaseSpec, Identification, IdentificationFile, NelderMeadSpec, Parameter, RangeSpec, Start,
    TestCase,
};
pub use synthetic::{synthesize, write_measurements, SynthOptions};

pub(crate) use spec::normalize;
