//! The robot file: serde structs with `deny_unknown_fields`, SI units, degrees only in keys
//! ending `_deg`. See `docs/robot-file.md` for the reference and `robots/` for examples.

use crate::error::{check_positive, check_range, RobotError};
use crate::gait::GaitSpec;
use serde::Deserialize;
use std::path::Path;

/// A whole robot file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Short name, e.g. `tadpole-n3`.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Water.
    pub fluid: FluidSpec,
    /// Head (floating base).
    pub head: HeadSpec,
    /// Hydrodynamic coefficients shared by the rigid links (Table 3.2).
    pub tail: TailSpec,
    /// Rigid links from the head backwards, each driven by a servo joint at its front.
    pub links: Vec<LinkSpec>,
    /// Flexible fin at the end of the last link.
    pub fin: FinSpec,
    /// Servo data (Sec. 3.1.1).
    pub servo: ServoSpec,
    /// Default gait.
    #[serde(default)]
    pub gait: GaitSpec,
    /// Default simulation settings.
    #[serde(default)]
    pub simulation: SimulationSpec,
}

/// Water properties.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FluidSpec {
    /// Density ρ, kg/m³ (0: vacuum, no fluid loads at all).
    pub density_kg_m3: f64,
    /// Gravity g for CoT, m/s².
    #[serde(default = "default_g")]
    pub gravity_m_s2: f64,
    /// Uniform current along the world x axis, m/s (negative: against a robot heading +x).
    #[serde(default)]
    pub current_m_s: f64,
}

impl FluidSpec {
    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), RobotError> {
        check_range("fluid.density_kg_m3", self.density_kg_m3, 0.0, 2000.0)?;
        check_positive("fluid.gravity_m_s2", self.gravity_m_s2, 100.0)?;
        check_range("fluid.current_m_s", self.current_m_s, -5.0, 5.0)?;
        Ok(())
    }
}

fn default_g() -> f64 {
    9.81
}

/// What the head's Lamb factors multiply (eq. 3.10 vs the classical form).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum AddedMassBasis {
    /// `A = k m₀`, `k' I₀` as printed in eq. (3.10).
    #[default]
    BodyMass,
    /// `A = k ρ V` with the ellipsoid's volume (classical Lamb form).
    DisplacedFluid,
}

/// The head: an ellipsoid with Kirchhoff added mass and quadratic drag (eqs. 3.9–3.12).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HeadSpec {
    /// Mass m₀, kg.
    pub mass_kg: f64,
    /// Yaw inertia I₀, kg·m².
    pub inertia_kg_m2: f64,
    /// Ellipsoid length (along the swimming axis), m.
    pub length_m: f64,
    /// Ellipsoid width, m.
    pub width_m: f64,
    /// Ellipsoid height, m.
    pub height_m: f64,
    /// Distance from the head's mass centre to the first joint, l₀, m.
    pub joint_offset_m: f64,
    /// Characteristic area for the axial (friction) drag S₀,ₓ, m².
    pub area_x_m2: f64,
    /// Characteristic area for the lateral drag S₀,ᵧ, m².
    pub area_y_m2: f64,
    /// Friction coefficient C_f0.
    pub friction_coefficient: f64,
    /// Drag coefficient C_d0.
    pub drag_coefficient: f64,
    /// Lamb factor k₁ (surge); default: from the ellipsoid.
    #[serde(default)]
    pub lamb_k1: Option<f64>,
    /// Lamb factor k₂ (sway); default: from the ellipsoid.
    #[serde(default)]
    pub lamb_k2: Option<f64>,
    /// Lamb factor k′ (yaw); default 0 (body of revolution about the yaw axis).
    #[serde(default)]
    pub lamb_k_yaw: f64,
    /// What the Lamb factors multiply.
    #[serde(default)]
    pub added_mass_basis: AddedMassBasis,
}

/// Coefficients of the rigid links (Table 3.2).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TailSpec {
    /// Lateral drag coefficient C_d1.
    pub drag_coefficient: f64,
    /// Axial friction coefficient C_f1.
    pub friction_coefficient: f64,
    /// Added-mass coefficient C_m1 (eq. 3.15).
    pub added_mass_coefficient: f64,
}

