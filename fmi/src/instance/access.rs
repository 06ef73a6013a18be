//! The getters and setters of an instance (fmi2Get/SetXXX, fmi3Get/SetXXX after the value
//! references are translated): the checks of [`super::checks`], then the values.

use std::ffi::CString;

use model_description::{VarType, Variable};

use super::checks::api_vr;
use super::{Access, Erased, Instance, Served};
use crate::state_table::{Call, FmuState};
use crate::types::Status;

impl<S: Served> Access for Instance<S> {
    fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Status {
        if let Err(s) = self.prepare_get(Call::GetReal, VarType::Real, vr) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            out[k] = self.run.values.r[r as usize];
        }
        // Only the error state can hold non-finite values (for diagnosis): never under fmi2OK.
        if let Some(k) = out.iter().position(|x| !x.is_finite()) {
            let name = self.spec.variable(VarType::Real, vr[k]).map_or("?", |v| v.name.as_str());
            return self.fail(
                Status::Error,
                self.name(Call::GetReal),
                &format!(
                    "{name} = {} is not finite (state {}): {}",
                    out[k],
                    self.run.state.name_in(self.api()),
                    self.run.state.hint_in(self.api())
                ),
            );
        }
        Status::Ok
    }

    fn get_integer_as(&mut self, call: Call, vr: &[u32], out: &mut [i32]) -> Status {
        if let Err(s) = self.prepare_get(call, VarType::Integer, vr) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            out[k] = self.run.values.i[r as usize];
        }
        Status::Ok
    }

    fn get_boolean(&mut self, vr: &[u32], out: &mut [i32]) -> Status {
        if let Err(s) = self.prepare_get(Call::GetBoolean, VarType::Boolean, vr) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            out[k] = self.run.values.b[r as usize] as i32;
        }
        Status::Ok
    }

    fn get_string(&mut self, vr: &[u32], out: &mut [*const std::ffi::c_char]) -> Status {
        if let Err(s) = self.prepare_get(Call::GetString, VarType::String, vr) {
            return s;
        }
        // The returned pointers stay valid until the next fmi2GetString call.
        self.string_cache.clear();
        for &r in vr {
            self.string_cache.push(CString::new(self.run.values.s[r as usize].replace('\0', "")).unwrap_or_default());
        }
        for (k, c) in self.string_cache.iter().enumerate() {
            out[k] = c.as_ptr();
        }
        Status::Ok
    }

    fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Status {
        let f = self.name(Call::SetReal);
        let r = self.validate_set(Call::SetReal, VarType::Real, vr, v, |s, var, x| {
            if !x.is_finite() {
                return Err(s.fail(
                    Status::Error,
                    f,
                    &format!(
                        "value {x} for variable {} (valueReference {}) is not a finite number",
                        var.name,
                        api_vr(s.api(), var)
                    ),
                ));
            }
            // A continuous-time state set after initialization is checked as fmi2SetContinuousStates
            // checks it (finite); its start value has the declared range.
            if s.model.is_some() && s.state_index(var).is_some() {
                return Ok(());
            }
            s.check_range(f, var, x)
        });
        if let Err(s) = r {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.run.values.r[r as usize] = v[k];
        }
        // Model Exchange after initialization: a state is set in the model's state vector (the
        // importer's x), from which the outputs are computed.
        if Self::ME && matches!(self.run.state, FmuState::EventMode | FmuState::ContinuousTimeMode) {
            for (k, &r) in vr.iter().enumerate() {
                let j = self.spec.variable(VarType::Real, r).and_then(|var| self.state_index(var));
                if let (Some(j), Some(x)) = (j, self.model.as_mut().and_then(S::states)) {
                    x[j] = v[k];
                }
            }
        }
        self.run.dirty = true;
        Status::Ok
    }

    fn set_integer_as(&mut self, call: Call, vr: &[u32], v: &[i32]) -> Status {
        let f = self.name(call);
        let check = |s: &Self, var: &Variable, x: i32| {
            s.check_range(f, var, x as f64)?;
            s.check_item(f, var, x)
        };
        if let Err(s) = self.validate_set(call, VarType::Integer, vr, v, check) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.run.values.i[r as usize] = v[k];
        }
        self.run.dirty = true;
        Status::Ok
    }

    fn set_boolean(&mut self, vr: &[u32], v: &[i32]) -> Status {
        if let Err(s) = self.validate_set(Call::SetBoolean, VarType::Boolean, vr, v, |_, _, _| Ok(())) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.run.values.b[r as usize] = v[k] != 0;
        }
        self.run.dirty = true;
        Status::Ok
    }

    fn set_string(&mut self, vr: &[u32], v: &[String]) -> Status {
        let idx: Vec<usize> = (0..vr.len()).collect();
        if let Err(s) = self.validate_set(Call::SetString, VarType::String, vr, &idx, |_, _, _| Ok(())) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.run.values.s[r as usize] = v[k].clone();
        }
        self.run.dirty = true;
        Status::Ok
    }
}
