//! Table 2-1 link parameters, the base distance `c`, an end-effector point load, and the
//! ten lumped parameters Θ of section 2.1.

use serde::{Deserialize, Serialize};
use std::fmt;

use super::kinematics::Geometry;
use super::Theta;

/// Standard gravity used by the thesis (section 2.1: g = 9.81 m/s²).
pub const GRAVITY: f64 = 9.81;

/// Physical parameters of the robot: Table 2-1, `c` and an optional point load at the end effector.
///
/// Index `i` of each array is link `i + 1` of Fig. 2-1 (links 1, 2 actuated, 3, 4 passive).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotParams {
    /// m_i, link masses (kg).
    pub m: [f64; 4],
    /// a_i, link lengths (m).
    pub a: [f64; 4],
    /// l_i, distance from the lower joint of link i to its centre of mass (m).
    pub l: [f64; 4],
    /// I_i, moment of inertia of link i about its centre of mass (kg·m²).
    pub inertia: [f64; 4],
    /// c, distance between the two motor shafts (m), section 2.1.
    pub c: f64,
    /// g, gravitational acceleration (m/s²).
    pub g: f64,
    /// Point mass at the end effector, i.e. at the tip of link 3 (kg); chapter 5 uses 0.1, 0.161, 0.261.
    pub load_mass: f64,
}

/// A parameter value that makes no physical sense, with the name of the parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamError {
    /// NaN or infinite value.
    NotFinite { name: String, value: f64 },
    /// A mass, length or inertia that must be positive (or non-negative) is not.
    NotPositive { name: String, value: f64, allow_zero: bool },
    /// The two arms cannot be joined at the end effector for any joint angles.
    NotAssemblable { c: f64, reach: f64 },
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::NotFinite { name, value } => write!(f, "parameter {name} = {value} is not a finite number"),
            ParamError::NotPositive { name, value, allow_zero } => {
                write!(f, "parameter {name} = {value} must be {}", if *allow_zero { ">= 0" } else { "> 0" })
            }
            ParamError::NotAssemblable { c, reach } => write!(
                f,
                "geometry cannot be assembled: base distance c = {c} m exceeds the total reach a1+a2+a3+a4 = {reach} m"
            ),
        }
    }
}
impl std::error::Error for ParamError {}

impl Default for RobotParams {
    fn default() -> Self {
        Self::thesis()
    }
}

impl RobotParams {
    /// Table 2-1 with c = 0.4240 m, g = 9.81 m/s² and no load.
    pub fn thesis() -> Self {
        RobotParams {
            m: [0.1950, 0.1950, 0.2538, 0.2538],
            a: [0.4600, 0.4600, 0.4600, 0.4600],
            l: [0.3367, 0.3367, 0.2400, 0.2400],
            inertia: [4.567e-3, 4.567e-3, 8.626e-3, 8.626e-3],
            c: 0.4240,
            g: GRAVITY,
            load_mass: 0.0,
        }
    }

    /// The same robot with a point load `mass` (kg) at the end effector.
    pub fn with_load(mut self, mass: f64) -> Self {
        self.load_mass = mass;
        self
    }

    /// The kinematic part (a_1..a_4, c).
    pub fn geometry(&self) -> Geometry {
        Geometry { a: self.a, c: self.c }
    }

    /// Checks every value; the error names the offending parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        let mut named: Vec<(String, f64, bool)> = Vec::with_capacity(20);
        for i in 0..4 {
            named.push((format!("m{}", i + 1), self.m[i], false));
            named.push((format!("a{}", i + 1), self.a[i], false));
            named.push((format!("l{}", i + 1), self.l[i], true));
            named.push((format!("I{}", i + 1), self.inertia[i], true));
        }
        named.push(("c".into(), self.c, false));
        named.push(("g".into(), self.g, true));
        named.push(("load_mass".into(), self.load_mass, true));
        for (name, value, allow_zero) in named {
            if !value.is_finite() {
                return Err(ParamError::NotFinite { name, value });
            }
            if value < 0.0 || (!allow_zero && value == 0.0) {
                return Err(ParamError::NotPositive { name, value, allow_zero });
            }
        }
        let reach = self.a.iter().sum::<f64>();
        if self.c >= reach {
            return Err(ParamError::NotAssemblable { c: self.c, reach });
        }
        Ok(())
    }

    /// The lumped parameters Θ = [θ1 .. θ10] of section 2.1, including the end-effector load.
    ///
    /// Without load: θ1 = m1 l1² + m3 a1² + I1, θ2 = m2 l2² + m4 a2² + I2, θ3 = m3 l3² + I3,
    /// θ4 = m4 l4² + I4, θ5 = m3 a1 l3, θ6 = m4 a2 l4, θ7 = (m1 l1 + m3 a1) g,
    /// θ8 = (m2 l2 + m4 a2) g, θ9 = m3 l3 g, θ10 = m4 l4 g.
    ///
    /// A point mass m_L at the tip of link 3 (position a1 e(q1) + a3 e(q1+q3)) has kinetic energy
    /// ½ m_L [a1² q̇1² + a3² (q̇1+q̇3)² + 2 a1 a3 cos q3 q̇1 (q̇1+q̇3)] and potential energy
    /// m_L g [a1 sin q1 + a3 sin(q1+q3)]: exactly the structure of θ1, θ3, θ5, θ7, θ9, so the load
    /// adds m_L a1² to θ1, m_L a3² to θ3, m_L a1 a3 to θ5, m_L a1 g to θ7 and m_L a3 g to θ9.
    pub fn theta(&self) -> Theta {
        let (m, a, l, i, g) = (self.m, self.a, self.l, self.inertia, self.g);
        let ml = self.load_mass;
        Theta::from_column_slice(&[
            m[0] * l[0] * l[0] + m[2] * a[0] * a[0] + i[0] + ml * a[0] * a[0],
            m[1] * l[1] * l[1] + m[3] * a[1] * a[1] + i[1],
            m[2] * l[2] * l[2] + i[2] + ml * a[2] * a[2],
            m[3] * l[3] * l[3] + i[3],
            m[2] * a[0] * l[2] + ml * a[0] * a[2],
            m[3] * a[1] * l[3],
            (m[0] * l[0] + m[2] * a[0] + ml * a[0]) * g,
            (m[1] * l[1] + m[3] * a[1]) * g,
            (m[2] * l[2] + ml * a[2]) * g,
            m[3] * l[3] * g,
        ])
    }
}
