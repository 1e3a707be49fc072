//! The robotic fish with online stiffness modulation (thesis ch. 4) on the engine: a head, a
//! rigid link (plate, clamped part of the leaf spring and slider; the pivot joint is driven
//! through the five-bar) and a pseudo-rigid-body link (free half of the spring plus caudal fin)
//! behind a torsional spring `K_s = E I / L_s` (eqs. 4.14–4.16). The Lagrangian model of
//! eqs. (4.25)–(4.33) is this three-body chain with a prescribed `θ₁` and a free `θ₂`.
//!
//! The five-bar's end point follows the arc of eqs. (4.8)–(4.9) at radius `d₀ = (d₀ + L_s) − L_s`;
//! a trajectory that leaves the workspace is refused with the first time and point. Servo
//! torques come from the mechanism statics and give the power of eq. (4.46); the robot file's
//! `[power]` table picks what eqs. (4.38)–(4.44) leave open ([`FishPower`]): whether the plate's
//! own inertia loads the servos (the printed statics of link 1, eq. 4.44, have no inertia
//! term; the dynamics' joint torque has it) and whether the crank torque is the printed
//! `sin(φ₁ + φ₃)` of eq. (4.38) or the virtual-work `sin(φ₃ − φ₁)`. Without the plate's inertia
//! the power is recomputed at every sample by a [`StaticPowerProbe`] and replaces the engine's.

use crate::builder::{
    assemble, check_gait, servo_of, BodyChain, FinLoads, FiveBarSpec, HeadBuilder, Segment,
};
use crate::error::{check_positive, check_range, RobotError};
use crate::gait::{GaitKind, GaitSpec};
use crate::model::{check_trailing_edge, fin_trailing_edge, BuildOptions, RobotModel};
use crate::spec::{FluidSpec, JointModel, ServoSpec, SimulationSpec};
use caudal_core::beam::{SliderTail, Strip};
use caudal_core::hydro::drag_factor;
use caudal_core::mechanism::{FiveBar, TorqueAngle};
use caudal_core::{
    Actuator, Flow, Joint, Observation, Observer, Servo, Stroke, Trajectory, Transmission,
};
use serde::Deserialize;
use std::f64::consts::TAU;
use std::sync::{Arc, Mutex};

/// A stiffness-fish robot file (`kind = "stiffness-fish"`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FishFile {
    /// Short name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Overall length for BL units (500 mm, Sec. 4.1.1), m.
    pub body_length_m: f64,
    /// Water.
    pub fluid: FluidSpec,
    /// Head.
    pub head: FishHead,
    /// Rigid link 1 (plate).
    pub plate: Plate,
    /// Leaf spring and slider.
    pub spring: LeafSpring,
    /// Caudal fin.
    pub fin: CaudalFin,
    /// The five-bar mechanism (open cranks; `pivot_offset_m` is δ, the plate's pivot).
    pub mechanism: FiveBarSpec,
    /// The two servos.
    pub servo: ServoSpec,
    /// Default gait (`kind = "stroke"`).
    #[serde(default = "stroke_gait")]
    pub gait: GaitSpec,
    /// Default simulation settings.
    #[serde(default)]
    pub simulation: SimulationSpec,
    /// How the servo torques behind eq. (4.46) are derived.
    #[serde(default)]
    pub power: FishPower,
}

/// The statics eqs. (4.36)–(4.45) leave open (`[power]` of a stiffness-fish file; unknown keys
/// are errors).
///
/// ```toml
/// [power]
/// plate_inertia_in_torque = true   # false: the printed statics of link 1 (eq. 4.44)
/// torque_angle = "virtual-work"    # or "printed": sin(φ₁ + φ₃) of eq. (4.38)
/// ```
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct FishPower {
    /// Whether the plate's own inertia (m₁, its yaw inertia) loads the servos: `true` takes
    /// the dynamics' joint torque on the plate as it is; `false` subtracts the plate's
    /// inertial moment about the pivot, as the moment balance of eq. (4.44) (fluid force,
    /// cantilever loads and coupler forces only) has it.
    #[serde(default = "yes")]
    pub plate_inertia_in_torque: bool,
    /// How coupler forces become servo torques: `"virtual-work"` (`τ·φ̇ = F·v_C`) or
    /// `"printed"` (eqs. 4.38, 4.41 as printed).
    #[serde(default)]
    pub torque_angle: TorqueAngleSpec,
}

