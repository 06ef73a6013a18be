//! The FMU manifest `fmus.toml` at the workspace root: the one list of the workspace's FMUs, with
//! what the code cannot say (model identifier, the crate that serves it, its role in the closed
//! loop and, for controllers, the law key). The FMI versions and interfaces of each model are the
//! library's own ([`crate::served`]: its `export!` line and its model's header). The text is
//! compiled in, so a change to the file rebuilds its users.

use std::collections::BTreeSet;
use std::sync::OnceLock;

use serde::Deserialize;

/// The text of the workspace's `fmus.toml`.
pub const WORKSPACE_MANIFEST: &str = include_str!("../../fmus.toml");

/// What an FMU is in the closed loop controller → motor → plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    Plant,
    Motor,
    Controller,
}

impl Role {
    /// The role's key in `fmus.toml` (`role = "plant"`).
    pub fn key(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Motor => "motor",
            Role::Controller => "controller",
        }
    }
}

/// One `[[fmu]]` entry.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuEntry {
    /// The FMI modelIdentifier (`<name>.fmu`, `binaries/linux64/<name>.so`).
    pub name: String,
    /// The cargo package whose cdylib serves the model.
    #[serde(rename = "crate")]
    pub krate: String,
    /// The cdylib's file name in `target/<profile>/`, as cargo names it after the crate
    /// (`lib<crate with _ for ->.so`).
    #[serde(skip)]
    pub library: String,
    pub role: Role,
    /// The control-law key (`--controller`), controllers only.
    #[serde(default)]
    pub law: Option<String>,
}

/// An FMI interface of an FMU (the element of modelDescription.xml that declares it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum Interface {
    CoSimulation,
    ModelExchange,
}

impl Interface {
    /// The element name in modelDescription.xml.
    pub fn element(self) -> &'static str {
        match self {
            Interface::CoSimulation => "CoSimulation",
            Interface::ModelExchange => "ModelExchange",
        }
    }
}

/// The cdylib file name cargo builds for `krate` on Linux.
pub fn library_of(krate: &str) -> String {
    format!("lib{}.so", krate.replace('-', "_"))
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub fmu: Vec<FmuEntry>,
}

impl Manifest {
    /// Parses and checks a manifest: unique names and law keys, a law for every controller and
    /// for nothing else, exactly one plant and one motor.
    pub fn parse(text: &str) -> Result<Manifest, String> {
        let mut m: Manifest = toml::from_str(text).map_err(|e| format!("fmus.toml: {e}"))?;
        for f in &mut m.fmu {
            f.library = library_of(&f.krate);
        }
        let mut names = BTreeSet::new();
        let mut laws = BTreeSet::new();
        for f in &m.fmu {
            let ident_ok = f.name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
                && f.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
            if !ident_ok {
                return Err(format!(
                    "fmus.toml: name = \"{}\" is not a C identifier (letters, digits, _), which a modelIdentifier must be",
                    f.name
                ));
            }
            if !names.insert(f.name.as_str()) {
                return Err(format!("fmus.toml: FMU \"{}\" is listed twice; list each FMU once", f.name));
            }
            match (&f.role, &f.law) {
                (Role::Controller, None) => {
                    return Err(format!("fmus.toml: controller \"{}\" has no law key; add law = \"...\"", f.name))
                }
                (Role::Controller, Some(l)) => {
                    if !laws.insert(l.as_str()) {
                        return Err(format!(
                            "fmus.toml: law = \"{l}\" of \"{}\" is used twice; law keys are unique",
                            f.name
                        ));
                    }
                }
                (r, Some(l)) => {
                    return Err(format!(
                        "fmus.toml: \"{}\" has role {r:?} and law = \"{l}\"; only controllers have a law key",
                        f.name
                    ))
                }
                (_, None) => {}
            }
        }
        for role in [Role::Plant, Role::Motor] {
            let n = m.fmu.iter().filter(|f| f.role == role).count();
            if n != 1 {
                return Err(format!("fmus.toml: {n} FMUs with role {role:?}; the closed loop needs exactly one"));
            }
        }
        Ok(m)
    }

