//! The checks of the values an importer sets and of the variables it reads: value references,
//! causality and variability per state, ranges, finiteness; every message names the variable,
//! the value and what to do.

use model_description::{Causality, Initial, VarType, Variability, Variable};

use super::{Erased, Instance, Served};
use crate::model::{ModelSpec, Values};
use crate::state_table::{Api, Call, FmuState};
use crate::types::Status;

/// The name of a variable type in the messages of `api`.
pub(crate) fn type_name(api: Api, ty: VarType) -> &'static str {
    match (api, ty) {
        (Api::Fmi2, t) => t.as_str(),
        (Api::Fmi3, VarType::Real) => "Float64",
        (Api::Fmi3, VarType::Integer) => "Int32/Enumeration",
        (Api::Fmi3, t) => t.as_str(),
    }
}

/// The value reference of a variable as the importer of `api` knows it.
pub(crate) fn api_vr(api: Api, v: &Variable) -> u32 {
    match api {
        Api::Fmi2 => v.vr,
        Api::Fmi3 => model_description::fmi3::vr(v),
    }
}

pub(super) fn describe(api: Api, v: &Variable) -> String {
    format!(
        "variable {} (valueReference {}, causality={}, variability={})",
        v.name,
        api_vr(api, v),
        v.causality.as_str(),
        v.variability.as_str()
    )
}

pub(super) fn unit_suffix(v: &Variable) -> String {
    v.unit.map(|u| format!(" {u}")).unwrap_or_default()
}

/// A number as written in messages: plain for everyday magnitudes, with an exponent otherwise
/// (1e308, not 309 digits).
fn fmt_num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn fmt_bound(b: Option<f64>, neg: bool) -> String {
    match b {
        Some(x) => fmt_num(x),
        None if neg => "-inf".into(),
        None => "inf".into(),
    }
}

/// The range check of a value: `Err(message)` naming the variable, the value and its range.
pub(super) fn range_error(v: &Variable, x: f64) -> Option<String> {
    let below = v.min.is_some_and(|lo| x < lo);
    let above = v.max.is_some_and(|hi| x > hi);
    if !(below || above) {
        return None;
    }
    let (side, bound) = if below { ("below its min", v.min) } else { ("above its max", v.max) };
    Some(format!(
        "value {} of variable {} is {side} = {}{u} (allowed range [{}, {}]{u})",
        fmt_num(x),
        v.name,
        fmt_bound(bound, below),
        fmt_bound(v.min, true),
        fmt_bound(v.max, false),
        u = unit_suffix(v)
    ))
}

/// Variables whose values the importer sets (so their ranges hold in every valid state).
pub(super) fn importer_set(v: &Variable) -> bool {
    matches!(v.causality, Causality::Parameter | Causality::Input)
}

/// The first variable of `spec` whose value in `values` violates its declared type range, if
/// `which` selects it; `Err(message)`.
pub(super) fn check_values(
    api: Api,
    spec: &ModelSpec,
    values: &Values,
    which: impl Fn(&Variable) -> bool,
) -> Result<(), String> {
    for v in spec.info.variables.iter().filter(|v| which(v)) {
        let x = match v.ty {
            VarType::Real => values.r[v.vr as usize],
            VarType::Integer => values.i[v.vr as usize] as f64,
            _ => continue,
        };
        if !x.is_finite() {
            return Err(format!("{} = {x} is not finite", describe(api, v)));
        }
        if let Some(e) = range_error(v, x) {
            return Err(e);
        }
    }
    Ok(())
}

pub(super) fn same_shape(spec: &ModelSpec, v: &Values) -> bool {
    v.r.len() == spec.count(VarType::Real)
        && v.i.len() == spec.count(VarType::Integer)
        && v.b.len() == spec.count(VarType::Boolean)
        && v.s.len() == spec.count(VarType::String)
}

