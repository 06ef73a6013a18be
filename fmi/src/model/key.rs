//! [`VariableKey`]: a model's typed names of its variable families, declared on the declaration
//! lines a model matches on ([`crate::declare::Vars::key`]) and stored in the variable table as a
//! number ([`crate::ModelSpec::member`]), so a model's analytic Jacobian ([`crate::contract`])
//! matches keys, never variable names.

/// The keys of one model's variable families: a fieldless enum, one variant per family the
/// model tells apart ([`crate::variable_keys!`] declares one). The table stores a key as its
/// [`VariableKey::id`]; one model uses one key type.
pub trait VariableKey: Copy + Eq + 'static {
    /// The number the variable table stores for the key (distinct keys, distinct numbers).
    fn id(self) -> u32;
    /// The key whose [`VariableKey::id`] is `id`; `None` for a number of no key.
    fn from_id(id: u32) -> Option<Self>;
}

/// Declares a fieldless enum of variable keys (Copy, Eq, Debug) and its [`VariableKey`]: the id
/// of a variant is its position.
///
/// ```ignore
/// fivebar_fmi::variable_keys! {
///     /// The families the Jacobian of the motors tells apart.
///     pub enum MotorKey { Va, W, Tau, DerI }
/// }
/// ```
#[macro_export]
macro_rules! variable_keys {
    ($(#[$attr:meta])* $vis:vis enum $name:ident { $($(#[$vattr:meta])* $variant:ident),+ $(,)? }) => {
        $(#[$attr])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        $vis enum $name {
            $($(#[$vattr])* $variant),+
        }

        impl $crate::model::key::VariableKey for $name {
            fn id(self) -> u32 {
                self as u32
            }
            fn from_id(id: u32) -> ::std::option::Option<Self> {
                const ALL: &[$name] = &[$($name::$variant),+];
                ALL.get(id as usize).copied()
            }
        }
    };
}
