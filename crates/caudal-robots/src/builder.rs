//! The shared pieces every robot kind is assembled from: the head ([`HeadBuilder`]), a chain
//! of rigid bodies behind it ([`BodyChain`], [`Segment`]), the segmented trapezoid fin and its
//! trailing edge ([`FinBuilder`]), the five-bar of the `[mechanism]` table ([`FiveBarSpec`]),
//! the servos ([`servo_of`]) and the engine model around them ([`assemble`]).
//!
//! Frames as in [`crate::chain`]: every body's `x` axis points forward; a tail body's frame
//! sits at its front joint and the body extends to `(−length, 0)`.

use crate::error::{check_positive, check_range, RobotError};
use crate::gait::{GaitKind, GaitSpec};
use crate::model::{fin_trailing_edge, BuildOptions};
use crate::spec::{FinSpec, FluidSpec, JointModel, ServoSpec};
use caudal_core::foil::FoilConfig;
use caudal_core::hydro::{drag_factor, strip_added_mass};
use caudal_core::mechanism::FiveBar;
use caudal_core::multibody::plate_added_mass;
use caudal_core::{
    BaseMode, Body, BodyFluid, Dynamics, Joint, Model, Servo, Tether, TrailingEdge, VortexFin,
};
use serde::Deserialize;

/// The factor that switches every fluid load off in vacuum (density 0).
pub fn fluid_on(density: f64) -> f64 {
    if density > 0.0 {
        1.0
    } else {
        0.0
    }
}

/// The head: the floating base, its mass centre at its frame's origin.
#[derive(Clone, Debug)]
pub struct HeadBuilder {
    mass: f64,
    inertia: f64,
    nose: f64,
    fluid: BodyFluid,
}

impl HeadBuilder {
    /// A head of mass `mass` (kg) and yaw inertia `inertia` (kg·m²) whose nose is `nose` (m)
    /// ahead of its mass centre; no fluid loads until they are added.
    pub fn new(mass: f64, inertia: f64, nose: f64) -> Self {
        Self {
            mass,
            inertia,
            nose,
            fluid: BodyFluid {
                drag_x: 0.0,
                drag_y: 0.0,
                added_x: 0.0,
                added_y: 0.0,
                added_yaw: 0.0,
            },
        }
    }

    /// Quadratic drag: axial `½ρ C_f S_x`, lateral `½ρ C_d S_y` (eqs. 3.12, 4.32).
    pub fn drag(
        mut self,
        density: f64,
        friction: f64,
        area_x: f64,
        drag: f64,
        area_y: f64,
    ) -> Self {
        self.fluid.drag_x = drag_factor(density, friction, area_x);
        self.fluid.drag_y = drag_factor(density, drag, area_y);
        self
    }

    /// Added mass in surge, sway and yaw given directly (e.g. from Lamb's factors, eq. 3.10).
    pub fn added_mass(mut self, x: f64, y: f64, yaw: f64) -> Self {
        self.fluid.added_x = x;
        self.fluid.added_y = y;
        self.fluid.added_yaw = yaw;
        self
    }

    /// Added mass of a slender head: a strip of span `height` and length `length` in sway
    /// (eq. 4.31), its yaw part that of a uniform rod, none in surge.
    pub fn slender(mut self, density: f64, height: f64, length: f64, coefficient: f64) -> Self {
        let ay = strip_added_mass(density, height, length, coefficient);
        self.fluid.added_x = 0.0;
        self.fluid.added_y = ay;
        self.fluid.added_yaw = ay * length * length / 12.0;
        self
    }

    /// The engine body (`on` scales the fluid loads, see [`fluid_on`]).
    pub fn body(self, on: f64) -> Body {
        Body {
            name: "head".into(),
            mass: self.mass,
            inertia: self.inertia,
            parent: 0,
            joint_in_parent: [0.0, 0.0],
            cm: [0.0, 0.0],
            tip: [self.nose, 0.0],
            joint: Joint::Base,
            fluid: self.fluid.scaled(on),
        }
    }
}

/// One rigid body of the tail: its frame at its front joint, extending `length` aft.
#[derive(Clone, Debug)]
pub struct Segment {
    /// Body name.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Yaw inertia about the mass centre, kg·m².
    pub inertia: f64,
    /// Joint-to-tip length, m.
    pub length: f64,
    /// Mass centre aft of the joint, m.
    pub cm: f64,
    /// The joint at its front.
    pub joint: Joint,
    /// Fluid loads (unscaled; the chain applies [`fluid_on`]).
    pub fluid: BodyFluid,
}