/// Role of a servo joint.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LinkRole {
    /// Holds the tail's bias angle (the first joint, ±120°).
    Bias,
    /// Oscillates with the gait.
    Undulate,
}

/// One rigid link and the servo joint at its front (Table 3.1).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    /// Role of the joint.
    pub role: LinkRole,
    /// Joint-to-joint length lᵢ, m.
    pub length_m: f64,
    /// Mass mᵢ, kg.
    pub mass_kg: f64,
    /// Yaw inertia Iᵢ about the mass centre, kg·m².
    pub inertia_kg_m2: f64,
    /// Axial area Sᵢ,ₓ, m².
    pub area_x_m2: f64,
    /// Lateral area Sᵢ,ᵧ, m².
    pub area_y_m2: f64,
    /// Section depth hᵢ for added mass (eq. 3.15), m.
    pub depth_m: f64,
    /// Joint range ±, degrees.
    pub range_deg: f64,
    /// Mass centre from the joint along the link, m (default: lᵢ/2).
    #[serde(default)]
    pub cm_offset_m: Option<f64>,
}

/// The flexible fin: a trapezoid split into rigid segments joined by torsional springs
/// (eqs. 3.7, 3.16–3.21).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FinSpec {
    /// Leading-edge span L₁ (at the root), m.
    pub leading_edge_m: f64,
    /// Length L (root to tip), m.
    pub length_m: f64,
    /// Trailing-edge span L₂ (at the tip), m.
    pub trailing_edge_m: f64,
    /// Plate thickness, m.
    pub thickness_m: f64,
    /// Material name (documentation only).
    #[serde(default)]
    pub material: String,
    /// Young's modulus E, Pa.
    pub youngs_modulus_pa: f64,
    /// Material density, kg/m³.
    pub density_kg_m3: f64,
    /// Number of rigid segments q.
    pub segments: usize,
    /// Stiffness-proportional damping constant c_k, s (eq. 3.20).
    pub damping_s: f64,
    /// Segment drag coefficient C_df.
    pub drag_coefficient: f64,
    /// Added-mass coefficient C_mf.
    pub added_mass_coefficient: f64,
    /// Coefficient `C` of the reactive force at the trailing edge (Lighthill's term, added
    /// mass per length `C π ρ L₂²/4`); 0 (the default) leaves it out, as the thesis's Morison
    /// loads do; 1 is slender-body theory.
    #[serde(default)]
    pub trailing_edge_coefficient: f64,
    /// Fluid model of the fin: `"strip"` (default, the thesis's Morison strips) or
    /// `"vortex"` (the unsteady vortex model, settings in `[fin.vortex]`).
    #[serde(default)]
    pub fluid: crate::builder::FinFluid,
    /// `[fin.vortex]`: settings of the vortex fin.
    #[serde(default)]
    pub vortex: crate::builder::VortexFinSpec,
}

impl FinSpec {
    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), RobotError> {
        check_positive("fin.leading_edge_m", self.leading_edge_m, 10.0)?;
        check_positive("fin.length_m", self.length_m, 10.0)?;
        check_range("fin.trailing_edge_m", self.trailing_edge_m, 0.0, 10.0)?;
        check_positive("fin.thickness_m", self.thickness_m, 0.1)?;
        check_positive("fin.youngs_modulus_pa", self.youngs_modulus_pa, 1e13)?;
        check_positive("fin.density_kg_m3", self.density_kg_m3, 3e4)?;
        if self.segments == 0 || self.segments > 64 {
            return Err(RobotError::field(
                "fin.segments",
                self.segments as f64,
                "1 ≤ fin.segments ≤ 64",
            ));
        }
        check_range("fin.damping_s", self.damping_s, 0.0, 10.0)?;
        check_range("fin.drag_coefficient", self.drag_coefficient, 0.0, 10.0)?;
        check_range(
            "fin.added_mass_coefficient",
            self.added_mass_coefficient,
            0.0,
            10.0,
        )?;
        crate::model::check_trailing_edge(self.trailing_edge_coefficient)?;
        self.vortex
            .validate(self.fluid, self.trailing_edge_coefficient)?;
        Ok(())
    }
}

