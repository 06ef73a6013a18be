//! One declaration per FMU variable.
//!
//! A model declares each variable (or each indexed family of variables, `m{i}` for i = 1..4) once,
//! with a [`Declaration`] builder, bound to the place in the model's typed structs that it
//! configures or reports:
//!
//! * a parameter (or the exact start value of an output) to a field of the configuration `C`,
//! * an input to a field of the input struct `U`,
//! * an output or local to a value computed from the output struct `Y`.
//!
//! From that one call the builder derives the value reference (per type, in declaration order),
//! the start value (read from the default `C` or `U`), the modelDescription entry, the setter
//! into `C`/`U` ([`Declaration::config`], [`Declaration::inputs`]) and the output writer
//! ([`Declaration::write`]). Nothing else in a model names a value reference.
//!
//! In names, descriptions, dependency lists and `derivative_of`, `{i}` stands for the 1-based
//! index of the family member; accessors get the 0-based index.
//!
//! A line whose variables a model tells apart by family (the unknowns and knowns of its analytic
//! Jacobian) names the family's typed key ([`Vars::key`], a [`VariableKey`]); the table gives it
//! back with the 0-based index ([`ModelSpec::member`]).

use model_description::{
    CoSimFlags, DefaultExperiment, EnumItem, Enumeration, ModelExchange, ModelInfo, Start, VarType, Variable,
};

use std::any::TypeId;

use super::key::VariableKey;
use super::{ModelError, ModelSpec, Values};

/// A Rust scalar type that is an FMI 2.0 base type.
pub trait Scalar: Copy + Send + Sync + 'static {
    const TYPE: VarType;
    fn start(self) -> Start;
    fn load(v: &Values, vr: usize) -> Self;
    fn store(self, v: &mut Values, vr: usize);
}

/// `Scalar` for a Rust type stored in the `Values` field `$slot` with the start-value variant `$start`.
macro_rules! scalar {
    ($t:ty, $ty:ident, $start:ident, $slot:ident) => {
        impl Scalar for $t {
            const TYPE: VarType = VarType::$ty;
            fn start(self) -> Start {
                Start::$start(self)
            }
            fn load(v: &Values, vr: usize) -> Self {
                v.$slot[vr]
            }
            fn store(self, v: &mut Values, vr: usize) {
                v.$slot[vr] = self;
            }
        }
    };
}
scalar!(f64, Real, Real, r);
scalar!(i32, Integer, Integer, i);
scalar!(bool, Boolean, Boolean, b);

/// A [`Header`] for the calling model crate (its name and version) with the model's default
/// experiment (stopTime and stepSize in s): `header!("ParallelRobot", DESCRIPTION, DOC, 10.0, 0.8e-3)`.
#[macro_export]
macro_rules! header {
    ($id:expr, $description:expr, $doc:expr, $stop_time:expr, $step_size:expr) => {
        $crate::model::declare::Header {
            model_identifier: $id,
            description: ::std::string::String::from($description),
            crate_name: env!("CARGO_PKG_NAME"),
            version: env!("CARGO_PKG_VERSION"),
            stop_time: $stop_time,
            step_size: $step_size,
            documentation_html: ::std::string::String::from($doc),
            model_exchange: None,
        }
    };
}

/// What a model says about itself besides its variables (the rest of modelDescription.xml).
pub struct Header {
    pub model_identifier: &'static str,
    pub description: String,
    /// The model crate's name and version (`env!("CARGO_PKG_NAME")`, `env!("CARGO_PKG_VERSION")`).
    pub crate_name: &'static str,
    pub version: &'static str,
    /// DefaultExperiment stopTime and stepSize (s).
    pub stop_time: f64,
    pub step_size: f64,
    /// HTML fragment for documentation/index.html.
    pub documentation_html: String,
    /// The Model Exchange interface (states, event indicators), for a model that implements
    /// [`crate::ContinuousModel`]; `None`: co-simulation only.
    pub model_exchange: Option<ModelExchange>,
}

impl Header {
    /// The header with a Model Exchange interface: the states, the event indicators and the
    /// analytic directional derivative.
    pub fn with_model_exchange(self, states: &[&str], event_indicators: &[&str]) -> Self {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
        let me = ModelExchange {
            states: names(states),
            event_indicators: names(event_indicators),
            provides_directional_derivative: true,
        };
        Header { model_exchange: Some(me), ..self }
    }
}

