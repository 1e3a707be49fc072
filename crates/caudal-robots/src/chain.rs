//! Assembly of a chain robot — head, servo links, segmented fin — into an engine model. This
//! is the robotic tadpole of chapter 3; any robot of that layout uses it.
//!
//! Frames: every body's `x` axis points forward (towards the head); a link's frame sits at its
//! front joint and the link extends to `(−lᵢ, 0)` (Table 3.1 lengths). The fin is `q` equal
//! segments of length `ζ = L/q` cut from the trapezoid `L₁ → L₂` (Fig. 3.15); segment `i`
//! has area `Sᵢ` and span `h_fi` at its centroid (eq. 3.17), mass from the plate, and a
//! torsional spring at its front with `kᵢ = E Iᵢ / ℓᵢ` (eq. 3.19; `ℓᵢ = ζ`, `ζ/2` at the root,
//! see docs/assumptions.md), `Iᵢ = w t³/12`, and damping `c_k kᵢ` (eq. 3.20).

use crate::error::RobotError;
use crate::gait::{GaitKind, GaitSpec};
use crate::spec::{AddedMassBasis, JointModel, LinkRole, RobotFile};
use caudal_core::hydro::{drag_factor, lamb_k_oblate, strip_added_mass};
use caudal_core::{
    Actuator, BaseMode, Body, BodyFluid, Cpg, CpgParams, Direct, Dynamics, Gait, Joint, Model,
    Servo, SimOptions, TrailingEdge, Transmission, TravellingWave,
};
use std::f64::consts::{PI, TAU};

/// Options applied when building.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    /// Gait (file defaults merged with overrides).
    pub gait: GaitSpec,
    /// Clamp the head (thrust test, Fig. 3.6).
    pub thrust_test: bool,
    /// Current along world x, m/s (overrides the file).
    pub current_m_s: Option<f64>,
    /// Joint model (overrides the file).
    pub joint_model: Option<JointModel>,
}

/// A built robot: dynamics, gait, actuators and constants for the metrics.
pub struct RobotModel {
    /// Engine model.
    pub dynamics: Dynamics,
    /// Joint command source.
    pub gait: Box<dyn Gait>,
    /// Driven joints.
    pub actuators: Vec<Actuator>,
    /// Robot mass, kg.
    pub mass: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Body length, m.
    pub body_length: f64,
    /// Initial coordinates.
    pub q0: Vec<f64>,
    /// Initial velocities.
    pub v0: Vec<f64>,
    /// Simulation options from the file.
    pub sim: SimOptions,
    /// Warnings (e.g. commanded joint speed above the servo's no-load speed).
    pub warnings: Vec<String>,
    /// Index of the first fin body.
    pub fin_first_body: usize,
}

/// Largest relative tolerance used with the servo joint model: at 1e-3 the tadpole's speed and
/// power agree with a 1e-6 run to four digits; at the prescribed joints' 0.05 they do not.
pub const SERVO_RTOL: f64 = 1e-3;

/// Lighthill's trailing edge at `point` of `body` (the last fin body) with edge span `span`,
/// when `coefficient > 0` and there is water; the fin key is `fin.trailing_edge_coefficient`.
pub(crate) fn fin_trailing_edge(
    body: usize,
    point: [f64; 2],
    density: f64,
    span: f64,
    coefficient: f64,
) -> Vec<TrailingEdge> {
    if coefficient > 0.0 && density > 0.0 {
        vec![TrailingEdge {
            body,
            point,
            added_mass_per_length: strip_added_mass(density, span, 1.0, coefficient),
        }]
    } else {
        Vec::new()
    }
}

/// Check `fin.trailing_edge_coefficient` (0 = off, 1 = slender-body theory).
pub(crate) fn check_trailing_edge(coefficient: f64) -> Result<(), RobotError> {
    crate::error::check_range("fin.trailing_edge_coefficient", coefficient, 0.0, 10.0).map(|_| ())
}