/// The servos (Sec. 3.1.1) and their electrical model.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    /// No-load speed, rpm.
    pub no_load_speed_rpm: f64,
    /// Stall torque, N·m.
    pub stall_torque_n_m: f64,
    /// Supply voltage, V.
    pub supply_voltage_v: f64,
    /// Idle current per servo, A.
    pub idle_current_a: f64,
    /// Highest beat frequency the servos reach (the thesis limits sweeps to 2 Hz), Hz.
    pub max_frequency_hz: f64,
    /// Position-loop gain of the servo model, N·m/rad.
    #[serde(default = "default_kp")]
    pub position_gain_n_m_per_rad: f64,
    /// Rate-loop gain of the servo model, N·m·s/rad.
    #[serde(default = "default_kd")]
    pub rate_gain_n_m_s_per_rad: f64,
}

fn default_kp() -> f64 {
    30.0
}
fn default_kd() -> f64 {
    0.3
}

/// How joints follow commands.
#[derive(Clone, Copy, Debug, Deserialize, serde::Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum JointModel {
    /// Ideal position control: joint angles equal the commands.
    #[default]
    Ideal,
    /// Servo model with position loop and torque–speed limits.
    Servo,
}

/// Default simulation settings.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSpec {
    /// Simulated time, s.
    pub duration_s: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Samples per beat period.
    pub samples_per_cycle: usize,
    /// Joint model.
    pub joint_model: JointModel,
    /// `"step"`: steps end on the samples; `"interpolate"`: samples are interpolated inside
    /// the steps (cheaper where samples are denser than the steps).
    pub sampling: SamplingSpec,
}

/// How samples are taken (`[simulation] sampling`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum SamplingSpec {
    /// Steps end on the samples.
    #[default]
    Step,
    /// Samples interpolated inside the steps.
    Interpolate,
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self {
            duration_s: 20.0,
            rtol: 2e-4,
            atol: 1e-6,
            samples_per_cycle: 40,
            joint_model: JointModel::Ideal,
            sampling: SamplingSpec::Step,
        }
    }
}

impl SimulationSpec {
    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), RobotError> {
        check_positive("simulation.duration_s", self.duration_s, 1e6)?;
        check_range("simulation.rtol", self.rtol, 1e-12, 0.1)?;
        check_positive("simulation.atol", self.atol, 1.0)?;
        if self.samples_per_cycle < 4 || self.samples_per_cycle > 10_000 {
            return Err(RobotError::field(
                "simulation.samples_per_cycle",
                self.samples_per_cycle as f64,
                "4 ≤ simulation.samples_per_cycle ≤ 10000",
            ));
        }
        Ok(())
    }

    /// The engine's simulation options for these settings.
    pub fn options(&self) -> caudal_core::SimOptions {
        caudal_core::SimOptions {
            duration: self.duration_s,
            rtol: self.rtol,
            atol: self.atol,
            samples_per_cycle: self.samples_per_cycle,
            max_step: None,
            shape_cycles: 1.0,
            sampling: match self.sampling {
                SamplingSpec::Step => caudal_core::Sampling::Step,
                SamplingSpec::Interpolate => caudal_core::Sampling::Interpolate,
            },
            ..Default::default()
        }
    }
}

impl ServoSpec {
    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), RobotError> {
        check_positive("servo.no_load_speed_rpm", self.no_load_speed_rpm, 1e5)?;
        check_positive("servo.stall_torque_n_m", self.stall_torque_n_m, 1e4)?;
        check_positive("servo.supply_voltage_v", self.supply_voltage_v, 1e3)?;
        check_range("servo.idle_current_a", self.idle_current_a, 0.0, 100.0)?;
        check_positive("servo.max_frequency_hz", self.max_frequency_hz, 100.0)?;
        check_positive(
            "servo.position_gain_n_m_per_rad",
            self.position_gain_n_m_per_rad,
            1e5,
        )?;
        check_range(
            "servo.rate_gain_n_m_s_per_rad",
            self.rate_gain_n_m_s_per_rad,
            0.0,
            1e4,
        )?;
        Ok(())
    }

    /// The engine's servo (electrical model and position-loop gains).
    pub fn servo(&self) -> caudal_core::Servo {
        caudal_core::Servo {
            stall_torque: self.stall_torque_n_m,
            no_load_speed: self.no_load_speed_rpm * std::f64::consts::TAU / 60.0,
            supply_voltage: self.supply_voltage_v,
            idle_current: self.idle_current_a,
            kp: self.position_gain_n_m_per_rad,
            kd: self.rate_gain_n_m_s_per_rad,
        }
    }
}