/// The output struct `Y` of a model's computation with the values `extra` the FMU reports
/// besides it (an event indicator, state derivatives): the `Y` of a [`Declaration`] whose
/// getters read `out`'s fields through `Deref` and `extra` by name.
#[derive(Clone, Copy, Debug, Default)]
pub struct Report<T, X> {
    pub out: T,
    pub extra: X,
}

impl<T, X> std::ops::Deref for Report<T, X> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.out
    }
}

/// The members of a family: `n` (indices 1..=n) or `a..=b` (1-based). Accessors get the
/// 0-based index, `{i}` in names the 1-based one.
pub trait Indices {
    /// (first 0-based index, count).
    fn span(self) -> (usize, usize);
}

impl Indices for usize {
    fn span(self) -> (usize, usize) {
        (0, self)
    }
}

impl Indices for std::ops::RangeInclusive<usize> {
    fn span(self) -> (usize, usize) {
        let (a, b) = self.into_inner();
        assert!(a >= 1 && b >= a, "family indices {a}..={b} must be 1-based and non-empty");
        (a - 1, b + 1 - a)
    }
}

/// An accessor of a family member's field: `|c, i| &mut c.m[i]`.
pub type At<S, T> = fn(&mut S, usize) -> &mut T;
/// A getter of a family member's value: `|y, i| y.q[i]`.
pub type Get<Y, T> = fn(&Y, usize) -> T;

type ApplyCfg<C> = Box<dyn Fn(&Values, &mut C) -> Result<(), String> + Send + Sync>;
type ApplyIn<U> = Box<dyn Fn(&Values, &mut U) + Send + Sync>;
type WriteOut<Y> = Box<dyn Fn(&Y, &mut Values) + Send + Sync>;

/// The variables of one model and the setters and writer derived from them.
pub struct Declaration<C, U, Y> {
    defaults: C,
    input_defaults: U,
    variables: Vec<Variable>,
    /// Per variable: its family's key id (`None` until [`Vars::key`] names one) and its 0-based
    /// index ([`ModelSpec::member`]).
    members: Vec<(Option<u32>, usize)>,
    /// The type of the keys named so far (one key type per model).
    key_type: Option<TypeId>,
    next_vr: [u32; 4],
    cfg_ops: Vec<ApplyCfg<C>>,
    in_ops: Vec<ApplyIn<U>>,
    out_ops: Vec<WriteOut<Y>>,
}

fn type_index(t: VarType) -> usize {
    match t {
        VarType::Real => 0,
        VarType::Integer => 1,
        VarType::Boolean => 2,
        VarType::String => 3,
    }
}

fn expand(pattern: &str, i: usize) -> String {
    pattern.replace("{i}", &(i + 1).to_string())
}