fn yes() -> bool {
    true
}

impl Default for FishPower {
    fn default() -> Self {
        Self {
            plate_inertia_in_torque: true,
            torque_angle: TorqueAngleSpec::VirtualWork,
        }
    }
}

/// `torque_angle` of [`FishPower`].
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum TorqueAngleSpec {
    /// `"virtual-work"`: `τᵢ = F_ri d₁ sin(φ_coupler − φ_crank)`.
    #[default]
    VirtualWork,
    /// `"printed"`: `τ₁ = F_r1 d₁ sin(φ₁ + φ₃)` (eq. 4.38), `τ₂` of eq. (4.41).
    Printed,
}

impl From<TorqueAngleSpec> for TorqueAngle {
    fn from(s: TorqueAngleSpec) -> Self {
        match s {
            TorqueAngleSpec::VirtualWork => TorqueAngle::VirtualWork,
            TorqueAngleSpec::Printed => TorqueAngle::Printed,
        }
    }
}

/// Servo power with the plate's own inertia taken out of the torque on its joint (the
/// printed statics of eq. 4.44), sampled at every output sample of a run: register
/// [`StaticPowerProbe::observer`] on the simulator before the run, then
/// [`StaticPowerProbe::apply`] the result to its trajectory (power series and the work and
/// electrical-energy quadratures, re-integrated by the trapezoid rule over the samples).
#[derive(Clone, Debug)]
pub struct StaticPowerProbe {
    body: usize,
    mass: f64,
    inertia: f64,
    actuator: Actuator,
    /// `(t, mechanical W, electrical W)` per sample seen.
    samples: Arc<Mutex<Vec<[f64; 3]>>>,
}

impl StaticPowerProbe {
    /// A probe for the first actuator of `model` that subtracts `share` (0 or 1) of the driven
    /// body's rigid inertia; `None` for a model without actuators.
    pub fn new(model: &RobotModel, share: f64) -> Option<Self> {
        let actuator = *model.actuators.first()?;
        let b = &model.dynamics.model().bodies[actuator.body];
        Some(Self {
            body: actuator.body,
            mass: share * b.mass,
            inertia: share * b.inertia,
            actuator,
            samples: Arc::new(Mutex::new(Vec::new())),
        })
    }

    /// Mechanical (eq. 4.46) and electrical power at one observation, W.
    pub fn powers(&self, o: &Observation<'_>) -> (f64, f64) {
        let st = &o.bodies()[self.body];
        let tau = o.joint_torques()[self.body];
        let rel = [st.r[0] - st.p[0], st.r[1] - st.p[1]];
        // The plate's inertial moment about its pivot: I α + (r − p) × m r̈.
        let inertial =
            self.inertia * st.alpha + self.mass * (rel[0] * st.rdd[1] - rel[1] * st.rdd[0]);
        let motors = self
            .actuator
            .transmission
            .motors(st.theta, st.theta_d, tau - inertial);
        let mut pm = 0.0;
        let mut pe = 0.0;
        for (t, w) in motors {
            pm += (t * w).abs(); // eq. (4.46)
            pe += self.actuator.servo.electrical_power(t, w);
        }
        (pm, pe)
    }

    /// The observer to register on the simulator (it records into this probe).
    pub fn observer(&self) -> Box<dyn Observer + Send> {
        Box::new(self.clone())
    }

