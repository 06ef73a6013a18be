//! The consistency checks of a variable table ([`ModelInfo::check`]), which every writer runs
//! first, and the additional conditions of the FMI 3.0 mapping.

use std::collections::BTreeSet;

use crate::units::unit_def;
use crate::{fmi3, Causality, Initial, ModelInfo, Start, VarType, Variability};

impl ModelInfo {
    /// Checks the table: unique names, per-type value references 0..n without gaps, legal
    /// causality/variability/initial combinations (FMI 2.0 section 2.2.7), start values where
    /// required and forbidden, start type matching the variable type, known units, derivative
    /// and dependency names that exist.
    pub fn check(&self) -> Result<(), String> {
        let mut names = BTreeSet::new();
        for v in &self.variables {
            if !names.insert(v.name.as_str()) {
                return Err(format!("variable name {} is not unique", v.name));
            }
        }
        for ty in [VarType::Real, VarType::Integer, VarType::Boolean, VarType::String] {
            let mut vrs: Vec<u32> = self.variables.iter().filter(|v| v.ty == ty).map(|v| v.vr).collect();
            vrs.sort_unstable();
            for (i, vr) in vrs.iter().enumerate() {
                if *vr as usize != i {
                    return Err(format!(
                        "{} value references must be 0..{} without gaps or duplicates",
                        ty.as_str(),
                        vrs.len()
                    ));
                }
            }
        }
        use Causality as C;
        use Initial as I;
        use Variability as V;
        for v in &self.variables {
            let legal = matches!(
                (v.causality, v.variability, v.initial),
                (C::Parameter, V::Fixed | V::Tunable, Some(I::Exact))
                    | (C::CalculatedParameter, V::Fixed | V::Tunable, Some(I::Calculated | I::Approx))
                    | (C::Input, V::Discrete | V::Continuous, None)
                    | (C::Output, V::Constant, Some(I::Exact))
                    | (C::Output, V::Discrete | V::Continuous, Some(_))
                    | (C::Local, V::Constant, Some(I::Exact))
                    | (C::Local, V::Fixed | V::Tunable, Some(I::Calculated | I::Approx))
                    | (C::Local, V::Discrete | V::Continuous, Some(_))
                    | (C::Independent, V::Continuous, None)
            );
            if !legal {
                return Err(format!("{}: illegal causality/variability/initial combination", v.name));
            }
            if v.ty != VarType::Real && v.variability == V::Continuous {
                return Err(format!("{}: only Real variables may be continuous", v.name));
            }
            let needs_start = matches!(v.initial, Some(I::Exact | I::Approx)) || v.causality == C::Input;
            if needs_start != v.start.is_some() {
                return Err(format!("{}: start value {}", v.name, if needs_start { "missing" } else { "not allowed" }));
            }
            let type_ok = match (&v.start, v.ty) {
                (None, _) => true,
                (Some(Start::Real(x)), VarType::Real) => x.is_finite(),
                (Some(Start::Integer(_)), VarType::Integer) => true,
                (Some(Start::Boolean(_)), VarType::Boolean) => true,
                (Some(Start::String(_)), VarType::String) => true,
                _ => false,
            };
            if !type_ok {
                return Err(format!("{}: start value of the wrong type or not finite", v.name));
            }
            if let Some(u) = v.unit {
                if unit_def(u).is_none() {
                    return Err(format!("{}: unit {u} has no definition", v.name));
                }
            }
            if let Some(s) = &v.derivative_of {
                if self.by_name(s).is_none() {
                    return Err(format!("{}: derivative of unknown state {s}", v.name));
                }
            }
            for d in v.depends_on.iter().chain(v.initial_depends_on.iter()).flatten() {
                if self.by_name(d).is_none() {
                    return Err(format!("{}: dependency on unknown variable {d}", v.name));
                }
            }
            if let (Some(lo), Some(Start::Real(x))) = (v.min, &v.start) {
                if *x < lo {
                    return Err(format!("{}: start below min", v.name));
                }
            }
            if let (Some(hi), Some(Start::Real(x))) = (v.max, &v.start) {
                if *x > hi {
                    return Err(format!("{}: start above max", v.name));
                }
            }
        }
        if let Some(me) = &self.model_exchange {
            for s in &me.states {
                let state = self.by_name(s).ok_or_else(|| format!("Model Exchange state {s} is no variable"))?;
                if state.ty != VarType::Real || state.variability != Variability::Continuous {
                    return Err(format!("Model Exchange state {s} must be a continuous Real"));
                }
                let n = self.variables.iter().filter(|d| d.derivative_of.as_deref() == Some(s.as_str())).count();
                if n != 1 {
                    return Err(format!("Model Exchange state {s} has {n} derivative variables (needs exactly one)"));
                }
            }
            for z in &me.event_indicators {
                let v = self.by_name(z).ok_or_else(|| format!("event indicator {z} is no variable"))?;
                if v.ty != VarType::Real || v.variability != Variability::Continuous {
                    return Err(format!("event indicator {z} must be a continuous Real"));
                }
            }
        }
        // The knowns of ModelStructure Outputs and Derivatives: inputs, the continuous states
        // (Model Exchange) and the independent variable (FMI 2.0 section 2.2.8, FMI 3.0 section
        // 2.4.8); a parameter or another output is no known there.
        let states = self.model_exchange.iter().flat_map(|me| &me.states).collect::<Vec<_>>();
        for v in &self.variables {
            for d in v.depends_on.iter().flatten() {
                let known = self.by_name(d).is_some_and(|k| {
                    matches!(k.causality, Causality::Input | Causality::Independent) || states.contains(&d)
                });
                if !known {
                    return Err(format!(
                        "{}: dependency on {d}, which is neither an input nor a Model Exchange state \
                         (the knowns of ModelStructure Outputs and Derivatives); move it to \
                         initial_depends_on or declare {d} a state",
                        v.name
                    ));
                }
            }
        }
        // FMI 3.0's parameter knowns: every name a parameter; a Model Exchange FMU says which
        // parameters each output and state derivative depends on (explicitly or through its
        // initial_depends_on), so that no FMI 3.0 list omits one.
        for v in &self.variables {
            for d in v.param_depends_on.iter().flatten() {
                if !self.by_name(d).is_some_and(|k| k.causality == Causality::Parameter) {
                    return Err(format!("{}: param_depends_on names {d}, which is no parameter", v.name));
                }
            }
            let unknown = v.causality == Causality::Output || v.derivative_of.is_some();
            if self.model_exchange.is_some()
                && unknown
                && v.param_depends_on.is_none()
                && v.initial_depends_on.is_none()
            {
                return Err(format!(
                    "{}: a Model Exchange FMU's output or state derivative needs param_depends_on (the parameters it \
                     depends on, FMI 3.0 knowns) or initial_depends_on",
                    v.name
                ));
            }
        }
        Ok(())
    }