impl Segment {
    /// Loads of a strip with lateral drag `½ρ C_d area` and sway added mass of a strip of
    /// span `span` and length `length` (eqs. 3.15, 3.17); `axial_drag` along it.
    pub fn strip_fluid(
        density: f64,
        axial_drag: f64,
        drag: f64,
        area: f64,
        span: f64,
        length: f64,
        added_mass_coefficient: f64,
    ) -> BodyFluid {
        BodyFluid {
            drag_x: axial_drag,
            drag_y: drag_factor(density, drag, area),
            added_x: 0.0,
            added_y: strip_added_mass(density, span, length, added_mass_coefficient),
            added_yaw: 0.0,
        }
    }
}

/// The bodies of a robot from the head backwards, each hung on the tip of the one before.
#[derive(Clone, Debug)]
pub struct BodyChain {
    bodies: Vec<Body>,
    prev_tip: [f64; 2],
    on: f64,
}

impl BodyChain {
    /// A chain starting at `head` whose first tail joint sits at `rear_joint` in the head's
    /// frame; `density` switches the fluid loads of the bodies pushed later.
    pub fn new(head: Body, rear_joint: [f64; 2], density: f64) -> Self {
        Self {
            bodies: vec![head],
            prev_tip: rear_joint,
            on: fluid_on(density),
        }
    }

    /// Append `s` behind the last body; returns its index.
    pub fn push(&mut self, s: Segment) -> usize {
        let parent = self.bodies.len() - 1;
        self.bodies.push(Body {
            name: s.name,
            mass: s.mass,
            inertia: s.inertia,
            parent,
            joint_in_parent: self.prev_tip,
            cm: [-s.cm, 0.0],
            tip: [-s.length, 0.0],
            joint: s.joint,
            fluid: s.fluid.scaled(self.on),
        });
        self.prev_tip = [-s.length, 0.0];
        parent + 1
    }

    /// Number of bodies so far.
    pub fn len(&self) -> usize {
        self.bodies.len()
    }

    /// Whether the chain is empty (never: it starts with the head).
    pub fn is_empty(&self) -> bool {
        self.bodies.is_empty()
    }

    /// Index of the last body.
    pub fn last(&self) -> usize {
        self.bodies.len() - 1
    }

    /// The bodies.
    pub fn into_bodies(self) -> Vec<Body> {
        self.bodies
    }
}

/// Where a fin strip's mass centre and added-mass span sit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StripLumping {
    /// At the trapezoid strip's centroid (τᵢ of eqs. 3.7–3.8), the plate's thickness in the
    /// inertia: the tadpole's fin (chapter 3).
    Centroid,
    /// At the strip's middle, span the mean of its edges: the bistable fish's fin.
    Midpoint,
}

/// How a fin's fluid loads are modelled (`fin.fluid`).
#[derive(Clone, Copy, Debug, Deserialize, serde::Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum FinFluid {
    /// Quasi-steady strips: Morison drag and strip added mass (eq. 3.17), the thesis's model.
    #[default]
    Strip,
    /// The unsteady lumped-vortex model of the fin's camber line with a free wake
    /// ([`caudal_core::foil`]), times the local span and a finite-span factor.
    Vortex,
}

/// `[fin.vortex]`: settings of the vortex fin (`fin.fluid = "vortex"`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct VortexFinSpec {
    /// Panels per fin segment.
    pub panels_per_segment: usize,
    /// Foil steps (shed wake vortices) per beat cycle: the loads are held between steps.
    pub steps_per_cycle: usize,
    /// Beat cycles of wake kept behind the fin (older vortices are dropped).
    pub wake_cycles: f64,
    /// Factor on the 2-D loads per span for the fin's finite span; default `AR/(AR+2)`
    /// (the lifting-line lift slope's ratio to 2-D), `AR = b²/S` with `b` the larger span.
    pub load_factor: Option<f64>,
    /// Core radius of the wake vortices as a fraction of the fin's length (Scully core).
    pub core_radius_chords: f64,
}

impl Default for VortexFinSpec {
    fn default() -> Self {
        Self {
            panels_per_segment: 2,
            steps_per_cycle: 200,
            wake_cycles: 2.0,
            load_factor: None,
            core_radius_chords: 0.02,
        }
    }
}