    /// The workspace's manifest (parsed once).
    pub fn workspace() -> Result<&'static Manifest, String> {
        static M: OnceLock<Result<Manifest, String>> = OnceLock::new();
        M.get_or_init(|| Manifest::parse(WORKSPACE_MANIFEST)).as_ref().map_err(Clone::clone)
    }

    /// The model identifiers in manifest order.
    pub fn names(&self) -> Vec<&str> {
        self.fmu.iter().map(|f| f.name.as_str()).collect()
    }

    /// The FMUs of one role in manifest order.
    pub fn with_role(&self, role: Role) -> Vec<&FmuEntry> {
        self.fmu.iter().filter(|f| f.role == role).collect()
    }

    /// The entry of a model identifier.
    pub fn get(&self, name: &str) -> Option<&FmuEntry> {
        self.fmu.iter().find(|f| f.name == name)
    }

    /// The libraries in order of first appearance, each with the models the manifest says it serves.
    pub fn libraries(&self) -> Vec<(&str, Vec<&str>)> {
        let mut out: Vec<(&str, Vec<&str>)> = Vec::new();
        for f in &self.fmu {
            match out.iter_mut().find(|(l, _)| *l == f.library) {
                Some((_, v)) => v.push(&f.name),
                None => out.push((&f.library, vec![&f.name])),
            }
        }
        out
    }
}

/// `s` as a JSON string literal.
fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

impl FmuEntry {
    /// The entry as a JSON object (`law` null where there is none), with the FMI versions and
    /// interfaces its library serves it in when `served` is given.
    pub fn to_json(&self, served: Option<&Served>) -> String {
        let list = |items: Vec<String>| format!("[{}]", items.join(", "));
        let resolved = served.map_or_else(String::new, |s| {
            format!(
                ", \"fmi\": {}, \"interfaces\": {}",
                list(s.fmi.iter().map(u8::to_string).collect()),
                list(s.interfaces.iter().map(|i| json_string(i.element())).collect())
            )
        });
        format!(
            "{{\"name\": {}, \"crate\": {}, \"library\": {}, \"role\": {}, \"law\": {}{resolved}}}",
            json_string(&self.name),
            json_string(&self.krate),
            json_string(&self.library),
            json_string(self.role.key()),
            self.law.as_deref().map_or_else(|| "null".to_string(), json_string),
        )
    }
}

/// What a model's library says of it: the FMI versions it is exported for (its crate's `export!`
/// line) and its interfaces (co-simulation, and Model Exchange when its description has it).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Served {
    pub fmi: Vec<u8>,
    pub interfaces: Vec<Interface>,
}

impl Served {
    pub fn has_fmi(&self, v: u8) -> bool {
        self.fmi.contains(&v)
    }
    pub fn model_exchange(&self) -> bool {
        self.interfaces.contains(&Interface::ModelExchange)
    }
}