impl<C: Clone + Send + Sync + 'static, U: Clone + Send + Sync + 'static, Y: 'static> Declaration<C, U, Y> {
    /// An empty declaration whose start values come from `defaults` (parameters, exact start
    /// values) and `input_defaults` (inputs).
    pub fn new(defaults: C, input_defaults: U) -> Self {
        Declaration {
            defaults,
            input_defaults,
            variables: Vec::new(),
            members: Vec::new(),
            key_type: None,
            next_vr: [0; 4],
            cfg_ops: Vec::new(),
            in_ops: Vec::new(),
            out_ops: Vec::new(),
        }
    }

    /// Appends the family `n` of variables of type `T` named `name` (with `{i}`); returns
    /// (first table index, first vr, the members' 0-based indices).
    fn push<T: Scalar>(&mut self, name: &str, n: impl Indices, description: &str) -> (usize, u32, Vec<usize>) {
        let (base, count) = n.span();
        let idx: Vec<usize> = (base..base + count).collect();
        let names: Vec<(String, String)> = idx.iter().map(|&i| (expand(name, i), expand(description, i))).collect();
        let (first, vr0) = self.push_named::<T>(&names, base);
        (first, vr0, idx)
    }

    /// Appends one variable of type `T` per (name, description), the members of one family from
    /// the 0-based index `base` on; returns (first index, first vr).
    fn push_named<T: Scalar>(&mut self, names: &[(String, String)], base: usize) -> (usize, u32) {
        let first = self.variables.len();
        let t = type_index(T::TYPE);
        let vr0 = self.next_vr[t];
        let n = names.len();
        for (i, (nm, desc)) in names.iter().enumerate() {
            let vr = vr0 + i as u32;
            self.variables.push(match T::TYPE {
                VarType::Real => Variable::real(nm, vr, desc),
                VarType::Integer => Variable::integer(nm, vr, desc),
                VarType::Boolean => Variable::boolean(nm, vr, desc),
                VarType::String => Variable::string(nm, vr, desc),
            });
            self.members.push((None, base + i));
        }
        self.next_vr[t] += n as u32;
        (first, vr0)
    }

    fn vars(&mut self, first: usize, idx: Vec<usize>) -> Vars<'_, C, U, Y> {
        Vars { d: self, first, idx }
    }

    /// A parameter (causality="parameter", variability="fixed", initial="exact") bound to the
    /// configuration field `at(c, i)`; its start value is that field of the defaults.
    pub fn param<T: Scalar>(&mut self, name: &str, n: impl Indices, desc: &str, at: At<C, T>) -> Vars<'_, C, U, Y> {
        let (first, vr0, idx) = self.push::<T>(name, n, desc);
        self.bind_params(first, vr0, idx, at)
    }

    /// Appends one variable of type `T` per (name, description) pair of `names`: a family whose
    /// names or descriptions do not follow one `{i}` pattern; returns what [`Self::push`] does.
    fn push_list<T: Scalar>(&mut self, names: &[(&str, &str)]) -> (usize, u32, Vec<usize>) {
        let owned: Vec<(String, String)> = names.iter().map(|(n, d)| (n.to_string(), d.to_string())).collect();
        let (first, vr0) = self.push_named::<T>(&owned, 0);
        (first, vr0, (0..names.len()).collect())
    }

    /// Parameters with the (name, description) pairs of `names`, bound to `at(c, i)` for the
    /// i-th pair: for families whose names do not follow one `{i}` pattern.
    pub fn param_list<T: Scalar>(&mut self, names: &[(&str, &str)], at: At<C, T>) -> Vars<'_, C, U, Y> {
        let (first, vr0, idx) = self.push_list::<T>(names);
        self.bind_params(first, vr0, idx, at)
    }

    fn bind_params<T: Scalar>(&mut self, first: usize, vr0: u32, idx: Vec<usize>, at: At<C, T>) -> Vars<'_, C, U, Y> {
        for (k, &i) in idx.iter().enumerate() {
            let start = *at(&mut self.defaults.clone(), i);
            self.variables[first + k] = self.variables[first + k].clone().parameter(start.start());
            let vr = vr0 as usize + k;
            self.cfg_ops.push(Box::new(move |v, c| {
                *at(c, i) = T::load(v, vr);
                Ok(())
            }));
        }
        self.vars(first, idx)
    }

    /// An Integer parameter that selects a variant of the enumeration `E`: `codes` lists
    /// (code, variant, meaning). The description lists the codes (after `description`, if not
    /// empty), min/max are the code range, and the setter refuses a code outside the list with a
    /// message that names them. The same list is the FMI 3.0 enumeration type of the parameter:
    /// its name is the parameter's name capitalised, its items are named after the variants
    /// (their `Debug` text) and described by the meanings.
    pub fn param_enum<E: Copy + PartialEq + std::fmt::Debug + Send + Sync + 'static>(
        &mut self,
        name: &str,
        desc: &str,
        at: fn(&mut C) -> &mut E,
        codes: &'static [(i32, E, &'static str)],
    ) -> Vars<'_, C, U, Y> {
        let listed: Vec<String> = codes.iter().map(|(k, _, m)| format!("{k} = {m}")).collect();
        let desc = if desc.is_empty() { listed.join(", ") } else { format!("{desc}: {}", listed.join(", ")) };
        let (first, vr0, idx) = self.push::<i32>(name, 1, &desc);
        let default = *at(&mut self.defaults.clone());
        let start = codes.iter().find(|(_, e, _)| *e == default).map(|(k, _, _)| *k).unwrap_or_else(|| {
            panic!("{name}: the default variant has no code");
        });
        let (lo, hi) = (codes.iter().map(|c| c.0).min().unwrap_or(0), codes.iter().map(|c| c.0).max().unwrap_or(0));
        let enumeration = Enumeration {
            type_name: capitalised(name),
            items: codes
                .iter()
                .map(|(k, e, m)| EnumItem { name: format!("{e:?}"), value: *k, description: m.to_string() })
                .collect(),
        };
        let var = self.variables[first]
            .clone()
            .parameter(Start::Integer(start))
            .min(lo as f64)
            .max(hi as f64)
            .enumeration(enumeration);
        self.variables[first] = var;
        let owned = name.to_string();
        let vr = vr0 as usize;
        self.cfg_ops.push(Box::new(move |v, c| {
            let code = v.i[vr];
            match codes.iter().find(|(k, _, _)| *k == code) {
                Some((_, e, _)) => {
                    *at(c) = *e;
                    Ok(())
                }
                None => {
                    let meanings: Vec<String> = codes.iter().map(|(k, _, m)| format!("{k} ({m})")).collect();
                    Err(format!("parameter {owned} = {code} is not one of {}", meanings.join(", ")))
                }
            }
        }));
        self.vars(first, idx)
    }

    /// An input (causality="input") bound to the input field `at(u, i)`; its start value is that
    /// field of the input defaults.
    pub fn input<T: Scalar>(&mut self, name: &str, n: impl Indices, desc: &str, at: At<U, T>) -> Vars<'_, C, U, Y> {
        let (first, vr0, idx) = self.push::<T>(name, n, desc);
        for (k, &i) in idx.iter().enumerate() {
            let start = *at(&mut self.input_defaults.clone(), i);
            self.variables[first + k] = self.variables[first + k].clone().input(start.start());
            let vr = vr0 as usize + k;
            self.in_ops.push(Box::new(move |v, u| *at(u, i) = T::load(v, vr)));
        }
        self.vars(first, idx)
    }

    /// Binds the computed variables appended at `first` (vr `vr0` on) to `get(y, i)`; marks them
    /// outputs if `output`.
    fn computed<T: Scalar>(
        &mut self,
        (first, vr0, idx): (usize, u32, Vec<usize>),
        get: Get<Y, T>,
        output: bool,
    ) -> Vars<'_, C, U, Y> {
        for (k, &i) in idx.iter().enumerate() {
            if output {
                self.variables[first + k] = self.variables[first + k].clone().output();
            }
            let vr = vr0 as usize + k;
            self.out_ops.push(Box::new(move |y, v| get(y, i).store(v, vr)));
        }
        self.vars(first, idx)
    }

    /// An output (causality="output", initial="calculated") with the value `get(y, i)`.
    pub fn output<T: Scalar>(&mut self, name: &str, n: impl Indices, desc: &str, get: Get<Y, T>) -> Vars<'_, C, U, Y> {
        let pushed = self.push::<T>(name, n, desc);
        self.computed(pushed, get, true)
    }

    /// Outputs with the (name, description) pairs of `names`, the i-th with the value `get(y, i)`:
    /// the [`Self::param_list`] of outputs.
    pub fn output_list<T: Scalar>(&mut self, names: &[(&str, &str)], get: Get<Y, T>) -> Vars<'_, C, U, Y> {
        let pushed = self.push_list::<T>(names);
        self.computed(pushed, get, true)
    }

    /// A calculated local (causality="local") with the value `get(y, i)`.
    pub fn local<T: Scalar>(&mut self, name: &str, n: impl Indices, desc: &str, get: Get<Y, T>) -> Vars<'_, C, U, Y> {
        let pushed = self.push::<T>(name, n, desc);
        self.computed(pushed, get, false)
    }

    /// The variable table, in declaration order.
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    /// The declaration with its checked model description (variables, header, GUID).
    pub fn finish(self, h: Header) -> (Self, ModelSpec) {
        let info = ModelInfo {
            model_identifier: h.model_identifier,
            description: h.description,
            version: h.version,
            generation_tool: format!("fivebar {} {}", h.crate_name, h.version),
            variables: self.variables.clone(),
            default_experiment: DefaultExperiment {
                start_time: 0.0,
                stop_time: h.stop_time,
                tolerance: None,
                step_size: h.step_size,
            },
            cosim: CoSimFlags::default(),
            model_exchange: h.model_exchange,
            documentation_html: h.documentation_html,
        };
        let mut spec = ModelSpec::new(info);
        spec.members = self.members.clone();
        spec.key_type = self.key_type;
        (self, spec)
    }

    /// The typed configuration: the defaults with every parameter (and exact start value) set
    /// from `v`.
    pub fn config(&self, v: &Values) -> Result<C, ModelError> {
        let mut c = self.defaults.clone();
        for op in &self.cfg_ops {
            op(v, &mut c).map_err(ModelError::error)?;
        }
        Ok(c)
    }

    /// The typed inputs from `v`.
    pub fn inputs(&self, v: &Values) -> U {
        let mut u = self.input_defaults.clone();
        for op in &self.in_ops {
            op(v, &mut u);
        }
        u
    }

    /// Writes every output and local computed from `y` into `v`.
    pub fn write(&self, y: &Y, v: &mut Values) {
        for op in &self.out_ops {
            op(y, v);
        }
    }
}

