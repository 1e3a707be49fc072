//! The smallest robot on the shared builders, and the worked example of docs/architecture.md
//! ("Adding a robot"): a slender head (the stiffness fish's), one rigid tail link behind a servo joint driven by a
//! one-oscillator CPG (eq. 3.1), and the segmented flexible fin of chapter 3 at its end.
//! Everything is built by [`crate::builder`]; this module only names the file's keys and says
//! how they map onto the builders.

use crate::builder::{assemble, check_gait, fluid_on, servo_joint, servo_of, BodyChain, Segment};
use crate::error::{check_positive, check_range, RobotError};
use crate::fish::FishHead;
use crate::gait::{GaitKind, GaitSpec};
use crate::model::{BuildOptions, RobotModel};
use crate::spec::{FinSpec, FluidSpec, ServoSpec, SimulationSpec};
use caudal_core::hydro::{drag_factor, strip_added_mass};
use caudal_core::{Actuator, BodyFluid, Cpg, CpgParams, Direct, Gait, Transmission};
use serde::Deserialize;

/// A rigid-tail fish file (`kind = "rigid-tail-fish"`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RigidTailFile {
    /// Short name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Water.
    pub fluid: FluidSpec,
    /// Head: the stiffness fish's `[head]` table (`cm_to_pivot_m` to the tail joint).
    pub head: FishHead,
    /// The one rigid tail link and its servo joint.
    pub tail: RigidTailLink,
    /// Flexible fin at the end of the link (the chain robot's `[fin]` table).
    pub fin: FinSpec,
    /// Servo data.
    pub servo: ServoSpec,
    /// Default gait (`kind = "cpg"`, one joint).
    #[serde(default)]
    pub gait: GaitSpec,
    /// Default simulation settings.
    #[serde(default)]
    pub simulation: SimulationSpec,
}

/// The rigid tail link (the chain robot's link with its coefficients).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RigidTailLink {
    /// Joint-to-fin length, m.
    pub length_m: f64,
    /// Mass (centre at mid-length), kg.
    pub mass_kg: f64,
    /// Yaw inertia about the mass centre, kg·m².
    pub inertia_kg_m2: f64,
    /// Axial area, m².
    pub area_x_m2: f64,
    /// Lateral area, m².
    pub area_y_m2: f64,
    /// Section depth for added mass (eq. 3.15), m.
    pub depth_m: f64,
    /// Joint range ±, degrees.
    pub range_deg: f64,
    /// Axial friction coefficient.
    pub friction_coefficient: f64,
    /// Lateral drag coefficient.
    pub drag_coefficient: f64,
    /// Added-mass coefficient.
    pub added_mass_coefficient: f64,
}

const CPG_ONLY: &str = "cpg (the rigid-tail fish beats one joint)";
const CPG_OR_DIRECT: &str =
    "cpg (the rigid-tail fish beats one joint) or direct (its joint follows targets)";

impl RigidTailFile {
    /// Robot mass, kg.
    pub fn mass(&self) -> f64 {
        self.head.mass_kg + self.tail.mass_kg + self.fin.builder().mass()
    }

