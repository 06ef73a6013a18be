//! The FMI 3.0 view of a variable table: one value-reference space for all types, derived from
//! the per-type value references of the declaration (so an FMI 2.0 Real keeps its number):
//!
//! | FMI 2.0 type | FMI 3.0 type | FMI 3.0 value reference |
//! |---|---|---|
//! | Real | Float64 | the Real value reference (0, 1, ...) |
//! | Integer with an enumeration | Enumeration (fmi3Get/SetInt64) | [`INTEGER_BASE`] + the Integer value reference |
//! | other Integer | Int32 | [`INTEGER_BASE`] + the Integer value reference |
//! | Boolean | Boolean | [`BOOLEAN_BASE`] + the Boolean value reference |
//! | String | String | [`STRING_BASE`] + the String value reference |
//! | (none) | Float64 `time`, causality="independent" | [`TIME_VR`] |

use crate::units::unit_def;
use crate::{ModelInfo, VarType, Variable};

/// First FMI 3.0 value reference of the Integer (Int32 and Enumeration) variables.
pub const INTEGER_BASE: u32 = 10_000;
/// First FMI 3.0 value reference of the Boolean variables.
pub const BOOLEAN_BASE: u32 = 20_000;
/// First FMI 3.0 value reference of the String variables.
pub const STRING_BASE: u32 = 30_000;
/// The value reference of the independent variable `time`.
pub const TIME_VR: u32 = 40_000;
/// Most variables of one type the mapping has room for.
pub const BLOCK: u32 = 10_000;

/// The FMI 3.0 type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fmi3Type {
    Float64,
    Int32,
    Enumeration,
    Boolean,
    String,
}

impl Fmi3Type {
    pub fn as_str(self) -> &'static str {
        match self {
            Fmi3Type::Float64 => "Float64",
            Fmi3Type::Int32 => "Int32",
            Fmi3Type::Enumeration => "Enumeration",
            Fmi3Type::Boolean => "Boolean",
            Fmi3Type::String => "String",
        }
    }
}

pub fn type_of(v: &Variable) -> Fmi3Type {
    match v.ty {
        VarType::Real => Fmi3Type::Float64,
        VarType::Integer if v.enumeration.is_some() => Fmi3Type::Enumeration,
        VarType::Integer => Fmi3Type::Int32,
        VarType::Boolean => Fmi3Type::Boolean,
        VarType::String => Fmi3Type::String,
    }
}

/// The base of the FMI 3.0 value references of the FMI 2.0 type `ty`.
pub fn base(ty: VarType) -> u32 {
    match ty {
        VarType::Real => 0,
        VarType::Integer => INTEGER_BASE,
        VarType::Boolean => BOOLEAN_BASE,
        VarType::String => STRING_BASE,
    }
}

/// The FMI 3.0 value reference of a variable.
pub fn vr(v: &Variable) -> u32 {
    base(v.ty) + v.vr
}

/// The FMI 2.0 type and per-type value reference behind an FMI 3.0 value reference (`None`
/// for `time` and for numbers outside the four blocks; the variable may still not exist).
pub fn split(vr: u32) -> Option<(VarType, u32)> {
    match vr {
        0..INTEGER_BASE => Some((VarType::Real, vr)),
        INTEGER_BASE..BOOLEAN_BASE => Some((VarType::Integer, vr - INTEGER_BASE)),
        BOOLEAN_BASE..STRING_BASE => Some((VarType::Boolean, vr - BOOLEAN_BASE)),
        STRING_BASE..TIME_VR => Some((VarType::String, vr - STRING_BASE)),
        _ => None,
    }
}

/// The variable with FMI 3.0 value reference `vr`.
pub fn variable(info: &ModelInfo, vr: u32) -> Option<&Variable> {
    split(vr).and_then(|(ty, k)| info.variable(ty, k))
}

/// The `Float64Type` (name, quantity) the variables of a unit are declared with, from
/// [`crate::UNITS`]; ("Float64", "Float64") for a unit the project does not define.
pub fn float64_type(unit: &str) -> (&'static str, &'static str) {
    unit_def(unit).map_or(("Float64", "Float64"), |u| (u.type_name, u.quantity))
}