/// The variables added by one declaration call, for setting their attributes.
pub struct Vars<'a, C, U, Y> {
    d: &'a mut Declaration<C, U, Y>,
    first: usize,
    /// The members' 0-based family indices.
    idx: Vec<usize>,
}

impl<C: Clone + Send + Sync + 'static, U: Clone + Send + Sync + 'static, Y: 'static> Vars<'_, C, U, Y> {
    fn each(self, f: impl Fn(Variable, usize) -> Variable) -> Self {
        for (k, &i) in self.idx.iter().enumerate() {
            let j = self.first + k;
            self.d.variables[j] = f(self.d.variables[j].clone(), i);
        }
        self
    }

    pub fn unit(self, unit: &'static str) -> Self {
        self.each(|v, _| v.unit(unit))
    }

    /// min and max (inclusive).
    pub fn range(self, min: f64, max: f64) -> Self {
        self.each(|v, _| v.min(min).max(max))
    }

    pub fn min(self, min: f64) -> Self {
        self.each(|v, _| v.min(min))
    }

    pub fn max(self, max: f64) -> Self {
        self.each(|v, _| v.max(max))
    }

    /// variability="tunable": may be changed between communication points.
    pub fn tunable(self) -> Self {
        self.each(|v, _| v.tunable())
    }

