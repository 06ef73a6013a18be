//! The units the FMUs of this project may use ([`UNITS`]): the one table that the check of a
//! variable table, the FMI 2.0 and 3.0 `<UnitDefinitions>` and the FMI 3.0 `<Float64Type>`s are
//! written from.

use crate::ModelInfo;

/// A unit: its name, its SI base-unit exponents (kg, m, s, A, rad; the others of FMI, K, mol and
/// cd, are 0 in every unit of the project) and the FMI 3.0 `<Float64Type>` its variables are
/// declared with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitDef {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub rad: i32,
    /// The name of the FMI 3.0 `Float64Type` (the `declaredType` of the variables of the unit).
    pub type_name: &'static str,
    /// The `quantity` of that `Float64Type`.
    pub quantity: &'static str,
}

/// A row of [`UNITS`]: name, exponents of kg, m, s, A and rad, `Float64Type` name and quantity.
const fn unit(name: &'static str, exponents: [i32; 5], type_name: &'static str, quantity: &'static str) -> UnitDef {
    let [kg, m, s, a, rad] = exponents;
    UnitDef { name, kg, m, s, a, rad, type_name, quantity }
}

/// Every unit the FMUs of this project may use: [`ModelInfo::check`] accepts exactly these, and
/// the writers declare those of them the variables use ([`ModelInfo::used_units`]), in this order.
/// A new unit is added here and nowhere else.
pub const UNITS: &[UnitDef] = &[
    unit("rad", [0, 0, 0, 0, 1], "Angle", "Angle"),
    unit("rad/s", [0, 0, -1, 0, 1], "AngularVelocity", "AngularVelocity"),
    unit("rad/s2", [0, 0, -2, 0, 1], "AngularAcceleration", "AngularAcceleration"),
    unit("N.m", [1, 2, -2, 0, 0], "Torque", "Torque"),
    unit("N", [1, 1, -2, 0, 0], "Force", "Force"),
    unit("J", [1, 2, -2, 0, 0], "Energy", "Energy"),
    unit("V", [1, 2, -3, -1, 0], "Voltage", "ElectricPotential"),
    unit("A", [0, 0, 0, 1, 0], "Current", "ElectricCurrent"),
    unit("A/s", [0, 0, -1, 1, 0], "CurrentRate", "ElectricCurrentRate"),
    unit("kg", [1, 0, 0, 0, 0], "Mass", "Mass"),
    unit("m", [0, 1, 0, 0, 0], "Length", "Length"),
    unit("m/s", [0, 1, -1, 0, 0], "Velocity", "Velocity"),
    unit("m/s2", [0, 1, -2, 0, 0], "Acceleration", "Acceleration"),
    unit("kg.m2", [1, 2, 0, 0, 0], "MomentOfInertia", "MomentOfInertia"),
    unit("s", [0, 0, 1, 0, 0], "Time", "Time"),
    unit("Hz", [0, 0, -1, 0, 0], "Frequency", "Frequency"),
    unit("Ohm", [1, 2, -3, -2, 0], "Resistance", "Resistance"),
    unit("H", [1, 2, -2, -2, 0], "Inductance", "Inductance"),
    unit("V/(rad/s)", [1, 2, -2, -1, -1], "BackEmfConstant", "BackEmfConstant"),
    unit("N.m/A", [1, 2, -2, -1, 0], "TorqueConstant", "TorqueConstant"),
    unit("N.m.s/rad", [1, 2, -1, 0, -1], "RotationalDamping", "RotationalDampingConstant"),
    unit("N.m/rad", [1, 2, -2, 0, -1], "RotationalStiffness", "RotationalSpringConstant"),
    unit("1", [0, 0, 0, 0, 0], "Dimensionless", "Dimensionless"),
];

/// The definition of the unit named `name`, if the project has one.
pub(crate) fn unit_def(name: &str) -> Option<&'static UnitDef> {
    UNITS.iter().find(|u| u.name == name)
}

