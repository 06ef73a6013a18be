//! The FMU crates fmu-plant and fmu-controller are each a cdylib (the FMU binary) and an rlib (its
//! models), and each rlib carries the same `#[no_mangle]` FMI entry points (fmi2Instantiate, ...)
//! emitted by `fivebar_fmi::export!`. Linking both rlibs into one binary (this crate's
//! tests, the Python module) therefore defines every entry point twice. Nothing here calls those C
//! symbols (the engine calls the FMI layer's Rust functions), so the linker may keep either copy.
fn main() {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg=-Wl,--allow-multiple-definition");
    }
}