/// Parse a robot file from text (`path` only labels errors).
pub fn parse(text: &str, path: &Path) -> Result<RobotFile, RobotError> {
    let f: RobotFile = toml::from_str(text).map_err(|e| RobotError::Parse {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().replace('\n', " "),
    })?;
    f.validate()?;
    Ok(f)
}

/// Read and parse a robot file.
pub fn load(path: &Path) -> Result<RobotFile, RobotError> {
    let text = std::fs::read_to_string(path).map_err(|source| RobotError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

impl RobotFile {
    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), RobotError> {
        self.fluid.validate()?;
        let h = &self.head;
        check_positive("head.mass_kg", h.mass_kg, 1e4)?;
        check_positive("head.inertia_kg_m2", h.inertia_kg_m2, 1e3)?;
        check_positive("head.length_m", h.length_m, 10.0)?;
        check_positive("head.width_m", h.width_m, 10.0)?;
        check_positive("head.height_m", h.height_m, 10.0)?;
        check_range("head.joint_offset_m", h.joint_offset_m, 0.0, 10.0)?;
        check_range("head.area_x_m2", h.area_x_m2, 0.0, 100.0)?;
        check_range("head.area_y_m2", h.area_y_m2, 0.0, 100.0)?;
        check_range(
            "head.friction_coefficient",
            h.friction_coefficient,
            0.0,
            10.0,
        )?;
        check_range("head.drag_coefficient", h.drag_coefficient, 0.0, 10.0)?;
        if let Some(k) = h.lamb_k1 {
            check_range("head.lamb_k1", k, 0.0, 10.0)?;
        }
        if let Some(k) = h.lamb_k2 {
            check_range("head.lamb_k2", k, 0.0, 10.0)?;
        }
        check_range("head.lamb_k_yaw", h.lamb_k_yaw, 0.0, 10.0)?;
        let t = &self.tail;
        check_range("tail.drag_coefficient", t.drag_coefficient, 0.0, 10.0)?;
        check_range(
            "tail.friction_coefficient",
            t.friction_coefficient,
            0.0,
            10.0,
        )?;
        check_range(
            "tail.added_mass_coefficient",
            t.added_mass_coefficient,
            0.0,
            10.0,
        )?;
        if self.links.is_empty() || self.links.len() > 24 {
            return Err(RobotError::field(
                "links",
                self.links.len() as f64,
                "1 to 24 links",
            ));
        }
        for (i, l) in self.links.iter().enumerate() {
            let f = |n: &str| format!("links[{i}].{n}");
            check_positive(&f("length_m"), l.length_m, 10.0)?;
            check_positive(&f("mass_kg"), l.mass_kg, 1e3)?;
            check_positive(&f("inertia_kg_m2"), l.inertia_kg_m2, 1e3)?;
            check_range(&f("area_x_m2"), l.area_x_m2, 0.0, 100.0)?;
            check_range(&f("area_y_m2"), l.area_y_m2, 0.0, 100.0)?;
            check_range(&f("depth_m"), l.depth_m, 0.0, 10.0)?;
            check_range(&f("range_deg"), l.range_deg, 0.0, 180.0)?;
            if let Some(c) = l.cm_offset_m {
                check_range(&f("cm_offset_m"), c, 0.0, l.length_m)?;
            }
        }
        self.fin.validate()?;
        self.servo.validate()?;
        self.simulation.validate()?;
        self.gait.validate("gait")?;
        Ok(())
    }

    /// Robot mass (head, links and fin), kg.
    pub fn mass(&self) -> f64 {
        let fin_mass = self.fin.builder().mass();
        self.head.mass_kg + self.links.iter().map(|l| l.mass_kg).sum::<f64>() + fin_mass
    }

    /// Body length from the nose to the fin tip when straight, m.
    pub fn body_length(&self) -> f64 {
        0.5 * self.head.length_m
            + self.head.joint_offset_m
            + self.links.iter().map(|l| l.length_m).sum::<f64>()
            + self.fin.length_m
    }
}
