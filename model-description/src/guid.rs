//! The GUID (FMI 2.0) and instantiation token (FMI 3.0) of a table: a deterministic hash of
//! [`ModelInfo::canonical_text`], so the binary and its modelDescription.xml always agree.

use std::fmt::Write as _;

use crate::ModelInfo;

/// The fixed start of [`ModelInfo::canonical_text`].
pub const GUID_PREFIX: &str = "fivebar-fmi2|";

/// The offset basis of the standard 64-bit FNV-1a.
pub const FNV1A64_OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;

/// The 64-bit FNV-1a hash of `bytes`, started from `seed` in place of the offset basis: each
/// byte is XORed into the state, which is then multiplied by the 64-bit FNV prime
/// 0x100000001b3 (wrapping). With `seed` = [`FNV1A64_OFFSET_BASIS`] it is the standard FNV-1a 64;
/// [`ModelInfo::guid`] hashes with two seeds.
pub fn fnv1a64(bytes: &[u8], seed: u64) -> u64 {
    let mut h = seed;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl ModelInfo {
    /// The text the GUID is a hash of: model identifier, version and every attribute of every
    /// variable, after the fixed prefix `fivebar-fmi2|`. The prefix is part of the GUID rule (it
    /// names the layer as it was first published), so it stays whatever the crate is called: the
    /// same table keeps the same GUID.
    pub fn canonical_text(&self) -> String {
        let mut s = format!("{GUID_PREFIX}{}|{}|", self.model_identifier, self.version);
        for v in &self.variables {
            let _ = write!(
                s,
                "{}|{}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?};",
                v.name,
                v.vr,
                v.ty,
                v.causality,
                v.variability,
                v.initial,
                v.unit,
                v.start,
                v.min,
                v.max,
                v.derivative_of
            );
        }
        if let Some(me) = &self.model_exchange {
            let _ = write!(s, "me|{:?}|{:?}|{}", me.states, me.event_indicators, me.provides_directional_derivative);
        }
        s
    }

    /// Deterministic GUID `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`: two FNV-1a 64-bit hashes of
    /// [`ModelInfo::canonical_text`] with different offset bases.
    pub fn guid(&self) -> String {
        let text = self.canonical_text();
        let h1 = fnv1a64(text.as_bytes(), FNV1A64_OFFSET_BASIS);
        let h2 = fnv1a64(text.as_bytes(), 0x6c62_272e_07bb_0142);
        let hex = format!("{h1:016x}{h2:016x}");
        format!("{{{}-{}-{}-{}-{}}}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32])
    }
}

#[cfg(test)]
mod tests {
    use crate::test_info::info;
    use crate::Start;

    use super::{fnv1a64, FNV1A64_OFFSET_BASIS};

    #[test]
    fn fnv1a64_with_the_offset_basis_is_the_standard_hash() {
        // Test vectors of the FNV reference: the empty input and "a".
        assert_eq!(fnv1a64(b"", FNV1A64_OFFSET_BASIS), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a", FNV1A64_OFFSET_BASIS), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn guid_is_deterministic_and_changes_with_the_table_and_the_version() {
        let a = info();
        assert_eq!(a.guid(), info().guid());
        let g = a.guid();
        assert_eq!(g.len(), 38);
        assert!(g.starts_with('{') && g.ends_with('}'));
        let mut b = info();
        b.variables[4].start = Some(Start::Real(2.5));
        assert_ne!(b.guid(), g, "a changed start value must change the GUID");
        let mut c = info();
        c.version = "1.2.4";
        assert_ne!(c.guid(), g, "a new version must change the GUID");
        let mut d = info();
        d.variables[1].unit = Some("m");
        assert_ne!(d.guid(), g);
    }
}