impl<S: Served> Instance<S> {
    pub(super) fn lookup(&self, function: &str, ty: VarType, vr: u32) -> Result<&'static Variable, Status> {
        match self.spec.variable(ty, vr) {
            Some(v) => Ok(v),
            None => {
                let n = self.spec.count(ty);
                Err(self.fail(
                    Status::Error,
                    function,
                    &format!(
                        "valueReference {vr} is not a {} variable of {} (valid: 0..{})",
                        type_name(self.api(), ty),
                        self.spec.info.model_identifier,
                        n.saturating_sub(1)
                    ),
                ))
            }
        }
    }

    /// The index in the state vector of the continuous-time state `v` (Model Exchange), if it is one.
    pub(crate) fn state_index(&self, v: &Variable) -> Option<usize> {
        let me = self.spec.info.model_exchange.as_ref()?;
        (v.ty == VarType::Real).then(|| me.states.iter().position(|s| *s == v.name)).flatten()
    }

    /// The rules on which variables fmi2SetXXX / fmi3SetXXX may change in which state (FMI 2.0
    /// sections 3.2.3 and 4.2.4 with their footnotes, FMI 3.0 sections 2.3, 3.2 and 4.2); the
    /// state table has already allowed the call itself. Continuous-time states of a Model
    /// Exchange instance: in continuous-time mode in both versions (FMI 2.0 footnote 5), in event
    /// mode in FMI 3.0 ("continuous-time states with reinit = false": these FMUs declare no reinit).
    pub(super) fn check_settable(&self, function: &str, v: &Variable) -> Result<(), Status> {
        let state_var = Self::ME && self.state_index(v).is_some();
        let ok = match self.run.state {
            FmuState::Instantiated => {
                v.variability != Variability::Constant
                    && (matches!(v.initial, Some(Initial::Exact | Initial::Approx)) || v.causality == Causality::Input)
            }
            FmuState::InitializationMode => {
                v.variability != Variability::Constant
                    && (v.initial == Some(Initial::Exact) || v.causality == Causality::Input)
            }
            FmuState::StepComplete | FmuState::EventMode => {
                v.causality == Causality::Input
                    || (v.causality == Causality::Parameter && v.variability == Variability::Tunable)
                    || (self.run.state == FmuState::EventMode && self.api() == Api::Fmi3 && state_var)
            }
            FmuState::ContinuousTimeMode => {
                (v.causality == Causality::Input && v.variability == Variability::Continuous) || state_var
            }
            _ => false,
        };
        if ok {
            return Ok(());
        }
        let why = match self.run.state {
            FmuState::Instantiated | FmuState::InitializationMode => {
                "only inputs, parameters and variables with initial=\"exact\" may be set before initialization ends".to_string()
            }
            FmuState::ContinuousTimeMode => {
                "in continuous-time mode only continuous inputs and continuous-time states may be set; tunable parameters in event mode".to_string()
            }
            FmuState::StepComplete | FmuState::EventMode => format!(
                "after initialization only inputs and tunable parameters may be set; fixed parameters and start values need {}",
                self.name(Call::Reset)
            ),
            s => s.hint_in(self.api()),
        };
        Err(self.fail(
            Status::Error,
            function,
            &format!("cannot set {} in state {}: {why}", describe(self.api(), v), self.run.state.name_in(self.api())),
        ))
    }

    /// An enumeration's value must be one of its items (FMI 3.0 section 2.4.4, min/max of an
    /// Enumeration: of the items, those within [min, max] "are allowed"). FMI 2.0 keeps the
    /// variable an Integer with min/max; the model accepts the same codes only, so the value is
    /// refused when it is set, with the items, rather than at initialization.
    pub(super) fn check_item(&self, function: &str, v: &Variable, x: i32) -> Result<(), Status> {
        let Some(e) = v.enumeration.as_ref() else { return Ok(()) };
        if e.items.iter().any(|it| it.value == x) {
            return Ok(());
        }
        let items: Vec<String> = e.items.iter().map(|it| format!("{} = {}", it.value, it.name)).collect();
        Err(self.fail(
            Status::Error,
            function,
            &format!(
                "value {x} of variable {} is not an item of its enumeration {} ({}); set one of these values",
                v.name,
                e.type_name,
                items.join(", ")
            ),
        ))
    }

    pub(super) fn check_range(&self, function: &str, v: &Variable, x: f64) -> Result<(), Status> {
        match range_error(v, x) {
            Some(e) => Err(self.fail(Status::Error, function, &e)),
            None => Ok(()),
        }
    }

    /// Checks a whole fmi2SetXXX call (state table, each value reference, settable, value) before
    /// anything is stored, so a refused call changes nothing.
    pub(super) fn validate_set<T: Copy>(
        &self,
        call: Call,
        ty: VarType,
        vr: &[u32],
        values: &[T],
        check: impl Fn(&Self, &Variable, T) -> Result<(), Status>,
    ) -> Result<(), Status> {
        let function = self.name(call);
        self.check_count(function, ty, vr.len())?;
        if !call.allowed(self.api(), self.iface(), self.run.state) {
            // Name the first variable, so the message says what could not be set.
            if let Some(&r) = vr.first() {
                self.check_settable(function, self.lookup(function, ty, r)?)?;
            }
            return self.check_call(call);
        }
        for (k, &r) in vr.iter().enumerate() {
            let v = self.lookup(function, ty, r)?;
            self.check_settable(function, v)?;
            check(self, v, values[k])?;
        }
        Ok(())
    }

    /// Reads with the state table, value references and the refresh of direct feedthrough.
    pub(super) fn prepare_get(&mut self, call: Call, ty: VarType, vr: &[u32]) -> Result<(), Status> {
        let function = self.name(call);
        self.check_call(call)?;
        self.check_count(function, ty, vr.len())?;
        for &r in vr {
            let v = self.lookup(function, ty, r)?;
            // Without a model only start values exist (FMI 3.0 reads them in instantiated; after
            // an error before initialization ended the others have no value).
            if self.model.is_none() && v.start.is_none() && self.run.state != FmuState::InitializationMode {
                return Err(self.fail(
                    Status::Error,
                    function,
                    &format!(
                        "{} has no value before initialization (initial=\"{}\", no start value); call {} first",
                        describe(self.api(), v),
                        v.initial.map_or("", |i| i.as_str()),
                        self.name(Call::EnterInitializationMode)
                    ),
                ));
            }
        }
        let st = self.refresh(function);
        if st > Status::Warning {
            return Err(st);
        }
        Ok(())
    }
}
