//! [`ModelSpec`]: a model's variable table with its GUID and the lookups every call needs,
//! computed once.

use std::any::TypeId;

use model_description::{self as md, ModelInfo, VarType};

use super::key::VariableKey;
use super::Values;

/// A model's variable table plus its GUID and the lookups the C layer needs at every call,
/// computed once.
pub struct ModelSpec {
    pub info: ModelInfo,
    pub guid: String,
    /// Per type (Real, Integer, Boolean, String): the index in `info.variables` of each value
    /// reference.
    by_vr: [Vec<usize>; 4],
    /// The value references of the Real outputs and locals (checked finite after each computation).
    computed_reals: Vec<u32>,
    /// Per index in `info.variables`: the [`VariableKey::id`] of its family's key (`None`: declared
    /// without one, or a table not declared by [`super::declare::Declaration`]) and its 0-based
    /// index in the family.
    pub(crate) members: Vec<(Option<u32>, usize)>,
    /// The type of the keys, if any variable has one (one key type per model).
    pub(crate) key_type: Option<TypeId>,
}

fn type_slot(ty: VarType) -> usize {
    match ty {
        VarType::Real => 0,
        VarType::Integer => 1,
        VarType::Boolean => 2,
        VarType::String => 3,
    }
}

impl ModelSpec {
    /// Checks the table (panics on an inconsistent table: a programming error caught by the
    /// crates' unit tests, and inside the FFI caught by catch_unwind) and computes the GUID.
    pub fn new(info: ModelInfo) -> Self {
        if let Err(e) = info.check() {
            panic!("variable table of {} is inconsistent: {e}", info.model_identifier);
        }
        let guid = info.guid();
        let mut by_vr: [Vec<usize>; 4] = Default::default();
        for ty in [VarType::Real, VarType::Integer, VarType::Boolean, VarType::String] {
            by_vr[type_slot(ty)] = vec![0; info.count(ty)];
        }
        for (k, v) in info.variables.iter().enumerate() {
            by_vr[type_slot(v.ty)][v.vr as usize] = k;
        }
        let computed_reals = info
            .variables
            .iter()
            .filter(|v| v.ty == VarType::Real && matches!(v.causality, md::Causality::Output | md::Causality::Local))
            .map(|v| v.vr)
            .collect();
        let members = vec![(None, 0); info.variables.len()];
        ModelSpec { info, guid, by_vr, computed_reals, members, key_type: None }
    }

    /// The variable of type `ty` with value reference `vr` (constant time).
    pub fn variable(&self, ty: VarType, vr: u32) -> Option<&md::Variable> {
        self.by_vr[type_slot(ty)].get(vr as usize).map(|&k| &self.info.variables[k])
    }

    /// The key of the declared family (e.g. `MotorKey::Tau` for tau1, tau2) and the 0-based index
    /// in it of the variable of type `ty` with value reference `vr`: what a model matches instead
    /// of names. `None` for a variable declared without a key, or keys of another type than `K`.
    pub fn member<K: VariableKey>(&self, ty: VarType, vr: u32) -> Option<(K, usize)> {
        if self.key_type != Some(TypeId::of::<K>()) {
            return None;
        }
        let &k = self.by_vr[type_slot(ty)].get(vr as usize)?;
        let (id, i) = self.members[k];
        Some((K::from_id(id?)?, i))
    }

    /// Number of variables of type `ty`.
    pub fn count(&self, ty: VarType) -> usize {
        self.by_vr[type_slot(ty)].len()
    }

    /// The value references of the Real outputs and locals.
    pub fn computed_reals(&self) -> &[u32] {
        &self.computed_reals
    }

    /// Values holding every start value.
    pub fn start_values(&self) -> Values {
        let info = &self.info;
        let mut v = Values {
            r: vec![0.0; self.count(VarType::Real)],
            i: vec![0; self.count(VarType::Integer)],
            b: vec![false; self.count(VarType::Boolean)],
            s: vec![String::new(); self.count(VarType::String)],
        };
        for var in &info.variables {
            let k = var.vr as usize;
            match var.ty {
                VarType::Real => v.r[k] = var.start_real(),
                VarType::Integer => v.i[k] = var.start_integer(),
                VarType::Boolean => v.b[k] = var.start_boolean(),
                VarType::String => v.s[k] = var.start_string(),
            }
        }
        v
    }
}
