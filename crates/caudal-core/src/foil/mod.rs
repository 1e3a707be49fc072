//! # Unsteady vortex model of a thin fin (issue 14, item 4)
//!
//! A two-dimensional, inviscid, incompressible potential-flow model of a thin body — a rigid
//! flat plate or a flexible camber line given as a polyline of `N` panels — moving through a
//! fluid that is at rest or streams uniformly, with a free shed wake. Lift, added mass,
//! leading-edge suction and the memory of the wake all come out of the one model.
//!
//! ## Method: the unsteady lumped-vortex / discrete-vortex method
//! Katz & Plotkin, *Low-Speed Aerodynamics* (2nd ed., CUP 2001), secs. 11.1 and 13.8–13.10:
//! - each panel carries one point vortex `Γ_j` at its quarter point and one collocation point
//!   at its three-quarter point, where the normal velocity of the fluid equals the body's
//!   (no penetration). This ¼–¾ rule makes the circulation of a flat plate exact for any `N`
//!   and puts the **Kutta condition** at the trailing edge implicitly (finite velocity there);
//! - at each step one wake vortex is shed behind the trailing edge, at a fraction (0.25 by
//!   default; K&P: 0.2–0.3) of the trailing edge's last displacement relative to the fluid.
//!   Its strength follows from **Kelvin's theorem**: the total circulation, bound plus wake,
//!   stays zero (`Σ Γ_bound + Γ_shed = −Σ Γ_wake,old`). The `N + 1` conditions form one dense
//!   linear system solved by LU every step (the geometry of a flexible fin changes);
//! - the wake is force-free: every wake vortex is convected by the local velocity (the stream
//!   plus what the body and the whole wake induce), explicit Euler as in K&P sec. 13.8. Wake
//!   velocities are regularised by a vortex core ([`VortexCore`]: Kaufmann–Scully, i.e.
//!   Vatistas `n = 1`, by default with radius 0.1 % of the chord; or Lamb–Oseen) so that
//!   rolling-up vortices stay regular; the body's boundary condition and loads use the exact
//!   point kernel. A prescribed wake (moved by the stream only, Theodorsen's frozen wake) is
//!   an option for checking the linear limit.
//!
//! ## Loads
//! The pressure jump across panel `j` comes from the **unsteady Bernoulli equation** written
//! for a point moving with the body (K&P eq. 13.37 generalised to a moving polyline):
//! `Δp Δs = −ρ [ (w·τ) γ Δs + Δs dΔφ/dt ]`, with `w` the fluid velocity relative to the body
//! at the vortex point (without the panel's own vortex), `γ Δs = −Γ_j` and the potential jump
//! `Δφ = −Φ̄_j`, `Φ̄_j = Σ_{k<j} Γ_k + ½ Γ_j` the cumulative circulation at the panel midpoint.
//! So each panel gets a normal force `−ρ Γ_j (w·τ_j)` (Kutta–Joukowski, at its vortex point)
//! plus `−ρ Δs_j dΦ̄_j/dt` (at its midpoint) — the `∂Φ/∂t` term is what carries the added mass
//! and the lag of the wake. `dΦ̄/dt` is a second-order backward difference.
//!
//! A thin plate has no surface to take a chordwise pressure, but its leading-edge singularity
//! (`γ ~ A/√x`) exerts the **leading-edge suction** `S = π ρ A² / 4` (Garrick 1936). In the
//! lumped-vortex discretisation that force is the sum of the tangential components of the
//! Kutta–Joukowski forces `ρ Γ_j (w·n_j)` of the bound vortices (K&P sec. 13.10, the drag of
//! the lumped-vortex model): mutual bound-vortex forces cancel in the sum, and for a steady
//! plate it is exactly `L sin α`. It is returned as one force acting at the leading edge.
//!
//! ## Validated limits ([`theory`], tests `foil_matches_theodorsen_and_garrick.rs`)
//! Theodorsen's lift (NACA Report 496, 1935) in amplitude and phase, Garrick's thrust and
//! propulsive efficiency (NACA Report 567, 1936) for small amplitudes over `k = 0.1 … 5`, the
//! steady `C_L = 2πα`, Wagner's indicial lift after an impulsive start, Kelvin's theorem at
//! every step and mirror symmetry. Range of validity: attached flow (no leading-edge vortex,
//! no stall: the suction is assumed to be realised), small to moderate amplitudes (effective
//! angle of attack below ~10–15°), two-dimensional, inviscid (no skin friction).
//!
//! ## Use from a multibody model
//! Build a [`VortexFoil`] once with [`FoilConfig`] (panels, density, stream, wake, core) and
//! at every outer step pass the fin's node positions and velocities in the world frame
//! ([`BodyState`]); apply each [`PanelLoad`]'s normal force to the segment that holds the
//! panel and the suction at the leading edge. The solver has memory (the wake): step it once
//! per accepted time step, not inside an implicit integrator's iterations.

mod plate;
mod solver;
pub mod theory;

pub use plate::{
    auto_steps_per_cycle, check_motion, plate_nodes, run_plate, PlateNumerics, PlateResult,
    AUTO_STEPS_PER_CYCLE,
};
pub use solver::{
    BodyState, FoilConfig, Loads, PanelLoad, VortexCore, VortexFoil, WakeModel, MAX_PANELS,
};
pub use theory::HeavePitch;

/// Why a vortex-foil step could not be taken.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FoilError {
    /// A setting, body state or time step out of range.
    #[error("{0}")]
    InvalidInput(String),
    /// The boundary-condition system was singular (a degenerate body or a wake vortex on a
    /// collocation point).
    #[error("the vortex system is singular at step {step} (degenerate body or a wake vortex on a collocation point)")]
    Singular {
        /// Steps taken before the failed one.
        step: usize,
    },
}