impl VortexFinSpec {
    /// Check every value against its allowed range (`fin.vortex.*`), and that the trailing-edge
    /// term is off with a vortex fin (its wake already sheds the momentum).
    pub fn validate(&self, fluid: FinFluid, trailing_edge: f64) -> Result<(), RobotError> {
        let count = |field: &str, v: usize, lo: usize, hi: usize| {
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(RobotError::field(
                    field,
                    v as f64,
                    format!("{lo} ≤ {field} ≤ {hi}"),
                ))
            }
        };
        count(
            "fin.vortex.panels_per_segment",
            self.panels_per_segment,
            1,
            16,
        )?;
        count("fin.vortex.steps_per_cycle", self.steps_per_cycle, 10, 5000)?;
        check_range("fin.vortex.wake_cycles", self.wake_cycles, 0.1, 50.0)?;
        check_range(
            "fin.vortex.core_radius_chords",
            self.core_radius_chords,
            0.0,
            0.5,
        )?;
        if let Some(k) = self.load_factor {
            check_positive("fin.vortex.load_factor", k, 1.0)?;
        }
        if fluid == FinFluid::Vortex && trailing_edge > 0.0 {
            return Err(RobotError::field(
                "fin.trailing_edge_coefficient",
                trailing_edge,
                "0 with fin.fluid = \"vortex\" (the vortex wake already sheds the momentum)",
            ));
        }
        Ok(())
    }
}

/// The fluid loads a fin adds beside its bodies' own: Lighthill's trailing edge and the
/// vortex fin, each when asked for.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FinLoads {
    /// Trailing edges.
    pub trailing_edges: Vec<TrailingEdge>,
    /// Vortex fins.
    pub vortex_fins: Vec<VortexFin>,
}

/// A trapezoid plate fin cut into `segments` equal strips joined by torsional springs
/// `k = E I / ℓ` (eq. 3.19) with damping `c k` (eq. 3.20), as in Fig. 3.15.
#[derive(Clone, Debug, PartialEq)]
pub struct FinBuilder {
    /// Span at the root (L₁), m.
    pub root_span: f64,
    /// Span at the tip (L₂), m.
    pub tip_span: f64,
    /// Root-to-tip length L, m.
    pub length: f64,
    /// Plate thickness, m.
    pub thickness: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus: f64,
    /// Plate density, kg/m³.
    pub density: f64,
    /// Number of strips q.
    pub segments: usize,
    /// Stiffness-proportional damping c_k, s.
    pub damping_s: f64,
    /// Strip drag coefficient.
    pub drag_coefficient: f64,
    /// Strip added-mass coefficient.
    pub added_mass_coefficient: f64,
    /// Trailing-edge coefficient (0: off).
    pub trailing_edge_coefficient: f64,
    /// Where a strip's mass and span sit.
    pub lumping: StripLumping,
    /// Fluid model.
    pub fluid: FinFluid,
    /// Vortex-fin settings (with [`FinFluid::Vortex`]).
    pub vortex: VortexFinSpec,
}

impl FinBuilder {
    /// Span at distance `s` from the root, m.
    pub fn span(&self, s: f64) -> f64 {
        self.root_span + (self.tip_span - self.root_span) * s / self.length
    }

    /// Plate mass, kg.
    pub fn mass(&self) -> f64 {
        self.density * self.thickness * 0.5 * (self.root_span + self.tip_span) * self.length
    }

    /// Finite-span factor of the vortex fin's 2-D loads.
    pub fn vortex_load_factor(&self) -> f64 {
        self.vortex.load_factor.unwrap_or_else(|| {
            let b = self.root_span.max(self.tip_span);
            let area = 0.5 * (self.root_span + self.tip_span) * self.length;
            let ar = b * b / area;
            ar / (ar + 2.0)
        })
    }