impl ModelInfo {
    /// The units used by the variables, in the order of [`UNITS`].
    pub fn used_units(&self) -> Vec<UnitDef> {
        UNITS.iter().filter(|u| self.variables.iter().any(|v| v.unit == Some(u.name))).copied().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::{UnitDef, UNITS};
    use crate::test_info::info;
    use crate::{ModelInfo, Start, Variable};

    /// The elements `<tag .../>` or `<tag ...>` inside `<section>...</section>` of `xml`, each as
    /// its (attribute, value) pairs in document order.
    fn elements(xml: &str, section: &str, tag: &str) -> Vec<Vec<(String, String)>> {
        let Some(start) = xml.find(&format!("<{section}>")) else { return Vec::new() };
        let body = &xml[start..xml.find(&format!("</{section}>")).expect("section closed")];
        body.split(&format!("<{tag}"))
            .skip(1)
            .filter(|e| e.starts_with([' ', '/', '>']))
            .map(|e| {
                let attrs = &e[..e.find('>').expect("element closed")];
                attrs
                    .split('"')
                    .collect::<Vec<_>>()
                    .chunks(2)
                    .filter(|kv| kv.len() == 2)
                    .map(|kv| (kv[0].trim().trim_end_matches('=').to_string(), kv[1].to_string()))
                    .collect()
            })
            .collect()
    }

    fn pairs(list: &[(&str, String)]) -> Vec<(String, String)> {
        list.iter().map(|(k, v)| (k.to_string(), v.clone())).collect()
    }

    /// The nonzero base-unit exponents of `u` as `<BaseUnit>` attributes.
    fn exponents(u: &UnitDef) -> Vec<(String, String)> {
        let all = [("kg", u.kg), ("m", u.m), ("s", u.s), ("A", u.a), ("rad", u.rad)];
        pairs(&all.iter().filter(|(_, e)| *e != 0).map(|(k, e)| (*k, e.to_string())).collect::<Vec<_>>())
    }

    fn assert_writers_declare_the_used_units(info: &ModelInfo) {
        let used: Vec<&UnitDef> =
            UNITS.iter().filter(|u| info.variables.iter().any(|v| v.unit == Some(u.name))).collect();
        // Every unit a variable names is a row of the table.
        for v in &info.variables {
            assert!(v.unit.is_none_or(|n| used.iter().any(|u| u.name == n)), "{}", v.name);
        }
        let names: Vec<Vec<(String, String)>> = used.iter().map(|u| pairs(&[("name", u.name.to_string())])).collect();
        let base_units: Vec<_> = used.iter().map(|u| exponents(u)).collect();
        for xml in [info.to_xml().unwrap(), info.to_xml3().unwrap()] {
            assert_eq!(elements(&xml, "UnitDefinitions", "Unit"), names, "{xml}");
            assert_eq!(elements(&xml, "UnitDefinitions", "BaseUnit"), base_units, "{xml}");
        }
        let float64_types: Vec<_> = used
            .iter()
            .map(|u| pairs(&[("name", u.type_name.into()), ("quantity", u.quantity.into()), ("unit", u.name.into())]))
            .collect();
        assert_eq!(elements(&info.to_xml3().unwrap(), "TypeDefinitions", "Float64Type"), float64_types);
    }

    #[test]
    fn both_writers_declare_exactly_the_units_of_the_table_that_the_variables_use() {
        let some = info();
        assert!(some.variables.iter().any(|v| v.unit.is_some()));
        assert_writers_declare_the_used_units(&some);
        // One parameter of every unit of the table besides those of the demo table.
        let mut every = info();
        let n = every.count(crate::VarType::Real) as u32;
        for (i, u) in UNITS.iter().enumerate() {
            every
                .variables
                .push(Variable::real(&format!("p{i}"), n + i as u32, "probe").parameter(Start::Real(1.0)).unit(u.name));
        }
        assert_writers_declare_the_used_units(&every);
        assert_eq!(every.used_units(), UNITS);
    }
}
