//! The robotic fish with tunable bistability (thesis ch. 5) on the engine: a head, the elastic
//! steel spine as a chain of rigid segments joined by torsional springs (clamped to the head
//! at its start), the compliant caudal fin continuing it, and the spine's end E pinned to the
//! end point of the five-bar on the head by a tether (held exactly by a constraint, or by a
//! stiff penalty spring, see [`caudal_core::Hold`]). The mechanism drives E along the monostable arc (eqs. 5.5–5.6) or
//! along the bistable path with the spine precompressed by ΔL (eqs. 5.19–5.20); the spine's
//! shape, any snap-through and the fin's bending come out of the dynamics. This is the
//! dynamic model of the bistable mode that the thesis leaves open. With
//! `simulation.joint_model = "servo"` the two servos sit between the path and E
//! ([`caudal_core::ServoSpine`]: speed-limited, unloaded).

use crate::builder::{
    assemble, fluid_on, servo_of, BodyChain, FinBuilder, FiveBarSpec, HeadBuilder, Segment,
    StripLumping,
};
use crate::error::{check_positive, check_range, RobotError};
use crate::gait::{GaitKind, GaitSpec};
use crate::model::{check_trailing_edge, BuildOptions, RobotModel};
use crate::spec::{FluidSpec, JointModel, ServoSpec, SimulationSpec};
use caudal_core::mechanism::FiveBar;
use caudal_core::{Actuator, Hold, Joint, ServoSpine, SpineDrive, SpineMode, Tether, Transmission};
use serde::Deserialize;

/// A bistable-fish robot file (`kind = "bistable-fish"`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BistableFile {
    /// Short name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Overall length for BL units (550 mm, Sec. 5.1.1), m.
    pub body_length_m: f64,
    /// Water.
    pub fluid: FluidSpec,
    /// Head.
    pub head: BistableHead,
    /// Elastic spine.
    pub spine: Spine,
    /// Caudal fin.
    pub fin: BistableFin,
    /// The five-bar (eqs. 5.1–5.4; crossed cranks, `pivot_offset_m` is d₁, the spine's
    /// start).
    pub mechanism: FiveBarSpec,
    /// The pin at E.
    pub tether: TetherSpec,
    /// Servos.
    pub servo: ServoSpec,
    /// Default gait (`kind = "monostable"` or `"bistable"`).
    pub gait: GaitSpec,
    /// Default simulation settings.
    #[serde(default)]
    pub simulation: SimulationSpec,
}

/// Head.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BistableHead {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Yaw inertia, kg·m².
    pub inertia_kg_m2: f64,
    /// Length, m.
    pub length_m: f64,
    /// Height, m (added mass).
    pub height_m: f64,
    /// Distance from the head's mass centre back to the mechanism origin `O_h`, m.
    pub cm_to_mechanism_m: f64,
    /// Axial drag area, m².
    pub area_x_m2: f64,
    /// Lateral area, m².
    pub area_y_m2: f64,
    /// Axial drag coefficient.
    pub friction_coefficient: f64,
    /// Lateral drag coefficient.
    pub drag_coefficient: f64,
    /// Added-mass coefficient.
    pub added_mass_coefficient: f64,
}

/// Elastic spine (Table 5.1).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Spine {
    /// L_s, m.
    pub length_m: f64,
    /// T_s, m.
    pub thickness_m: f64,
    /// Width (vertical), m.
    pub width_m: f64,
    /// E_s, Pa.
    pub youngs_modulus_pa: f64,
    /// Density, kg/m³.
    pub density_kg_m3: f64,
    /// Number of rigid segments (N of Table 5.1).
    pub segments: usize,
    /// Structural damping c_s (c = c_s k), s.
    pub damping_s: f64,
    /// Lateral area per metre of spine (the tail's side), m.
    pub lateral_height_m: f64,
    /// Lateral drag coefficient.
    pub drag_coefficient: f64,
    /// Added-mass coefficient.
    pub added_mass_coefficient: f64,
}