    /// Append the strips behind the last body of `chain` (its first strip's index is the
    /// chain's length before) and return the loads beside the strips': the trailing edge
    /// (Lighthill's term) if it is on, the vortex fin if asked for (its bodies then carry the
    /// flat plate's lumped added mass and no lateral drag; see [`caudal_core::multibody`]).
    /// `frequency_hz` sets the vortex fin's step interval.
    pub fn attach(&self, chain: &mut BodyChain, fluid_density: f64, frequency_hz: f64) -> FinLoads {
        let first = chain.len();
        let q = self.segments;
        let vortex = self.fluid == FinFluid::Vortex && fluid_density > 0.0;
        let lf = self.vortex_load_factor();
        let zeta = self.length / q as f64;
        let span = |s: f64| self.span(s);
        let t = self.thickness;
        for i in 0..q {
            let (ha, hb) = (span(i as f64 * zeta), span((i + 1) as f64 * zeta));
            let area = 0.5 * zeta * (ha + hb);
            let mass = self.density * t * area;
            let k = strip_hinge_stiffness(i, zeta, &span, self.youngs_modulus, t);
            let (cm, h_strip, inertia) = match self.lumping {
                StripLumping::Centroid => {
                    // Centroid of the trapezoid strip from its front edge (τᵢ of eqs. 3.7–3.8).
                    let tau = if ha + hb > 0.0 {
                        zeta * (ha + 2.0 * hb) / (3.0 * (ha + hb))
                    } else {
                        0.5 * zeta
                    };
                    let h_cm = ha + (hb - ha) * tau / zeta;
                    (tau, h_cm, mass * (zeta * zeta + t.powi(2)) / 12.0)
                }
                StripLumping::Midpoint => (0.5 * zeta, 0.5 * (ha + hb), mass * zeta * zeta / 12.0),
            };
            let mut fluid = Segment::strip_fluid(
                fluid_density,
                0.0,
                self.drag_coefficient,
                area, // eq. (3.17)
                h_strip,
                zeta,
                self.added_mass_coefficient,
            );
            if vortex {
                let (s0, s1) = (i as f64 * zeta, (i + 1) as f64 * zeta);
                fluid.drag_y = 0.0;
                fluid.added_y =
                    lf * 0.5 * (ha + hb) * plate_added_mass(fluid_density, self.length, s0, s1);
            }
            chain.push(Segment {
                name: format!("fin{}", i + 1),
                mass,
                inertia,
                length: zeta,
                cm,
                joint: Joint::Spring {
                    stiffness: k,
                    damping: self.damping_s * k, // eq. (3.20)
                    rest: 0.0,
                },
                fluid,
            });
        }
        let mut vortex_fins = Vec::new();
        if vortex {
            let v = &self.vortex;
            let ppb = v.panels_per_segment;
            let n = q * ppb;
            let panel = self.length / n as f64;
            let spans = (0..n)
                .map(|j| lf * self.span((j as f64 + 0.5) * panel))
                .collect();
            let wake = (v.wake_cycles * v.steps_per_cycle as f64).ceil() as usize;
            let mut config = FoilConfig::new(n, fluid_density, [0.0, 0.0], self.length);
            config.core = caudal_core::foil::VortexCore::Scully {
                radius: v.core_radius_chords * self.length,
            };
            config.planned_steps = wake + 2;
            vortex_fins.push(VortexFin {
                bodies: (first..first + q).collect(),
                panels_per_body: ppb,
                spans,
                interval: 1.0 / (frequency_hz.max(1e-3) * v.steps_per_cycle as f64),
                wake_vortices: wake,
                config,
            });
        }
        FinLoads {
            trailing_edges: fin_trailing_edge(
                chain.last(),
                [-zeta, 0.0],
                fluid_density,
                self.tip_span,
                self.trailing_edge_coefficient,
            ),
            vortex_fins,
        }
    }
}

impl FinSpec {
    /// The fin as the shared fin builder, strips lumped at their centroids (chapter 3).
    pub fn builder(&self) -> FinBuilder {
        FinBuilder {
            root_span: self.leading_edge_m,
            tip_span: self.trailing_edge_m,
            length: self.length_m,
            thickness: self.thickness_m,
            youngs_modulus: self.youngs_modulus_pa,
            density: self.density_kg_m3,
            segments: self.segments,
            damping_s: self.damping_s,
            drag_coefficient: self.drag_coefficient,
            added_mass_coefficient: self.added_mass_coefficient,
            trailing_edge_coefficient: self.trailing_edge_coefficient,
            lumping: StripLumping::Centroid,
            fluid: self.fluid,
            vortex: self.vortex,
        }
    }
}