    /// Direct dependencies of the output on inputs at a communication point (`&[]`: none).
    pub fn depends_on(self, names: &[&str]) -> Self {
        self.each(|v, i| v.depends_on(&expand_all(names, i).iter().map(String::as_str).collect::<Vec<_>>()))
    }

    /// The parameters the output or state derivative depends on after initialization (the FMI
    /// 3.0 knowns of Output and ContinuousStateDerivative; by default those of
    /// `initial_depends_on`).
    pub fn param_depends_on(self, names: &[&str]) -> Self {
        self.each(|v, i| v.param_depends_on(&expand_all(names, i).iter().map(String::as_str).collect::<Vec<_>>()))
    }

    /// Dependencies of the initial unknown on the knowns of initialization mode.
    pub fn initial_depends_on(self, names: &[&str]) -> Self {
        self.each(|v, i| v.initial_depends_on(&expand_all(names, i).iter().map(String::as_str).collect::<Vec<_>>()))
    }

    /// The typed key of the family these variables are members of (what
    /// [`ModelSpec::member`] gives back with the 0-based index). A model keys all its families
    /// with one [`VariableKey`] type.
    pub fn key<K: VariableKey>(self, key: K) -> Self {
        let ty = *self.d.key_type.get_or_insert(TypeId::of::<K>());
        assert!(ty == TypeId::of::<K>(), "the families of one model are keyed with one key type");
        for k in 0..self.idx.len() {
            self.d.members[self.first + k].0 = Some(key.id());
        }
        self
    }

    pub fn derivative_of(self, state: &str) -> Self {
        self.each(|v, i| v.derivative_of(&expand(state, i)))
    }