    /// The conditions of the FMI 3.0 description beyond [`ModelInfo::check`]: every type fits its
    /// value-reference block of [`fmi3`] and each enumeration lists its start value. (Every unit
    /// that passes [`ModelInfo::check`] has its `Float64Type` in [`crate::UNITS`].)
    pub(crate) fn check_fmi3(&self) -> Result<(), String> {
        self.check()?;
        for ty in [VarType::Real, VarType::Integer, VarType::Boolean, VarType::String] {
            if self.count(ty) as u32 > fmi3::BLOCK {
                return Err(format!(
                    "more than {} {} variables do not fit the FMI 3.0 value references",
                    fmi3::BLOCK,
                    ty.as_str()
                ));
            }
        }
        for v in &self.variables {
            if let Some(e) = &v.enumeration {
                if v.ty != VarType::Integer {
                    return Err(format!("{}: only an Integer can be an enumeration", v.name));
                }
                let start = v.start_integer();
                if v.start.is_some() && !e.items.iter().any(|i| i.value == start) {
                    return Err(format!("{}: start value {start} is no item of {}", v.name, e.type_name));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::test_info::info;
    use crate::Variability;

    #[test]
    fn check_rejects_inconsistent_tables() {
        info().check().unwrap();
        let mut a = info();
        a.variables[3].vr = 7;
        assert!(a.check().unwrap_err().contains("without gaps"));
        let mut b = info();
        b.variables[0].start = None;
        assert!(b.check().unwrap_err().contains("start value missing"));
        let mut c = info();
        c.variables[1].name = "u".into();
        assert!(c.check().unwrap_err().contains("not unique"));
        let mut d = info();
        d.variables[4].variability = Variability::Continuous;
        assert!(d.check().unwrap_err().contains("illegal"));
        let mut e = info();
        e.variables[0].unit = Some("furlong");
        assert!(e.check().unwrap_err().contains("furlong"));
        let mut f = info();
        f.variables[3].depends_on = Some(vec!["nothing".into()]);
        assert!(f.check().unwrap_err().contains("nothing"));
        // A parameter is a known of InitialUnknowns only, not of Outputs (FMI 2.0 section 2.2.8).
        let mut g = info();
        g.variables[3].depends_on = Some(vec!["k".into()]);
        let e = g.check().unwrap_err();
        assert!(e.contains("y: dependency on k") && e.contains("neither an input"), "{e}");
    }
}