/// Stiffness of hinge `i` (at s = iζ) of a plate of thickness `t` and span `span(s)` cut into
/// strips of length `ζ`: the hinge lumps the bending flexibility between the centres of the
/// strips it joins (the root hinge: from the root to the first centre), so k = E I / ℓ with
/// ℓ = ζ (ζ/2 at the root) and I = w t³/12 at the middle of that interval: the midpoint rule,
/// second-order convergent in the number of strips (eq. 3.19 with the interval explicit).
pub fn strip_hinge_stiffness(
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

/// The five-bar of a `[mechanism]` table, the same keys in every robot file: servo axes at
/// `(0, ∓servo_half_spacing_m)` in the mechanism frame (origin between the axes, `x` aft),
/// cranks `crank_m`, couplers `coupler_m`, the tail's driven pivot `pivot_offset_m` aft of the
/// origin, and optional limits of the two servo angles φ₁ (servo A) and φ₂ (servo B).
/// Whether the cranks cross is the layout's (open in chapter 4, crossed in chapter 5).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(try_from = "FiveBarKeys")]
pub struct FiveBarSpec {
    /// Crank length (d₁ of chapter 4, L₁ of chapter 5), m.
    pub crank_m: f64,
    /// Coupler length (d₂, L₂), m.
    pub coupler_m: f64,
    /// Servo axes at `(0, ∓a)` in the mechanism frame (a = 10 mm in chapter 4; y_A, y_C =
    /// ∓40 mm in chapter 5), m.
    pub servo_half_spacing_m: f64,
    /// From the mechanism origin aft to the tail's driven pivot (δ of chapter 4; d₁ of
    /// chapter 5, the spine's start), m.
    pub pivot_offset_m: f64,
    /// Lower limit of φ₁, degrees (absent: none; −86° in eq. 4.13).
    pub phi1_min_deg: Option<f64>,
    /// Upper limit of φ₁, degrees (absent: none; θ₁ < 77° in Sec. 5.2.1).
    pub phi1_max_deg: Option<f64>,
    /// Lower limit of φ₂, degrees (absent: none; θ₂ > −77°).
    pub phi2_min_deg: Option<f64>,
    /// Upper limit of φ₂, degrees (absent: none; 86°).
    pub phi2_max_deg: Option<f64>,
}

/// The keys of `[mechanism]` as written, the renamed ones included so that they are refused
/// with their new names.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FiveBarKeys {
    crank_m: Option<f64>,
    coupler_m: Option<f64>,
    servo_half_spacing_m: Option<f64>,
    pivot_offset_m: Option<f64>,
    phi1_min_deg: Option<f64>,
    phi1_max_deg: Option<f64>,
    phi2_min_deg: Option<f64>,
    phi2_max_deg: Option<f64>,
    servo_y_m: Option<f64>,
    spine_offset_m: Option<f64>,
    theta1_max_deg: Option<f64>,
    theta2_min_deg: Option<f64>,
}

/// Keys of `[mechanism]` that were renamed when every robot's five-bar got the same keys.
pub const RENAMED_FIVE_BAR_KEYS: [(&str, &str); 4] = [
    ("servo_y_m", "servo_half_spacing_m"),
    ("spine_offset_m", "pivot_offset_m"),
    ("theta1_max_deg", "phi1_max_deg"),
    ("theta2_min_deg", "phi2_min_deg"),
];

/// A `[mechanism]` table that does not describe a five-bar.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FiveBarKeyError {
    /// A key of an older robot file, now named differently.
    #[error("mechanism.{old} is now mechanism.{new} (every robot's five-bar has the keys crank_m, coupler_m, servo_half_spacing_m, pivot_offset_m and optional phi1_min_deg, phi1_max_deg, phi2_min_deg, phi2_max_deg)")]
    Renamed {
        /// The key found.
        old: &'static str,
        /// Its name now.
        new: &'static str,
    },
    /// A required key is absent.
    #[error("missing field `{0}` in [mechanism]")]
    Missing(&'static str),
}

impl TryFrom<FiveBarKeys> for FiveBarSpec {
    type Error = FiveBarKeyError;
    fn try_from(k: FiveBarKeys) -> Result<Self, Self::Error> {
        let old = [
            k.servo_y_m,
            k.spine_offset_m,
            k.theta1_max_deg,
            k.theta2_min_deg,
        ];
        for ((o, n), v) in RENAMED_FIVE_BAR_KEYS.iter().zip(old) {
            if v.is_some() {
                return Err(FiveBarKeyError::Renamed { old: o, new: n });
            }
        }
        let need = |v: Option<f64>, name| v.ok_or(FiveBarKeyError::Missing(name));
        Ok(Self {
            crank_m: need(k.crank_m, "crank_m")?,
            coupler_m: need(k.coupler_m, "coupler_m")?,
            servo_half_spacing_m: need(k.servo_half_spacing_m, "servo_half_spacing_m")?,
            pivot_offset_m: need(k.pivot_offset_m, "pivot_offset_m")?,
            phi1_min_deg: k.phi1_min_deg,
            phi1_max_deg: k.phi1_max_deg,
            phi2_min_deg: k.phi2_min_deg,
            phi2_max_deg: k.phi2_max_deg,
        })
    }
}