    /// Replace `tr`'s power series and its work and electrical-energy quadratures (columns 0
    /// and 1) by the probe's, at the samples the probe saw (matched by time); the samples it
    /// did not see keep the engine's power.
    pub fn apply(&self, tr: &mut Trajectory) {
        let seen = self.samples.lock().map(|s| s.clone()).unwrap_or_default();
        let mut j = 0;
        for k in 0..tr.t.len() {
            let t = tr.t[k];
            while j < seen.len() && seen[j][0] < t - 1e-9 {
                j += 1;
            }
            if j < seen.len() && (seen[j][0] - t).abs() <= 1e-9 {
                tr.power[k] = seen[j][1];
                tr.electrical_power[k] = seen[j][2];
            }
        }
        for k in 1..tr.t.len() {
            let dt = tr.t[k] - tr.t[k - 1];
            tr.quad[k][0] = tr.quad[k - 1][0] + 0.5 * (tr.power[k - 1] + tr.power[k]) * dt;
            tr.quad[k][1] = tr.quad[k - 1][1]
                + 0.5 * (tr.electrical_power[k - 1] + tr.electrical_power[k]) * dt;
        }
    }
}

impl Observer for StaticPowerProbe {
    fn observe(&mut self, o: &Observation<'_>) -> Flow {
        let (pm, pe) = self.powers(o);
        if let Ok(mut s) = self.samples.lock() {
            s.push([o.time(), pm, pe]);
        }
        Flow::Continue
    }
}

fn stroke_gait() -> GaitSpec {
    GaitSpec {
        kind: GaitKind::Stroke,
        ..GaitSpec::default()
    }
}

/// Head (Table 4.1, 4.2).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FishHead {
    /// m₀, kg.
    pub mass_kg: f64,
    /// Yaw inertia about the mass centre, kg·m².
    pub inertia_kg_m2: f64,
    /// L₀: head length to the spine pivot, m.
    pub length_m: f64,
    /// Height, m (added mass).
    pub height_m: f64,
    /// Distance from the head's mass centre back to the pivot, m.
    pub cm_to_pivot_m: f64,
    /// Wetted area for skin friction, m².
    pub area_x_m2: f64,
    /// Lateral projected area, m².
    pub area_y_m2: f64,
    /// C_f0.
    pub friction_coefficient: f64,
    /// C_d0.
    pub drag_coefficient: f64,
    /// C_m.
    pub added_mass_coefficient: f64,
}

impl FishHead {
    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), RobotError> {
        check_positive("head.mass_kg", self.mass_kg, 1e4)?;
        check_positive("head.inertia_kg_m2", self.inertia_kg_m2, 1e3)?;
        check_positive("head.length_m", self.length_m, 100.0)?;
        check_positive("head.height_m", self.height_m, 100.0)?;
        check_range("head.cm_to_pivot_m", self.cm_to_pivot_m, 0.0, self.length_m)?;
        check_range("head.area_x_m2", self.area_x_m2, 0.0, 100.0)?;
        check_range("head.area_y_m2", self.area_y_m2, 0.0, 100.0)?;
        for (n, v) in [
            ("head.friction_coefficient", self.friction_coefficient),
            ("head.drag_coefficient", self.drag_coefficient),
            ("head.added_mass_coefficient", self.added_mass_coefficient),
        ] {
            check_range(n, v, 0.0, 100.0)?;
        }
        Ok(())
    }

    /// The head as the shared builder: nose `L₀ − cm_to_pivot_m` ahead of the mass centre,
    /// drag (eq. 4.32), slender added mass (eq. 4.31) in water of density `density`.
    pub fn builder(&self, density: f64) -> HeadBuilder {
        HeadBuilder::new(
            self.mass_kg,
            self.inertia_kg_m2,
            self.length_m - self.cm_to_pivot_m,
        )
        .drag(
            density,
            self.friction_coefficient,
            self.area_x_m2,
            self.drag_coefficient,
            self.area_y_m2,
        )
        .slender(
            density,
            self.height_m,
            self.length_m,
            self.added_mass_coefficient,
        )
    }
}

/// Rigid plate, clamped spring part and slider (link 1).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Plate {
    /// m₁, kg.
    pub mass_kg: f64,
    /// Height (plate width across the flow), m.
    pub height_m: f64,
    /// Thickness (frontal area `thickness × height` for C_f1), m.
    pub thickness_m: f64,
    /// C_f1.
    pub friction_coefficient: f64,
    /// C_d1.
    pub drag_coefficient: f64,
    /// C_m.
    pub added_mass_coefficient: f64,
}