/// Compliant caudal fin.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BistableFin {
    /// Length, m.
    pub length_m: f64,
    /// Span at the root, m.
    pub root_span_m: f64,
    /// Span at the tip, m.
    pub tip_span_m: f64,
    /// Thickness, m.
    pub thickness_m: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus_pa: f64,
    /// Density, kg/m³.
    pub density_kg_m3: f64,
    /// Rigid segments.
    pub segments: usize,
    /// Damping c_k (c = c_k k), s.
    pub damping_s: f64,
    /// Drag coefficient.
    pub drag_coefficient: f64,
    /// Added-mass coefficient.
    pub added_mass_coefficient: f64,
    /// Coefficient `C` of the reactive force at the trailing edge (Lighthill's term, added
    /// mass per length `C π ρ s²/4` at the tip span `s`); 0 (the default) leaves it out, as
    /// the thesis's Morison loads do; 1 is slender-body theory.
    #[serde(default)]
    pub trailing_edge_coefficient: f64,
    /// Fluid model of the fin: `"strip"` (default) or `"vortex"` (settings in
    /// `[fin.vortex]`).
    #[serde(default)]
    pub fluid: crate::builder::FinFluid,
    /// `[fin.vortex]`: settings of the vortex fin.
    #[serde(default)]
    pub vortex: crate::builder::VortexFinSpec,
}

/// The pin at E between the spine's end and the mechanism.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TetherSpec {
    /// How the pin is held: `"constraint"` (the default: exactly, by a Lagrange multiplier) or
    /// `"penalty"` (a stiff spring and damper, the model before issue 14).
    #[serde(default)]
    pub hold: PinHold,
    /// Stiffness of the mechanism at E, N/m: the penalty spring's (`hold = "penalty"`,
    /// required), or the constraint's compliance `1/k` (`hold = "constraint"`; absent: rigid).
    pub stiffness_n_m: Option<f64>,
    /// Penalty damping, N·s/m (`hold = "penalty"` only).
    pub damping_n_s_m: Option<f64>,
    /// Rate of the constraint's drift stabilisation, rad/s (`hold = "constraint"` only;
    /// default [`PIN_STABILIZATION_RAD_S`]).
    pub stabilization_rad_s: Option<f64>,
}

/// How the pin at E is held.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PinHold {
    /// Exactly: the spine's end stays on the mechanism's path.
    #[default]
    Constraint,
    /// By a stiff spring and damper.
    Penalty,
}

/// Default rate of the pin constraint's drift stabilisation (Baumgarte, critically damped),
/// rad/s: its 10-ms time constant is far above a step, and far below a beat.
pub const PIN_STABILIZATION_RAD_S: f64 = 100.0;

impl TetherSpec {
    /// Check the keys of the chosen hold.
    pub fn validate(&self) -> Result<(), RobotError> {
        let only = |field: &str, value: f64, hold: &str| -> RobotError {
            RobotError::field(
                field,
                value,
                format!("no {field} with hold = \"{hold}\" (it applies to the other hold only)"),
            )
        };
        match self.hold {
            PinHold::Constraint => {
                if let Some(k) = self.stiffness_n_m {
                    check_positive("tether.stiffness_n_m", k, 1e12)?;
                }
                if let Some(c) = self.damping_n_s_m {
                    return Err(only("tether.damping_n_s_m", c, "constraint"));
                }
                if let Some(w) = self.stabilization_rad_s {
                    check_positive("tether.stabilization_rad_s", w, 1e6)?;
                }
            }
            PinHold::Penalty => {
                if let Some(w) = self.stabilization_rad_s {
                    return Err(only("tether.stabilization_rad_s", w, "penalty"));
                }
                let k = self.stiffness_n_m.ok_or_else(|| RobotError::Field {
                    field: "tether.stiffness_n_m".into(),
                    value: "missing".into(),
                    allowed: "a stiffness > 0 for hold = \"penalty\"".into(),
                })?;
                check_positive("tether.stiffness_n_m", k, 1e12)?;
                check_range(
                    "tether.damping_n_s_m",
                    self.damping_n_s_m.unwrap_or(0.0),
                    0.0,
                    1e9,
                )?;
            }
        }
        Ok(())
    }