impl FiveBarSpec {
    /// The engine's mechanism; `crossed` for the "X" linkage of chapter 5 (eq. 5.4).
    pub fn five_bar(&self, crossed: bool) -> FiveBar {
        let rad = |v: Option<f64>, none: f64| v.map_or(none, f64::to_radians);
        FiveBar {
            a1: [0.0, -self.servo_half_spacing_m],
            b1: [0.0, self.servo_half_spacing_m],
            crank: self.crank_m,
            coupler: self.coupler_m,
            phi1_min: rad(self.phi1_min_deg, f64::NEG_INFINITY),
            phi1_max: rad(self.phi1_max_deg, f64::INFINITY),
            phi2_min: rad(self.phi2_min_deg, f64::NEG_INFINITY),
            phi2_max: rad(self.phi2_max_deg, f64::INFINITY),
            crossed,
            torque_angle: caudal_core::mechanism::TorqueAngle::VirtualWork,
        }
    }

    /// The driven pivot in the mechanism frame, m.
    pub fn pivot(&self) -> [f64; 2] {
        [self.pivot_offset_m, 0.0]
    }

    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), RobotError> {
        check_positive("mechanism.crank_m", self.crank_m, 10.0)?;
        check_positive("mechanism.coupler_m", self.coupler_m, 10.0)?;
        check_positive(
            "mechanism.servo_half_spacing_m",
            self.servo_half_spacing_m,
            10.0,
        )?;
        check_range("mechanism.pivot_offset_m", self.pivot_offset_m, -1.0, 1.0)?;
        for (n, v) in [
            ("mechanism.phi1_min_deg", self.phi1_min_deg),
            ("mechanism.phi1_max_deg", self.phi1_max_deg),
            ("mechanism.phi2_min_deg", self.phi2_min_deg),
            ("mechanism.phi2_max_deg", self.phi2_max_deg),
        ] {
            if let Some(v) = v {
                check_range(n, v, -180.0, 180.0)?;
            }
        }
        Ok(())
    }
}

/// The servos of the file as an engine servo, after checking that they reach the gait's
/// frequency (`servo.max_frequency_hz`).
pub fn servo_of(spec: &ServoSpec, g: &GaitSpec) -> Result<Servo, RobotError> {
    if g.frequency_hz > spec.max_frequency_hz {
        return Err(RobotError::Field {
            field: "frequency_hz".into(),
            value: format!("{}", g.frequency_hz),
            allowed: format!(
                "the servos reach at most servo.max_frequency_hz = {} Hz (0 < frequency_hz ≤ {})",
                spec.max_frequency_hz, spec.max_frequency_hz
            ),
        });
    }
    Ok(spec.servo())
}

/// Check the gait's ranges and that its kind is one of `kinds` (`allowed` says which, and
/// why, in the message).
pub fn check_gait(g: &GaitSpec, kinds: &[GaitKind], allowed: &str) -> Result<(), RobotError> {
    g.validate("gait")?;
    if !kinds.contains(&g.kind) {
        return Err(RobotError::Field {
            field: "gait.kind".into(),
            value: format!("{:?}", g.kind).to_lowercase(),
            allowed: allowed.into(),
        });
    }
    Ok(())
}

/// The engine model of `bodies` in the file's water (the current from the options if set),
/// the head floating or clamped (thrust test) as the options say.
pub fn assemble(
    bodies: Vec<Body>,
    opt: &BuildOptions,
    fluid: &FluidSpec,
    tethers: Vec<Tether>,
    fin: FinLoads,
) -> Result<Dynamics, RobotError> {
    let FinLoads {
        trailing_edges,
        vortex_fins,
    } = fin;
    let current = opt.current_m_s.unwrap_or(fluid.current_m_s);
    Ok(Dynamics::new(Model {
        bodies,
        base: if opt.thrust_test {
            BaseMode::Clamped
        } else {
            BaseMode::Floating
        },
        current: [current, 0.0],
        head_force: [0.0, 0.0],
        point_loads: Vec::new(),
        tethers,
        trailing_edges,
        vortex_fins,
    })?)
}

/// A servo-driven joint on gait channel `channel`: ideal position control (the angle is the
/// command) or the servo model with its position loop and torque–speed limits.
pub fn servo_joint(model: JointModel, channel: usize, servo: Servo) -> Joint {
    match model {
        JointModel::Ideal => Joint::Prescribed { channel },
        JointModel::Servo => Joint::Servo { channel, servo },
    }
}