impl Manifest {
    /// The checked manifest as JSON, `{"fmu": [entry, ...]}` in manifest order, one entry a line
    /// (`fmu-packaging --list --json`: how the Python package reads the manifest).
    /// With `served` (by model, [`crate::served`]), each entry carries its FMI versions and
    /// interfaces (`--list --json --resolve`).
    pub fn to_json(&self, served: Option<&[(String, Served)]>) -> String {
        let of = |name: &str| served.and_then(|s| s.iter().find(|(n, _)| n == name).map(|(_, s)| s));
        let entries: Vec<String> = self.fmu.iter().map(|f| format!("  {}", f.to_json(of(&f.name)))).collect();
        format!("{{\"fmu\": [\n{}\n]}}\n", entries.join(",\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ONE: &str = "[[fmu]]\nname = \"P\"\ncrate = \"a\"\nrole = \"plant\"\n\
                       [[fmu]]\nname = \"M\"\ncrate = \"a\"\nrole = \"motor\"\n";

    #[test]
    fn the_workspace_manifest_parses() {
        let m = Manifest::workspace().unwrap();
        assert_eq!(m.with_role(Role::Plant).len(), 1);
        assert!(m.with_role(Role::Controller).iter().all(|f| f.law.is_some()));
    }

    #[test]
    fn bad_manifests_are_refused_with_the_reason() {
        assert!(Manifest::parse(ONE).is_ok());
        let twice = format!("{ONE}[[fmu]]\nname = \"P\"\ncrate = \"b\"\nrole = \"controller\"\nlaw = \"X\"\n");
        assert!(Manifest::parse(&twice).unwrap_err().contains("listed twice"));
        let no_law = format!("{ONE}[[fmu]]\nname = \"C\"\ncrate = \"b\"\nrole = \"controller\"\n");
        assert!(Manifest::parse(&no_law).unwrap_err().contains("no law key"));
        let plant_law = ONE.replace("role = \"plant\"\n", "role = \"plant\"\nlaw = \"X\"\n");
        assert!(Manifest::parse(&plant_law).unwrap_err().contains("only controllers"));
        assert!(Manifest::parse(&ONE.replace("\"motor\"", "\"plant\"")).unwrap_err().contains("exactly one"));
        assert!(Manifest::parse(&ONE.replace("\"P\"", "\"9P\"")).unwrap_err().contains("C identifier"));
        assert!(Manifest::parse(&ONE.replace("role = \"motor\"", "role = \"motr\""))
            .unwrap_err()
            .contains("fmus.toml"));
        assert!(Manifest::parse(&format!("{ONE}colour = 1\n")).is_err());
        // What the code says is not repeated here: the library, the versions, the interfaces.
        for key in ["library = \"liba.so\"", "fmi = [2, 3]", "interfaces = [\"CoSimulation\"]"] {
            let e =
                Manifest::parse(&ONE.replace("role = \"plant\"\n", &format!("role = \"plant\"\n{key}\n"))).unwrap_err();
            assert!(e.contains("unknown field"), "{key}: {e}");
        }
    }

    #[test]
    fn the_library_is_cargo_s_name_of_the_crate() {
        let m = Manifest::parse(&ONE.replace("crate = \"a\"", "crate = \"fmu-plant\"")).unwrap();
        assert!(m.fmu.iter().all(|f| f.library == "libfmu_plant.so"));
    }

    #[test]
    fn the_json_carries_every_key_and_what_the_library_serves_when_resolved() {
        let ctrl = "[[fmu]]\nname = \"C\"\ncrate = \"b-c\"\nrole = \"controller\"\nlaw = \"X\"\n";
        let m = Manifest::parse(&format!("{ONE}{ctrl}")).unwrap();
        assert_eq!(
            m.to_json(None),
            "{\"fmu\": [\n\
             \x20 {\"name\": \"P\", \"crate\": \"a\", \"library\": \"liba.so\", \"role\": \"plant\", \"law\": null},\n\
             \x20 {\"name\": \"M\", \"crate\": \"a\", \"library\": \"liba.so\", \"role\": \"motor\", \"law\": null},\n\
             \x20 {\"name\": \"C\", \"crate\": \"b-c\", \"library\": \"libb_c.so\", \"role\": \"controller\", \"law\": \"X\"}\n\
             ]}\n"
        );
        let both = Served { fmi: vec![2, 3], interfaces: vec![Interface::CoSimulation, Interface::ModelExchange] };
        let served = vec![("C".to_string(), both)];
        let line = m.to_json(Some(&served)).lines().nth(3).unwrap().to_string();
        assert_eq!(
            line,
            "  {\"name\": \"C\", \"crate\": \"b-c\", \"library\": \"libb_c.so\", \"role\": \"controller\", \"law\": \"X\", \"fmi\": [2, 3], \"interfaces\": [\"CoSimulation\", \"ModelExchange\"]}"
        );
        assert_eq!(json_string("a\"b\\c\nd\u{1}"), "\"a\\\"b\\\\c\\nd\\u0001\"");
    }
}