    /// The engine's hold.
    pub fn hold(&self) -> Hold {
        match self.hold {
            PinHold::Constraint => Hold::Constraint {
                stabilization: self.stabilization_rad_s.unwrap_or(PIN_STABILIZATION_RAD_S),
                compliance: self.stiffness_n_m.map_or(0.0, |k| 1.0 / k),
            },
            PinHold::Penalty => Hold::Penalty {
                stiffness: self.stiffness_n_m.unwrap_or(0.0),
                damping: self.damping_n_s_m.unwrap_or(0.0),
            },
        }
    }
}

/// The bistable fish's cranks cross (the "X" linkage, eq. 5.4).
const CROSSED: bool = true;

impl BistableFile {
    /// The five-bar (crossed cranks, eq. 5.4).
    pub fn five_bar(&self) -> FiveBar {
        self.mechanism.five_bar(CROSSED)
    }

    /// Spine bending stiffness E I, N·m².
    pub fn spine_ei(&self) -> f64 {
        let s = &self.spine;
        s.youngs_modulus_pa * s.width_m * s.thickness_m.powi(3) / 12.0
    }

    /// Robot mass, kg.
    pub fn mass(&self) -> f64 {
        let s = &self.spine;
        self.head.mass_kg
            + s.density_kg_m3 * s.width_m * s.thickness_m * s.length_m
            + self.fin_builder().mass()
    }

    /// The fin as the shared fin builder (strips lumped at their middles).
    pub fn fin_builder(&self) -> FinBuilder {
        let f = &self.fin;
        FinBuilder {
            root_span: f.root_span_m,
            tip_span: f.tip_span_m,
            length: f.length_m,
            thickness: f.thickness_m,
            youngs_modulus: f.youngs_modulus_pa,
            density: f.density_kg_m3,
            segments: f.segments,
            damping_s: f.damping_s,
            drag_coefficient: f.drag_coefficient,
            added_mass_coefficient: f.added_mass_coefficient,
            trailing_edge_coefficient: f.trailing_edge_coefficient,
            lumping: StripLumping::Midpoint,
            fluid: f.fluid,
            vortex: f.vortex,
        }
    }

    /// Pivot angle of the symmetric buckled spine, rad: `2 √(ΔL/L_s)` (eqs. 5.26–5.27 at
    /// aL = π).
    pub fn stable_angle(&self, delta_l: f64) -> f64 {
        2.0 * (delta_l / self.spine.length_m).sqrt()
    }

    /// Driven-pivot angle at which the buckled spine's stable branch ends and it snaps (the
    /// fold of the small-slope model, 1.032 × the stable angle), rad.
    pub fn snap_angle(&self, delta_l: f64) -> Result<f64, RobotError> {
        caudal_core::buckled::BuckledBeam::new(self.spine.length_m, self.spine_ei(), delta_l)
            .map(|b| b.snap_angle().abs())
            .map_err(|e| RobotError::field("gait.delta_l_m", delta_l, e.to_string()))
    }

    /// The spine-end gait for `g`.
    pub fn drive(&self, g: &GaitSpec) -> Result<SpineDrive, RobotError> {
        // Ranges first: the snap angle below needs a precompression the spine can take.
        if g.kind == GaitKind::Monostable && g.gamma_m >= self.spine.length_m {
            return Err(RobotError::field(
                "gait.gamma_m",
                g.gamma_m,
                format!("0 ≤ gamma_m < spine.length_m = {}", self.spine.length_m),
            ));
        }
        if g.kind == GaitKind::Bistable && g.delta_l_m >= 0.5 * self.spine.length_m {
            return Err(RobotError::field(
                "gait.delta_l_m",
                g.delta_l_m,
                format!(
                    "0 ≤ delta_l_m < spine.length_m / 2 = {}",
                    0.5 * self.spine.length_m
                ),
            ));
        }
        let (mode, amplitude) = match g.kind {
            GaitKind::Monostable => (
                SpineMode::Monostable { gamma: g.gamma_m },
                g.amplitude_deg.to_radians(),
            ),
            GaitKind::Bistable => (
                SpineMode::Bistable {
                    delta_l: g.delta_l_m,
                },
                // Past the fold, so that each stroke snaps the spine (Fig. 5.8).
                (1.0 + g.snap_overshoot) * self.snap_angle(g.delta_l_m)?,
            ),
            other => {
                return Err(RobotError::Field {
                    field: "gait.kind".into(),
                    value: format!("{other:?}").to_lowercase(),
                    allowed: "monostable or bistable for the bistable fish".into(),
                })
            }
        };
        Ok(SpineDrive {
            origin: [-self.head.cm_to_mechanism_m, 0.0],
            d1: self.mechanism.pivot_offset_m,
            length: self.spine.length_m,
            mode,
            amplitude,
            bias: g.bias_deg.to_radians(),
            frequency: g.frequency_hz,
            ramp: g.ramp_s,
        })
    }