    /// initial="exact": the importer sets the start value, which configures `at(c, i)` (an
    /// initial state reported as an output).
    pub fn exact(self, at: fn(&mut C, usize) -> &mut f64) -> Self {
        let vr0 = self.d.variables[self.first].vr as usize;
        for (k, &i) in self.idx.iter().enumerate() {
            let start = *at(&mut self.d.defaults.clone(), i);
            let j = self.first + k;
            self.d.variables[j] = self.d.variables[j].clone().exact(Start::Real(start));
            let vr = vr0 + k;
            self.d.cfg_ops.push(Box::new(move |v, c| {
                *at(c, i) = v.r[vr];
                Ok(())
            }));
        }
        self
    }
}

fn capitalised(name: &str) -> String {
    let mut c = name.chars();
    c.next().map(|f| f.to_uppercase().chain(c).collect()).unwrap_or_default()
}

fn expand_all(names: &[&str], i: usize) -> Vec<String> {
    names.iter().map(|s| expand(s, i)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use model_description::{Causality, Initial, Variability};

    #[derive(Clone, Default)]
    struct Cfg {
        k: [f64; 2],
        on: bool,
        mode: Mode,
        x0: f64,
    }
    #[derive(Clone, Copy, Default, PartialEq, Debug)]
    enum Mode {
        #[default]
        A,
        B,
    }
    #[derive(Clone, Default)]
    struct In {
        u: f64,
    }
    struct Out {
        y: [f64; 2],
        x: f64,
    }

    crate::variable_keys! {
        enum Key { U, Y, K }
    }

    fn decl() -> Declaration<Cfg, In, Out> {
        let mut d: Declaration<Cfg, In, Out> =
            Declaration::new(Cfg { k: [2.0, 3.0], on: true, mode: Mode::B, x0: 0.5 }, In { u: 1.5 });
        d.input("u", 1, "input", |u, _| &mut u.u).unit("N.m").key(Key::U);
        d.output("y{i}", 2, "output {i}", |y, i| y.y[i]).depends_on(&["u"]).key(Key::Y);
        d.output("x", 1, "state", |y, _| y.x).exact(|c, _| &mut c.x0).depends_on(&[]);
        d.param("k{i}", 2, "gain {i}", |c, i| &mut c.k[i]).range(0.0, 10.0).key(Key::K);
        d.param("on", 1, "switch", |c, _| &mut c.on);
        d.param_enum("mode", "mode", |c| &mut c.mode, &[(1, Mode::A, "first"), (2, Mode::B, "second")]);
        d
    }

    #[test]
    fn value_references_start_values_and_attributes_come_from_the_one_declaration() {
        let d = decl();
        let v = d.variables();
        let names: Vec<(&str, VarType, u32)> = v.iter().map(|x| (x.name.as_str(), x.ty, x.vr)).collect();
        assert_eq!(
            names,
            [
                ("u", VarType::Real, 0),
                ("y1", VarType::Real, 1),
                ("y2", VarType::Real, 2),
                ("x", VarType::Real, 3),
                ("k1", VarType::Real, 4),
                ("k2", VarType::Real, 5),
                ("on", VarType::Boolean, 0),
                ("mode", VarType::Integer, 0),
            ]
        );
        assert_eq!(v[0].start, Some(Start::Real(1.5)));
        assert_eq!(v[0].causality, Causality::Input);
        assert_eq!(v[2].description, "output 2");
        assert_eq!(v[3].initial, Some(Initial::Exact));
        assert_eq!(v[3].start, Some(Start::Real(0.5)));
        assert_eq!(v[5].start, Some(Start::Real(3.0)));
        assert_eq!((v[5].min, v[5].max), (Some(0.0), Some(10.0)));
        assert_eq!(v[5].variability, Variability::Fixed);
        assert_eq!(v[6].start, Some(Start::Boolean(true)));
        assert_eq!(v[7].start, Some(Start::Integer(2)));
        assert_eq!((v[7].min, v[7].max), (Some(1.0), Some(2.0)));
        assert_eq!(v[7].description, "mode: 1 = first, 2 = second");
        let e = v[7].enumeration.as_ref().unwrap();
        assert_eq!(e.type_name, "Mode");
        let items: Vec<(&str, i32, &str)> =
            e.items.iter().map(|i| (i.name.as_str(), i.value, i.description.as_str())).collect();
        assert_eq!(items, [("A", 1, "first"), ("B", 2, "second")]);
        // Each variable's family key and 0-based index in it (what ModelSpec::member returns).
        let members: Vec<(Option<Key>, usize)> =
            d.members.iter().map(|&(k, i)| (k.and_then(Key::from_id), i)).collect();
        let (u, y, k) = (Some(Key::U), Some(Key::Y), Some(Key::K));
        assert_eq!(members, [(u, 0), (y, 0), (y, 1), (None, 0), (k, 0), (k, 1), (None, 0), (None, 0)]);
    }

    #[test]
    fn a_family_of_a_range_keeps_its_indices_and_the_spec_gives_them_by_value_reference() {
        let mut d: Declaration<Cfg, In, Out> = Declaration::new(Cfg::default(), In::default());
        d.output("y{i}", 2..=2, "second", |y, i| y.y[i]).key(Key::Y);
        d.output("y{i}", 1..=1, "first", |y, i| y.y[i]).key(Key::Y);
        d.output("x", 1, "unkeyed", |y, _| y.x);
        let (_, spec) = d.finish(crate::header!("T", "test", "<p>test</p>", 1.0, 0.1));
        assert_eq!(spec.member(VarType::Real, 0), Some((Key::Y, 1)));
        assert_eq!(spec.member(VarType::Real, 1), Some((Key::Y, 0)));
        assert_eq!(spec.member::<Key>(VarType::Real, 2), None, "declared without a key");
        assert_eq!(spec.member::<Key>(VarType::Real, 3), None, "no such value reference");
        crate::variable_keys! {
            enum Other { Y }
        }
        assert_eq!(spec.member::<Other>(VarType::Real, 0), None, "keys of another type");
        let plain = ModelSpec::new(spec.info.clone());
        assert_eq!(plain.member::<Key>(VarType::Real, 0), None, "a table not declared here has no keys");
    }

    #[test]
    fn list_families_have_a_description_each_and_bind_in_declaration_order() {
        let mut d: Declaration<Cfg, In, Out> =
            Declaration::new(Cfg { k: [2.0, 3.0], ..Default::default() }, In::default());
        d.output_list(&[("ya", "first output"), ("yb", "second")], |y, i| y.y[i]).depends_on(&[]);
        d.param_list(&[("ka", "gain a"), ("kb", "gain b")], |c, i| &mut c.k[i]);
        let v = d.variables();
        let got: Vec<(&str, u32, &str)> = v.iter().map(|x| (x.name.as_str(), x.vr, x.description.as_str())).collect();
        assert_eq!(got, [("ya", 0, "first output"), ("yb", 1, "second"), ("ka", 2, "gain a"), ("kb", 3, "gain b")]);
        assert_eq!(v[1].causality, Causality::Output);
        assert_eq!(v[3].start, Some(Start::Real(3.0)));
        let mut vals = Values { r: vec![0.0, 0.0, 4.0, 5.0], i: vec![], b: vec![], s: vec![] };
        d.write(&Out { y: [8.0, 9.0], x: 10.0 }, &mut vals);
        assert_eq!(vals.r, [8.0, 9.0, 4.0, 5.0]);
        assert_eq!(d.config(&vals).unwrap().k, [4.0, 5.0]);
    }

    #[test]
    fn setters_and_writer_move_values_between_the_table_and_the_typed_structs() {
        let d = decl();
        let mut vals = Values { r: vec![0.0; 6], i: vec![1], b: vec![false], s: vec![] };
        vals.r[0] = 7.0;
        vals.r[3] = 0.25;
        vals.r[4] = 4.0;
        vals.r[5] = 5.0;
        let c = d.config(&vals).unwrap();
        assert_eq!((c.k, c.on, c.mode, c.x0), ([4.0, 5.0], false, Mode::A, 0.25));
        assert_eq!(d.inputs(&vals).u, 7.0);
        d.write(&Out { y: [8.0, 9.0], x: 10.0 }, &mut vals);
        assert_eq!(&vals.r[1..4], &[8.0, 9.0, 10.0]);
        vals.i[0] = 5;
        let e = d.config(&vals).err().unwrap();
        assert_eq!(e.message, "parameter mode = 5 is not one of 1 (first), 2 (second)");
    }
}
