//! `vrs!` declares sequential value-reference constants (0, 1, 2, ...).

/// `vrs!(A, B, C)` declares `pub const A: u32 = 0; pub const B: u32 = 1; pub const C: u32 = 2;`.
#[macro_export]
macro_rules! vrs {
    ($($name:ident),* $(,)?) => { $crate::vrs!(@ 0u32; $($name),*); };
    (@ $n:expr; $head:ident $(, $tail:ident)*) => {
        pub const $head: u32 = $n;
        $crate::vrs!(@ $n + 1u32; $($tail),*);
    };
    (@ $n:expr;) => {};
}