/// Leaf spring (Table 4.1 D_es) and slider geometry.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LeafSpring {
    /// E_s, Pa.
    pub youngs_modulus_pa: f64,
    /// Width, m.
    pub width_m: f64,
    /// Thickness, m.
    pub thickness_m: f64,
    /// Free (cantilever) length L_s, m.
    pub free_length_m: f64,
    /// Smallest L_s the slider reaches, m.
    pub min_free_length_m: f64,
    /// Largest L_s, m.
    pub max_free_length_m: f64,
    /// d₀ + L_s (163 mm from Table 4.1's d₀ range), m.
    pub radius_plus_free_length_m: f64,
    /// d_R: distance between the bearing centres on one side, m.
    pub bearing_spacing_m: f64,
    /// Spring damping c_s: `c = c_s K_s`, s.
    #[serde(default)]
    pub damping_s: f64,
}

/// Caudal fin (link 2 with the free half of the spring).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CaudalFin {
    /// L_f, m.
    pub length_m: f64,
    /// Lateral area, m².
    pub area_m2: f64,
    /// Span (height), m (added mass).
    pub span_m: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// d_c: distance from the spring's free end to the fin's mass centre (A05), m.
    pub load_arm_m: f64,
    /// C_d2.
    pub drag_coefficient: f64,
    /// C_m.
    pub added_mass_coefficient: f64,
    /// Coefficient `C` of the reactive force at the trailing edge (Lighthill's term, added
    /// mass per length `C π ρ s²/4` at the span `s`); 0 (the default) leaves it out, as the
    /// thesis's loads do; 1 is slender-body theory.
    #[serde(default)]
    pub trailing_edge_coefficient: f64,
}

/// The stiffness fish's cranks are open (eq. 4.13).
const CROSSED: bool = false;

/// What the stiffness fish's gait may be.
const STROKE_ONLY: &str = "stroke (the stiffness fish drives one angle, eq. 4.9)";

impl FishFile {
    /// The leaf spring as a beam strip.
    pub fn strip(&self) -> Strip {
        Strip {
            youngs_modulus: self.spring.youngs_modulus_pa,
            width: self.spring.width_m,
            thickness: self.spring.thickness_m,
        }
    }

    /// Slider geometry (`d₀ + L_s`, `d_R`, `L_f`).
    pub fn slider(&self) -> SliderTail {
        SliderTail {
            reach: self.spring.radius_plus_free_length_m,
            bearing_spacing: self.spring.bearing_spacing_m,
            fin_length: self.fin.length_m,
        }
    }