/// The servo of the file as an engine servo.
pub fn servo_of(f: &RobotFile) -> Servo {
    f.servo.servo()
}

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

/// Stiffness of hinge `i` (at s = iζ) of a plate of thickness `t` and span `span(s)` cut into
/// strips of length `ζ`: the hinge lumps the bending flexibility between the centres of the
/// strips it joins (the root hinge: from the root to the first centre), so k = E I / ℓ with
/// ℓ = ζ (ζ/2 at the root) and I = w t³/12 at the middle of that interval: the midpoint rule,
/// second-order convergent in the number of strips (eq. 3.19 with the interval explicit).
pub(crate) fn strip_hinge_stiffness(
    i: usize,
    zeta: f64,
    span: &dyn Fn(f64) -> f64,
    youngs_modulus: f64,
    t: f64,
) -> f64 {
    let (lump, s_mid) = if i == 0 {
        (0.5 * zeta, 0.25 * zeta)
    } else {
        (zeta, i as f64 * zeta)
    };
    youngs_modulus * span(s_mid) * t.powi(3) / 12.0 / lump // eq. (3.19)
}

/// Range of each link's joint, rad.
fn link_reach(f: &RobotFile) -> Vec<f64> {
    f.links.iter().map(|l| l.range_deg.to_radians()).collect()
}

