//! What is measured ([`Quantity`]) and what is fitted ([`Coefficient`]): names, units, the
//! thesis's equations and symbols, and `NAME=VALUE` assignments of coefficients.

use super::IdentifyError;
use caudal_core::Trajectory;
use caudal_robots::error::check_range;
use caudal_robots::{RobotError, RobotFile};
use serde::Deserialize;

/// The measured quantity, i.e. which of eqs. 3.22, 3.23, 4.34 is minimised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Fin-tip lateral displacement in the head frame, m, on the thrust rig (eq. 3.22).
    FinTipDisplacement,
    /// Rig reaction along the head axis, N, on the thrust rig (eq. 3.23).
    Thrust,
    /// Forward swimming speed, m/s, free swimming (eq. 4.34).
    Speed,
}

impl Quantity {
    /// The name used in identification files.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::FinTipDisplacement => "fin_tip_displacement",
            Quantity::Thrust => "thrust",
            Quantity::Speed => "speed",
        }
    }
    /// The column of the measurement CSV file.
    pub fn column(self) -> &'static str {
        match self {
            Quantity::FinTipDisplacement => "fin_tip_lateral_m",
            Quantity::Thrust => "thrust_n",
            Quantity::Speed => "forward_speed_m_s",
        }
    }
    /// Unit of the quantity (and of its RMSE).
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::FinTipDisplacement => "m",
            Quantity::Thrust => "N",
            Quantity::Speed => "m/s",
        }
    }
    /// The thesis's equation for this objective.
    pub fn equation(self) -> &'static str {
        match self {
            Quantity::FinTipDisplacement => "3.22",
            Quantity::Thrust => "3.23",
            Quantity::Speed => "4.34",
        }
    }
    /// Whether the head is clamped on the thrust rig (Fig. 3.6) for this quantity.
    pub fn thrust_test(self) -> bool {
        !matches!(self, Quantity::Speed)
    }
    /// The simulated series of this quantity.
    pub fn series(self, t: &Trajectory) -> &[f64] {
        match self {
            Quantity::FinTipDisplacement => &t.tip_lateral,
            Quantity::Thrust => &t.thrust,
            Quantity::Speed => &t.u,
        }
    }
}

/// A hydrodynamic coefficient of the robot file that can be identified.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Coefficient {
    /// `fin.drag_coefficient`, C_df.
    FinDrag,
    /// `fin.added_mass_coefficient`, C_mf.
    FinAddedMass,
    /// `tail.drag_coefficient`, C_d1.
    TailDrag,
    /// `tail.friction_coefficient`, C_f1.
    TailFriction,
    /// `tail.added_mass_coefficient`, C_m1.
    TailAddedMass,
}

impl Coefficient {
    /// Every coefficient, in file order.
    pub const ALL: [Coefficient; 5] = [
        Coefficient::FinDrag,
        Coefficient::FinAddedMass,
        Coefficient::TailDrag,
        Coefficient::TailFriction,
        Coefficient::TailAddedMass,
    ];
    /// Dotted key in the robot file, e.g. `fin.drag_coefficient`.
    pub fn name(self) -> &'static str {
        match self {
            Coefficient::FinDrag => "fin.drag_coefficient",
            Coefficient::FinAddedMass => "fin.added_mass_coefficient",
            Coefficient::TailDrag => "tail.drag_coefficient",
            Coefficient::TailFriction => "tail.friction_coefficient",
            Coefficient::TailAddedMass => "tail.added_mass_coefficient",
        }
    }
    /// The thesis's symbol, e.g. `C_df`.
    pub fn symbol(self) -> &'static str {
        match self {
            Coefficient::FinDrag => "C_df",
            Coefficient::FinAddedMass => "C_mf",
            Coefficient::TailDrag => "C_d1",
            Coefficient::TailFriction => "C_f1",
            Coefficient::TailAddedMass => "C_m1",
        }
    }
    /// The coefficient with this dotted name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name.trim())
    }
    /// Range the robot file allows.
    pub fn allowed(self) -> (f64, f64) {
        (0.0, 10.0)
    }
    /// Its value in `robot`.
    pub fn get(self, robot: &RobotFile) -> f64 {
        match self {
            Coefficient::FinDrag => robot.fin.drag_coefficient,
            Coefficient::FinAddedMass => robot.fin.added_mass_coefficient,
            Coefficient::TailDrag => robot.tail.drag_coefficient,
            Coefficient::TailFriction => robot.tail.friction_coefficient,
            Coefficient::TailAddedMass => robot.tail.added_mass_coefficient,
        }
    }
    /// Set it in `robot` after checking its range (the error names the field).
    pub fn set(self, robot: &mut RobotFile, v: f64) -> Result<(), RobotError> {
        let (lo, hi) = self.allowed();
        check_range(self.name(), v, lo, hi)?;
        match self {
            Coefficient::FinDrag => robot.fin.drag_coefficient = v,
            Coefficient::FinAddedMass => robot.fin.added_mass_coefficient = v,
            Coefficient::TailDrag => robot.tail.drag_coefficient = v,
            Coefficient::TailFriction => robot.tail.friction_coefficient = v,
            Coefficient::TailAddedMass => robot.tail.added_mass_coefficient = v,
        }
        Ok(())
    }
}

impl std::fmt::Display for Coefficient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A copy of `robot` with the given coefficients set (each range-checked).
pub fn with_coefficients(
    robot: &RobotFile,
    values: &[(Coefficient, f64)],
) -> Result<RobotFile, RobotError> {
    let mut r = robot.clone();
    for &(c, v) in values {
        c.set(&mut r, v)?;
    }
    Ok(r)
}

/// Parse `C1=V1,C2=V2` (dotted names) into coefficient values.
pub fn parse_assignments(text: &str) -> Result<Vec<(Coefficient, f64)>, IdentifyError> {
    let mut out: Vec<(Coefficient, f64)> = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, value) = part.split_once('=').ok_or_else(|| {
            IdentifyError::field(
                "--synthesize",
                part,
                "a list NAME=VALUE,NAME=VALUE, e.g. fin.drag_coefficient=2.0,fin.added_mass_coefficient=0.1",
            )
        })?;
        let c = Coefficient::from_name(name).ok_or_else(|| {
            IdentifyError::field(
                "--synthesize",
                name.trim(),
                format!("one of {}", names_list()),
            )
        })?;
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| IdentifyError::field(c.name(), value.trim(), "a number"))?;
        let (lo, hi) = c.allowed();
        check_range(c.name(), v, lo, hi)?;
        if out.iter().any(|(o, _)| *o == c) {
            return Err(IdentifyError::field(
                "--synthesize",
                c.name(),
                "each coefficient once",
            ));
        }
        out.push((c, v));
    }
    if out.is_empty() {
        return Err(IdentifyError::field(
            "--synthesize",
            text,
            "at least one NAME=VALUE",
        ));
    }
    Ok(out)
}

pub(super) fn names_list() -> String {
    Coefficient::ALL.map(|c| c.name()).join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments() {
        let a =
            parse_assignments("fin.drag_coefficient=2, fin.added_mass_coefficient = 0.1").unwrap();
        assert_eq!(
            a,
            vec![
                (Coefficient::FinDrag, 2.0),
                (Coefficient::FinAddedMass, 0.1)
            ]
        );
        assert!(parse_assignments("fin.drag=2").is_err());
        let e = parse_assignments("fin.drag_coefficient=-1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fin.drag_coefficient"), "{e}");
    }
}