    /// Robot mass, kg.
    pub fn mass(&self) -> f64 {
        self.head.mass_kg + self.plate.mass_kg + self.fin.mass_kg
    }

    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), RobotError> {
        self.fluid.validate()?;
        check_positive("body_length_m", self.body_length_m, 100.0)?;
        self.head.validate()?;
        for (n, v) in [
            (
                "plate.friction_coefficient",
                self.plate.friction_coefficient,
            ),
            ("plate.drag_coefficient", self.plate.drag_coefficient),
            (
                "plate.added_mass_coefficient",
                self.plate.added_mass_coefficient,
            ),
            ("fin.drag_coefficient", self.fin.drag_coefficient),
            (
                "fin.added_mass_coefficient",
                self.fin.added_mass_coefficient,
            ),
        ] {
            check_range(n, v, 0.0, 100.0)?;
        }
        check_positive("plate.mass_kg", self.plate.mass_kg, 1e3)?;
        check_positive("plate.height_m", self.plate.height_m, 10.0)?;
        check_positive("plate.thickness_m", self.plate.thickness_m, 10.0)?;
        let s = &self.spring;
        check_positive("spring.youngs_modulus_pa", s.youngs_modulus_pa, 1e13)?;
        check_positive("spring.width_m", s.width_m, 10.0)?;
        check_positive("spring.thickness_m", s.thickness_m, 1.0)?;
        check_positive("spring.min_free_length_m", s.min_free_length_m, 10.0)?;
        check_range(
            "spring.max_free_length_m",
            s.max_free_length_m,
            s.min_free_length_m,
            s.radius_plus_free_length_m,
        )?;
        check_range(
            "spring.free_length_m",
            s.free_length_m,
            s.min_free_length_m,
            s.max_free_length_m,
        )?;
        check_positive(
            "spring.radius_plus_free_length_m",
            s.radius_plus_free_length_m,
            10.0,
        )?;
        check_range("spring.bearing_spacing_m", s.bearing_spacing_m, 0.0, 1.0)?;
        check_range("spring.damping_s", s.damping_s, 0.0, 10.0)?;
        let f = &self.fin;
        check_positive("fin.length_m", f.length_m, 10.0)?;
        check_positive("fin.area_m2", f.area_m2, 10.0)?;
        check_positive("fin.span_m", f.span_m, 10.0)?;
        check_positive("fin.mass_kg", f.mass_kg, 100.0)?;
        check_range("fin.load_arm_m", f.load_arm_m, 0.0, f.length_m)?;
        check_trailing_edge(f.trailing_edge_coefficient)?;
        self.mechanism.validate()?;
        self.servo.validate()?;
        self.simulation.validate()?;
        check_gait(&self.gait, &[GaitKind::Stroke], STROKE_ONLY)
    }

    /// The five-bar (open cranks, eq. 4.13) with the file's torque convention.
    pub fn five_bar(&self) -> FiveBar {
        FiveBar {
            torque_angle: self.power.torque_angle.into(),
            ..self.mechanism.five_bar(CROSSED)
        }
    }

    /// The probe that takes the plate's inertia out of the servo power, when the file's
    /// `[power]` says so (`plate_inertia_in_torque = false`) and `model` is this file's.
    pub fn power_probe(&self, model: &RobotModel) -> Option<StaticPowerProbe> {
        if self.power.plate_inertia_in_torque {
            None
        } else {
            StaticPowerProbe::new(model, 1.0)
        }
    }

    /// The servo's electrical model.
    pub fn servo(&self) -> Servo {
        self.servo.servo()
    }

    /// The stroke gait of `g`.
    pub fn stroke(g: &GaitSpec) -> Stroke {
        Stroke {
            amplitude: g.amplitude_deg.to_radians(),
            frequency: g.frequency_hz,
            bias: g.bias_deg.to_radians(),
            speed_ratio: g.stroke_ratio,
            phase0: 0.0,
        }
    }

    /// Check that the end-point arc of gait `g` stays in the workspace (eqs. 4.8–4.13).
    pub fn check_reach(&self, g: &GaitSpec) -> Result<(), RobotError> {
        let mech = self.mechanism.five_bar(CROSSED);
        let d0 = self.slider().d0(self.spring.free_length_m);
        let delta = self.mechanism.pivot_offset_m;
        let stroke = Self::stroke(g);
        let period = 1.0 / g.frequency_hz;
        mech.check_trajectory(
            |t| {
                let th = stroke.at(t).angle;
                [delta + d0 * th.cos(), d0 * th.sin()]
            },
            0.0,
            period,
            720,
        )
        .map_err(|(t, p, why)| RobotError::Field {
            field: "gait.amplitude_deg".into(),
            value: format!("{}", g.amplitude_deg),
            allowed: format!(
                "an arc the five-bar reaches: at L_s = {:.1} mm (d0 = {:.1} mm) with bias {}° it leaves the workspace at t = {:.4} s, θ1 = {:.2}°, C = ({:.1}, {:.1}) mm: {why}",
                self.spring.free_length_m * 1e3,
                d0 * 1e3,
                g.bias_deg,
                t,
                stroke.at(t).angle.to_degrees(),
                p[0] * 1e3,
                p[1] * 1e3
            ),
        })
    }

    /// Build the engine model.
    pub fn build(&self, opt: &BuildOptions) -> Result<RobotModel, RobotError> {
        let g = &opt.gait;
        check_gait(g, &[GaitKind::Stroke], STROKE_ONLY)?;
        if opt.joint_model.unwrap_or(self.simulation.joint_model) == JointModel::Servo {
            return Err(RobotError::Field {
                field: "simulation.joint_model".into(),
                value: "servo".into(),
                allowed: "ideal (the five-bar's servos are not modelled as torque sources)".into(),
            });
        }
        let servo = servo_of(&self.servo, g)?;
        self.check_reach(g)?;
        let rho = self.fluid.density_kg_m3;
        let ls = self.spring.free_length_m;
        let slider = self.slider();
        let d0 = slider.d0(ls);
        let (l1, l2) = slider.prbm_lengths(ls); // eqs. (4.14), (4.15)
        let ks = self.strip().prbm_spring(ls); // eq. (4.16)
        let h = &self.head;
        let head = h.builder(rho).body(crate::builder::fluid_on(rho));
        let mut chain = BodyChain::new(head, [-h.cm_to_pivot_m, 0.0], rho);
        let p = &self.plate;
        let plate = chain.push(Segment {
            name: "plate".into(),
            mass: p.mass_kg,
            inertia: p.mass_kg * l1 * l1 / 12.0,
            length: l1,
            cm: 0.5 * l1,
            joint: Joint::Prescribed { channel: 0 },
            fluid: Segment::strip_fluid(
                rho,
                drag_factor(rho, p.friction_coefficient, p.thickness_m * p.height_m),
                p.drag_coefficient,
                l1 * p.height_m,
                p.height_m,
                l1,
                p.added_mass_coefficient,
            ),
        });
        let f = &self.fin;
        let fin = chain.push(Segment {
            name: "fin".into(),
            mass: f.mass_kg,
            inertia: f.mass_kg * f.length_m * f.length_m / 12.0,
            length: l2,
            cm: 0.5 * ls + f.load_arm_m,
            joint: Joint::Spring {
                stiffness: ks,
                damping: self.spring.damping_s * ks,
                rest: 0.0,
            },
            fluid: Segment::strip_fluid(
                rho,
                0.0,
                f.drag_coefficient,
                f.area_m2,
                f.span_m,
                f.length_m,
                f.added_mass_coefficient,
            ),
        });
        let fin_loads = FinLoads {
            trailing_edges: fin_trailing_edge(
                fin,
                [-l2, 0.0],
                rho,
                f.span_m,
                f.trailing_edge_coefficient,
            ),
            vortex_fins: Vec::new(),
        };
        let dynamics = assemble(chain.into_bodies(), opt, &self.fluid, Vec::new(), fin_loads)?;
        let actuators = vec![Actuator {
            body: plate,
            servo,
            transmission: Transmission::Slider {
                mechanism: self.five_bar(),
                pivot: self.mechanism.pivot(),
                radius: d0,
            },
        }];
        let mut warnings = Vec::new();
        let peak = TAU * g.frequency_hz * g.amplitude_deg.to_radians() * g.stroke_ratio.max(1.0);
        let crank_rate = peak * d0 / self.mechanism.crank_m;
        if crank_rate > servo.no_load_speed {
            warnings.push(format!(
                "servo cranks need about {:.0}°/s, above the servos' no-load speed {:.0}°/s (the ideal drive ignores this)",
                crank_rate.to_degrees(),
                servo.no_load_speed.to_degrees()
            ));
        }
        let nd = dynamics.ndof();
        let sim = self.simulation.options();
        Ok(RobotModel {
            dynamics,
            gait: Box::new(Self::stroke(g)),
            actuators,
            mass: self.mass(),
            gravity: self.fluid.gravity_m_s2,
            body_length: self.body_length_m,
            q0: vec![0.0; nd],
            v0: vec![0.0; nd],
            sim,
            warnings,
            fin_first_body: fin,
        })
    }
}
crate::robot_kind!(FishFile, "stiffness-fish");