    /// Nose to fin tip when straight, m.
    pub fn body_length(&self) -> f64 {
        self.head.length_m + self.tail.length_m + self.fin.length_m
    }

    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), RobotError> {
        self.fluid.validate()?;
        self.head.validate()?;
        let l = &self.tail;
        check_positive("tail.length_m", l.length_m, 10.0)?;
        check_positive("tail.mass_kg", l.mass_kg, 1e3)?;
        check_positive("tail.inertia_kg_m2", l.inertia_kg_m2, 1e3)?;
        check_range("tail.depth_m", l.depth_m, 0.0, 10.0)?;
        check_range("tail.range_deg", l.range_deg, 0.0, 180.0)?;
        for (n, v) in [
            ("tail.area_x_m2", l.area_x_m2),
            ("tail.area_y_m2", l.area_y_m2),
            ("tail.friction_coefficient", l.friction_coefficient),
            ("tail.drag_coefficient", l.drag_coefficient),
            ("tail.added_mass_coefficient", l.added_mass_coefficient),
        ] {
            check_range(n, v, 0.0, 100.0)?;
        }
        self.fin.validate()?;
        self.servo.validate()?;
        self.simulation.validate()?;
        check_gait(&self.gait, &[GaitKind::Cpg], CPG_ONLY)
    }

    /// Build the engine model.
    pub fn build(&self, opt: &BuildOptions) -> Result<RobotModel, RobotError> {
        let g = &opt.gait;
        // Direct: joint targets set between steps (the runtime's twin, Python's `gait="direct"`).
        check_gait(g, &[GaitKind::Cpg, GaitKind::Direct], CPG_OR_DIRECT)?;
        let servo = servo_of(&self.servo, g)?;
        let (amp, bias) = (g.amplitude_deg.to_radians(), g.bias_deg.to_radians());
        if amp + bias.abs() > self.tail.range_deg.to_radians() + 1e-12 {
            return Err(RobotError::field(
                "amplitude_deg",
                g.amplitude_deg + g.bias_deg.abs(),
                format!(
                    "amplitude_deg + |bias_deg| ≤ tail.range_deg = {}",
                    self.tail.range_deg
                ),
            ));
        }
        let rho = self.fluid.density_kg_m3;
        let h = &self.head;
        let head = h.builder(rho).body(fluid_on(rho));
        let mut chain = BodyChain::new(head, [-h.cm_to_pivot_m, 0.0], rho);
        let l = &self.tail;
        let joint_model = opt.joint_model.unwrap_or(self.simulation.joint_model);
        let am = strip_added_mass(rho, l.depth_m, l.length_m, l.added_mass_coefficient); // eq. (3.15)
        let link = chain.push(Segment {
            name: "tail".into(),
            mass: l.mass_kg,
            inertia: l.inertia_kg_m2,
            length: l.length_m,
            cm: 0.5 * l.length_m,
            joint: servo_joint(joint_model, 0, servo),
            fluid: BodyFluid {
                drag_x: drag_factor(rho, l.friction_coefficient, l.area_x_m2), // eq. (3.14)
                drag_y: drag_factor(rho, l.drag_coefficient, l.area_y_m2),
                added_x: am,
                added_y: am,
                added_yaw: 0.0,
            },
        });
        let fin_first_body = chain.len();
        let fin_loads = self.fin.builder().attach(&mut chain, rho, g.frequency_hz);
        let dynamics = assemble(chain.into_bodies(), opt, &self.fluid, Vec::new(), fin_loads)?;
        let reach = vec![self.tail.range_deg.to_radians()];
        let gait: Box<dyn Gait> = if g.kind == GaitKind::Direct {
            Box::new(
                Direct::new(vec![bias], g.lambda_bias_per_s, 1.0 / g.frequency_hz)
                    .with_limits(reach),
            )
        } else {
            Box::new(Cpg::new(CpgParams {
                frequency: g.frequency_hz,
                amplitude: vec![amp],
                bias: vec![bias],
                phase_lag: g.phase_lag_deg.to_radians(),
                coupling: g.coupling_per_s,
                lambda_amplitude: g.lambda_amplitude_per_s,
                lambda_bias: g.lambda_bias_per_s,
            }))
        };
        let nd = dynamics.ndof();
        let mut sim = self.simulation.options();
        if joint_model == crate::spec::JointModel::Servo {
            sim.rtol = sim.rtol.min(crate::chain::SERVO_RTOL);
            sim.atol = sim.atol.min(crate::chain::SERVO_RTOL * 1e-2);
        }
        Ok(RobotModel {
            dynamics,
            gait,
            actuators: vec![Actuator {
                body: link,
                servo,
                transmission: Transmission::Direct,
            }],
            mass: self.mass(),
            gravity: self.fluid.gravity_m_s2,
            body_length: self.body_length(),
            q0: vec![0.0; nd],
            v0: vec![0.0; nd],
            sim,
            warnings: Vec::new(),
            fin_first_body,
        })
    }
}

crate::robot_kind!(RigidTailFile, "rigid-tail-fish");
