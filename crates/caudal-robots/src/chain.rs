//! Assembly of a chain robot — head, servo links, segmented fin — into an engine model. This
//! is the robotic tadpole of chapter 3; any robot of that layout uses it.
//!
//! Frames: every body's `x` axis points forward (towards the head); a link's frame sits at its
//! front joint and the link extends to `(−lᵢ, 0)` (Table 3.1 lengths). The fin is `q` equal
//! segments of length `ζ = L/q` cut from the trapezoid `L₁ → L₂` (Fig. 3.15); segment `i`
//! has area `Sᵢ` and span `h_fi` at its centroid (eq. 3.17), mass from the plate, and a
//! torsional spring at its front with `kᵢ = E Iᵢ / ℓᵢ` (eq. 3.19; `ℓᵢ = ζ`, `ζ/2` at the root,
//! see docs/assumptions.md), `Iᵢ = w t³/12`, and damping `c_k kᵢ` (eq. 3.20).

use crate::builder::{
    assemble, check_gait, fluid_on, servo_joint, servo_of, BodyChain, FinBuilder, HeadBuilder,
    Segment,
};
use crate::error::RobotError;
use crate::gait::GaitKind;
use crate::model::{BuildOptions, RobotModel};
use crate::spec::{AddedMassBasis, JointModel, LinkRole, RobotFile};
use caudal_core::hydro::{drag_factor, lamb_k_oblate, strip_added_mass};
use caudal_core::{
    Actuator, BodyFluid, Cpg, CpgParams, Direct, Gait, Joint, Transmission, TravellingWave,
};
use std::f64::consts::{PI, TAU};

/// Largest relative tolerance used with the servo joint model: at 1e-3 the tadpole's speed and
/// power agree with a 1e-6 run to four digits; at the prescribed joints' 0.05 they do not.
pub const SERVO_RTOL: f64 = 1e-3;

/// Head Lamb factors (k₁, k₂) from the file or from the ellipsoid.
pub fn head_lamb(f: &RobotFile) -> (f64, f64) {
    let h = &f.head;
    // Translation in the plane of the two larger axes of a spheroid approximated by the mean
    // of length and width as equatorial radius and the height as polar axis.
    let a = 0.25 * (h.length_m + h.width_m);
    let c = 0.5 * h.height_m;
    let k = lamb_k_oblate(a, c);
    (h.lamb_k1.unwrap_or(k), h.lamb_k2.unwrap_or(k))
}

/// The file's fin as the shared fin builder (strips lumped at their centroids).
pub fn fin_builder(f: &RobotFile) -> FinBuilder {
    f.fin.builder()
}

/// Range of each link's joint, rad.
fn link_reach(f: &RobotFile) -> Vec<f64> {
    f.links.iter().map(|l| l.range_deg.to_radians()).collect()
}