    /// Check that E's path stays in the workspace (θ₁ < 77°, θ₂ > −77°, eq. 5.4).
    pub fn check_reach(&self, d: &SpineDrive) -> Result<(), RobotError> {
        let mech = self.mechanism.five_bar(CROSSED);
        let period = 1.0 / d.frequency;
        let t0 = d.ramp.max(0.0);
        mech.check_trajectory(|t| d.point(t).0, t0, t0 + period, 720)
            .map_err(|(t, p, why)| RobotError::Field {
                field: "gait".into(),
                value: format!("{:?}", d.mode),
                allowed: format!(
                    "a path the five-bar reaches: E leaves the workspace at t = {:.4} s, E = ({:.1}, {:.1}) mm: {why}",
                    t - t0,
                    p[0] * 1e3,
                    p[1] * 1e3
                ),
            })
    }

    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), RobotError> {
        self.fluid.validate()?;
        check_positive("body_length_m", self.body_length_m, 100.0)?;
        let h = &self.head;
        check_positive("head.mass_kg", h.mass_kg, 1e4)?;
        check_positive("head.inertia_kg_m2", h.inertia_kg_m2, 1e3)?;
        check_positive("head.length_m", h.length_m, 100.0)?;
        check_positive("head.height_m", h.height_m, 100.0)?;
        check_range("head.cm_to_mechanism_m", h.cm_to_mechanism_m, 0.0, 10.0)?;
        let s = &self.spine;
        check_positive("spine.length_m", s.length_m, 10.0)?;
        check_positive("spine.thickness_m", s.thickness_m, 0.1)?;
        check_positive("spine.width_m", s.width_m, 10.0)?;
        check_positive("spine.youngs_modulus_pa", s.youngs_modulus_pa, 1e13)?;
        check_positive("spine.density_kg_m3", s.density_kg_m3, 1e5)?;
        if !(2..=200).contains(&s.segments) {
            return Err(RobotError::field(
                "spine.segments",
                s.segments as f64,
                "2 ≤ spine.segments ≤ 200",
            ));
        }
        check_range("spine.damping_s", s.damping_s, 0.0, 10.0)?;
        let f = &self.fin;
        check_trailing_edge(f.trailing_edge_coefficient)?;
        f.vortex.validate(f.fluid, f.trailing_edge_coefficient)?;
        check_positive("fin.length_m", f.length_m, 10.0)?;
        check_positive("fin.root_span_m", f.root_span_m, 10.0)?;
        check_range("fin.tip_span_m", f.tip_span_m, 0.0, 10.0)?;
        check_positive("fin.thickness_m", f.thickness_m, 0.1)?;
        check_positive("fin.youngs_modulus_pa", f.youngs_modulus_pa, 1e13)?;
        if !(1..=100).contains(&f.segments) {
            return Err(RobotError::field(
                "fin.segments",
                f.segments as f64,
                "1 ≤ fin.segments ≤ 100",
            ));
        }
        self.mechanism.validate()?;
        self.tether.validate()?;
        self.servo.validate()?;
        self.simulation.validate()?;
        self.gait.validate("gait")?;
        self.drive(&self.gait)?;
        Ok(())
    }

    /// Build the engine model.
    pub fn build(&self, opt: &BuildOptions) -> Result<RobotModel, RobotError> {
        let g = &opt.gait;
        g.validate("gait")?;
        let servo_model =
            opt.joint_model.unwrap_or(self.simulation.joint_model) == JointModel::Servo;
        let servo = servo_of(&self.servo, g)?;
        let drive = self.drive(g)?;
        self.check_reach(&drive)?;
        let rho = self.fluid.density_kg_m3;
        let h = &self.head;
        let head = HeadBuilder::new(h.mass_kg, h.inertia_kg_m2, 0.5 * h.length_m)
            .drag(
                rho,
                h.friction_coefficient,
                h.area_x_m2,
                h.drag_coefficient,
                h.area_y_m2,
            )
            .slender(rho, h.height_m, h.length_m, h.added_mass_coefficient)
            .body(fluid_on(rho));
        let origin = [-h.cm_to_mechanism_m, 0.0];
        let spine_start = [origin[0] - self.mechanism.pivot_offset_m, 0.0];
        let mut chain = BodyChain::new(head, spine_start, rho);
        // Spine: N segments, springs k = E I / ℓ (ℓ/2 at the clamped root: midpoint lumping).
        let s = &self.spine;
        let n = s.segments;
        let ell = s.length_m / n as f64;
        let ei = self.spine_ei();
        let seg_mass = s.density_kg_m3 * s.width_m * s.thickness_m * ell;
        for i in 0..n {
            let lump = if i == 0 { 0.5 * ell } else { ell };
            let k = ei / lump;
            chain.push(Segment {
                name: format!("spine{}", i + 1),
                mass: seg_mass,
                inertia: seg_mass * ell * ell / 12.0,
                length: ell,
                cm: 0.5 * ell,
                joint: Joint::Spring {
                    stiffness: k,
                    damping: s.damping_s * k,
                    rest: 0.0,
                },
                fluid: Segment::strip_fluid(
                    rho,
                    0.0,
                    s.drag_coefficient,
                    s.lateral_height_m * ell,
                    s.lateral_height_m,
                    ell,
                    s.added_mass_coefficient,
                ),
            });
        }
        let spine_end = chain.last();
        // Fin: trapezoid strips, fixed to the spine's end (the pin at E is between the
        // mechanism and the spine, Sec. 5.1.1).
        let fin_loads = self
            .fin_builder()
            .attach(&mut chain, rho, opt.gait.frequency_hz);
        let dynamics = assemble(
            chain.into_bodies(),
            opt,
            &self.fluid,
            vec![Tether {
                body: spine_end,
                point: [-ell, 0.0],
                channels: [0, 1],
                hold: self.tether.hold(),
            }],
            fin_loads,
        )?;
        let actuators = vec![Actuator {
            body: spine_end,
            servo,
            transmission: Transmission::Tether {
                tether: 0,
                mechanism: self.mechanism.five_bar(CROSSED),
                origin,
            },
        }];
        let nd = dynamics.ndof();
        // A small initial bend picks the side the precompressed spine buckles to.
        let mut q0 = vec![0.0; nd];
        if g.kind == GaitKind::Bistable {
            for b in 1..=n {
                if let Some(c) = dynamics.body_coord(b) {
                    q0[c] = 1e-3 * if b <= n / 2 { 1.0 } else { -1.0 };
                }
            }
        }
        let sim = self.simulation.options();
        Ok(RobotModel {
            dynamics,
            gait: if servo_model {
                Box::new(ServoSpine::new(
                    drive,
                    self.mechanism.five_bar(CROSSED),
                    &servo,
                ))
            } else {
                Box::new(drive)
            },
            actuators,
            mass: self.mass(),
            gravity: self.fluid.gravity_m_s2,
            body_length: self.body_length_m,
            q0,
            v0: vec![0.0; nd],
            sim,
            warnings: Vec::new(),
            fin_first_body: spine_end + 1,
        })
    }
}
crate::robot_kind!(BistableFile, "bistable-fish");