/// Build the model of a chain robot.
pub fn build(f: &RobotFile, opt: &BuildOptions) -> Result<RobotModel, RobotError> {
    let g = &opt.gait;
    g.validate("gait")?;
    if !matches!(g.kind, GaitKind::Cpg | GaitKind::Wave | GaitKind::Direct) {
        return Err(RobotError::Field {
            field: "gait.kind".into(),
            value: format!("{:?}", g.kind).to_lowercase(),
            allowed: "cpg, wave or direct for a chain robot (stroke drives the stiffness fish, monostable and bistable the spine of the bistable fish)".into(),
        });
    }
    let mut warnings = Vec::new();
    if g.frequency_hz > f.servo.max_frequency_hz {
        return Err(RobotError::Field {
            field: "frequency_hz".into(),
            value: format!("{}", g.frequency_hz),
            allowed: format!(
                "the servos reach at most servo.max_frequency_hz = {} Hz (0 < frequency_hz ≤ {})",
                f.servo.max_frequency_hz, f.servo.max_frequency_hz
            ),
        });
    }
    let rho = f.fluid.density_kg_m3;
    let fluid_on = if rho > 0.0 { 1.0 } else { 0.0 };
    let h = &f.head;
    let (k1, k2) = head_lamb(f);
    let basis = match h.added_mass_basis {
        AddedMassBasis::BodyMass => h.mass_kg,
        AddedMassBasis::DisplacedFluid => {
            rho * 4.0 / 3.0 * PI * (h.length_m / 2.0) * (h.width_m / 2.0) * (h.height_m / 2.0)
        }
    };
    let mut bodies = vec![Body {
        name: "head".into(),
        mass: h.mass_kg,
        inertia: h.inertia_kg_m2,
        parent: 0,
        joint_in_parent: [0.0, 0.0],
        cm: [0.0, 0.0],
        tip: [0.5 * h.length_m, 0.0],
        joint: Joint::Base,
        fluid: BodyFluid {
            drag_x: drag_factor(rho, h.friction_coefficient, h.area_x_m2), // eq. (3.12)
            drag_y: drag_factor(rho, h.drag_coefficient, h.area_y_m2),
            added_x: k1 * basis, // eq. (3.10)
            added_y: k2 * basis,
            added_yaw: h.lamb_k_yaw * h.inertia_kg_m2,
        }
        .scaled(fluid_on),
    }];
    let servo = servo_of(f);
    let joint_model = opt.joint_model.unwrap_or(f.simulation.joint_model);
    let amp = g.amplitude_deg.to_radians();
    let bias = g.bias_deg.to_radians();
    let mut amplitudes = Vec::new();
    let mut biases = Vec::new();
    let mut actuators = Vec::new();
    let mut prev_tip = [-h.joint_offset_m, 0.0];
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
            match joint_model {
                JointModel::Ideal => Joint::Prescribed { channel },
                JointModel::Servo => Joint::Servo { channel, servo },
            }
        };
        let cm = l.cm_offset_m.unwrap_or(0.5 * l.length_m);
        let am = strip_added_mass(rho, l.depth_m, l.length_m, t.added_mass_coefficient); // eq. (3.15)
        bodies.push(Body {
            name: format!("link{}", i + 1),
            mass: l.mass_kg,
            inertia: l.inertia_kg_m2,
            parent: i,
            joint_in_parent: prev_tip,
            cm: [-cm, 0.0],
            tip: [-l.length_m, 0.0],
            joint,
            fluid: BodyFluid {
                drag_x: drag_factor(rho, t.friction_coefficient, l.area_x_m2), // eq. (3.14)
                drag_y: drag_factor(rho, t.drag_coefficient, l.area_y_m2),
                added_x: am,
                added_y: am,
                added_yaw: 0.0,
            }
            .scaled(fluid_on),
        });
        actuators.push(Actuator {
            body: i + 1,
            servo,
            transmission: Transmission::Direct,
        });
        prev_tip = [-l.length_m, 0.0];
    }
    let fin_first_body = bodies.len();
    let fin = &f.fin;
    let q = fin.segments;
    let zeta = fin.length_m / q as f64;
    let span =
        |s: f64| fin.leading_edge_m + (fin.trailing_edge_m - fin.leading_edge_m) * s / fin.length_m;
    for i in 0..q {
        let (ha, hb) = (span(i as f64 * zeta), span((i + 1) as f64 * zeta));
        let area = 0.5 * zeta * (ha + hb);
        // Centroid of the trapezoid strip from its front edge (τᵢ of eqs. 3.7–3.8).
        let tau = if ha + hb > 0.0 {
            zeta * (ha + 2.0 * hb) / (3.0 * (ha + hb))
        } else {
            0.5 * zeta
        };
        let h_cm = ha + (hb - ha) * tau / zeta;
        let mass = fin.density_kg_m3 * fin.thickness_m * area;
        let k = strip_hinge_stiffness(i, zeta, &span, fin.youngs_modulus_pa, fin.thickness_m);
        let parent = bodies.len() - 1;
        bodies.push(Body {
            name: format!("fin{}", i + 1),
            mass,
            inertia: mass * (zeta * zeta + fin.thickness_m.powi(2)) / 12.0,
            parent,
            joint_in_parent: prev_tip,
            cm: [-tau, 0.0],
            tip: [-zeta, 0.0],
            joint: Joint::Spring {
                stiffness: k,
                damping: fin.damping_s * k, // eq. (3.20)
                rest: 0.0,
            },
            fluid: BodyFluid {
                drag_x: 0.0,
                drag_y: drag_factor(rho, fin.drag_coefficient, area), // eq. (3.17)
                added_x: 0.0,
                added_y: strip_added_mass(rho, h_cm, zeta, fin.added_mass_coefficient),
                added_yaw: 0.0,
            }
            .scaled(fluid_on),
        });
        prev_tip = [-zeta, 0.0];
    }
    let trailing_edges = fin_trailing_edge(
        bodies.len() - 1,
        [-zeta, 0.0],
        rho,
        fin.trailing_edge_m,
        fin.trailing_edge_coefficient,
    );
    let current = opt.current_m_s.unwrap_or(f.fluid.current_m_s);
    let model = Model {
        bodies,
        base: if opt.thrust_test {
            BaseMode::Clamped
        } else {
            BaseMode::Floating
        },
        current: [current, 0.0],
        head_force: [0.0, 0.0],
        point_loads: Vec::new(),
        tethers: Vec::new(),
        trailing_edges,
    };
    let dynamics = Dynamics::new(model)?;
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