/// Build the model of a chain robot.
pub fn build(f: &RobotFile, opt: &BuildOptions) -> Result<RobotModel, RobotError> {
    let g = &opt.gait;
    check_gait(
        g,
        &[GaitKind::Cpg, GaitKind::Wave, GaitKind::Direct],
        "cpg, wave or direct for a chain robot (stroke drives the stiffness fish, monostable and bistable the spine of the bistable fish)",
    )?;
    let mut warnings = Vec::new();
    let servo = servo_of(&f.servo, g)?;
    let rho = f.fluid.density_kg_m3;
    let h = &f.head;
    let (k1, k2) = head_lamb(f);
    let basis = match h.added_mass_basis {
        AddedMassBasis::BodyMass => h.mass_kg,
        AddedMassBasis::DisplacedFluid => {
            rho * 4.0 / 3.0 * PI * (h.length_m / 2.0) * (h.width_m / 2.0) * (h.height_m / 2.0)
        }
    };
    let head = HeadBuilder::new(h.mass_kg, h.inertia_kg_m2, 0.5 * h.length_m)
        .drag(
            rho,
            h.friction_coefficient, // eq. (3.12)
            h.area_x_m2,
            h.drag_coefficient,
            h.area_y_m2,
        )
        .added_mass(k1 * basis, k2 * basis, h.lamb_k_yaw * h.inertia_kg_m2) // eq. (3.10)
        .body(fluid_on(rho));
    let mut chain = BodyChain::new(head, [-h.joint_offset_m, 0.0], rho);
    let joint_model = opt.joint_model.unwrap_or(f.simulation.joint_model);
    let amp = g.amplitude_deg.to_radians();
    let bias = g.bias_deg.to_radians();
    let mut amplitudes = Vec::new();
    let mut biases = Vec::new();
    let mut actuators = Vec::new();
    let t = &f.tail;
    let mut undulating_lengths = Vec::new();
    let mut undulating_channel = 0usize;
    for (i, l) in f.links.iter().enumerate() {
        let (a, b) = match l.role {
            LinkRole::Bias => (0.0, bias),
            LinkRole::Undulate => (amp, 0.0),
        };
        let reach = a + b.abs();
        if reach > l.range_deg.to_radians() + 1e-12 {
            return Err(RobotError::Field {
                field: if l.role == LinkRole::Bias {
                    "bias_deg".into()
                } else {
                    "amplitude_deg".into()
                },
                value: format!("{}", reach.to_degrees()),
                allowed: format!(
                    "joint {} allows ±{}° (links[{i}].range_deg)",
                    i + 1,
                    l.range_deg
                ),
            });
        }
        let peak_rate = TAU * g.frequency_hz * a;
        if peak_rate > servo.no_load_speed * (1.0 + 1e-9) {
            warnings.push(format!(
                "joint {}: peak commanded rate {:.0}°/s exceeds the servo's no-load speed {:.0}°/s{}",
                i + 1,
                peak_rate.to_degrees(),
                servo.no_load_speed.to_degrees(),
                if joint_model == JointModel::Ideal {
                    " (ideal position control ignores this; use the servo joint model to apply it)"
                } else {
                    ""
                }
            ));
        }
        let channel = match (g.kind, l.role) {
            (GaitKind::Wave, LinkRole::Undulate) => {
                undulating_lengths.push(l.length_m);
                undulating_channel += 1;
                undulating_channel - 1
            }
            (GaitKind::Wave, LinkRole::Bias) => usize::MAX,
            (_, _) => i,
        };
        amplitudes.push(a);
        biases.push(b);
        let joint = if channel == usize::MAX {
            // Wave gait: the bias joint is held by a stiff servo at the bias angle.
            Joint::Spring {
                stiffness: servo.kp * 100.0,
                damping: servo.kd * 100.0,
                rest: bias,
            }
        } else {
            servo_joint(joint_model, channel, servo)
        };
        let am = strip_added_mass(rho, l.depth_m, l.length_m, t.added_mass_coefficient); // eq. (3.15)
        let body = chain.push(Segment {
            name: format!("link{}", i + 1),
            mass: l.mass_kg,
            inertia: l.inertia_kg_m2,
            length: l.length_m,
            cm: l.cm_offset_m.unwrap_or(0.5 * l.length_m),
            joint,
            fluid: BodyFluid {
                drag_x: drag_factor(rho, t.friction_coefficient, l.area_x_m2), // eq. (3.14)
                drag_y: drag_factor(rho, t.drag_coefficient, l.area_y_m2),
                added_x: am,
                added_y: am,
                added_yaw: 0.0,
            },
        });
        actuators.push(Actuator {
            body,
            servo,
            transmission: Transmission::Direct,
        });
    }
    let fin_first_body = chain.len();
    let fin_loads = fin_builder(f).attach(&mut chain, rho, g.frequency_hz);
    let dynamics = assemble(chain.into_bodies(), opt, &f.fluid, Vec::new(), fin_loads)?;
    let gait: Box<dyn Gait> = match g.kind {
        GaitKind::Cpg | GaitKind::Stroke | GaitKind::Monostable | GaitKind::Bistable => {
            // Steering (amplitude, bias) acts on the joints of each role, within their ranges.
            let roles = |r: LinkRole| f.links.iter().map(|l| l.role == r).collect();
            Box::new(
                Cpg::new(CpgParams {
                    frequency: g.frequency_hz,
                    amplitude: amplitudes,
                    bias: biases,
                    phase_lag: g.phase_lag_deg.to_radians(),
                    coupling: g.coupling_per_s,
                    lambda_amplitude: g.lambda_amplitude_per_s,
                    lambda_bias: g.lambda_bias_per_s,
                })
                .with_roles(roles(LinkRole::Undulate), roles(LinkRole::Bias))
                .with_limits(link_reach(f), f.servo.max_frequency_hz),
            )
        }
        GaitKind::Direct => Box::new(
            Direct::new(biases, g.lambda_bias_per_s, 1.0 / g.frequency_hz)
                .with_limits(link_reach(f)),
        ),
        GaitKind::Wave => Box::new(TravellingWave {
            c1: g.wave_c1,
            c2: g.wave_c2_per_m,
            k: g.wave_number_rad_m,
            frequency: g.frequency_hz,
            links: undulating_lengths,
            ramp: g.wave_ramp_s,
        }),
    };
    if g.kind == GaitKind::Wave {
        actuators.retain(|a| {
            f.links
                .get(a.body - 1)
                .is_some_and(|l| l.role == LinkRole::Undulate)
        });
    }
    let nd = dynamics.ndof();
    let mut q0 = vec![0.0; nd];
    // Start with the bias joint at its rest angle when it is a spring (wave gait).
    for (b, body) in dynamics.model().bodies.iter().enumerate() {
        if let (Some(c), Joint::Spring { rest, .. }) = (dynamics.body_coord(b), &body.joint) {
            q0[c] = *rest;
        }
    }
    let mut sim = f.simulation.options();
    if joint_model == JointModel::Servo {
        // Position loops on light links are stiff; the loose tolerance that suits prescribed
        // joints lets their error grow (docs/assumptions.md, "Joints, servos, power").
        sim.rtol = sim.rtol.min(SERVO_RTOL);
        sim.atol = sim.atol.min(SERVO_RTOL * 1e-2);
    }
    Ok(RobotModel {
        dynamics,
        gait,
        actuators,
        mass: f.mass(),
        gravity: f.fluid.gravity_m_s2,
        body_length: f.body_length(),
        v0: vec![0.0; nd],
        q0,
        sim,
        warnings,
        fin_first_body,
    })
}

impl RobotFile {
    /// Build the model of this chain robot (see [`build`]).
    pub fn build(&self, opt: &BuildOptions) -> Result<RobotModel, RobotError> {
        build(self, opt)
    }
}
