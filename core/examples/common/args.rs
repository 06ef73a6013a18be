//! The command line of the examples: named options only, `--name VALUE` or a `--flag`, and
//! `--help`. An unknown option, a positional argument (such as a bare number), a missing or
//! malformed value and a repeated option are refused with a message that names it and lists the
//! options; the example then exits with status 2. Included by each example with
//! `#[path = "common/args.rs"] mod args;` (no dependency beyond std).

#![allow(dead_code)]

use std::str::FromStr;

/// One option: its name with the dashes (`--duration`), its value's placeholder (`Some("S")`) or
/// `None` for a flag, and a one-line help.
pub struct Opt {
    pub name: &'static str,
    pub value: Option<&'static str>,
    pub help: &'static str,
}

pub const fn opt(name: &'static str, value: &'static str, help: &'static str) -> Opt {
    Opt { name, value: Some(value), help }
}

pub const fn flag(name: &'static str, help: &'static str) -> Opt {
    Opt { name, value: None, help }
}

/// The parsed command line.
pub struct Args {
    program: &'static str,
    usage: String,
    given: Vec<(&'static str, Option<String>)>,
}

/// The usage text: the program, what it does and every option.
pub fn usage(program: &str, about: &str, opts: &[Opt]) -> String {
    let mut s = format!("{about}\n\nusage: {program} [OPTIONS]\n\noptions:\n");
    let cols: Vec<String> =
        opts.iter().map(|o| o.value.map_or(o.name.to_string(), |v| format!("{} {v}", o.name))).collect();
    let w = cols.iter().map(String::len).max().unwrap_or(0).max("--help".len());
    for (o, c) in opts.iter().zip(&cols) {
        s.push_str(&format!("  {c:<w$}  {}\n", o.help));
    }
    s.push_str(&format!("  {:<w$}  this text\n", "--help"));
    s
}

/// `Ok(None)` for `--help`, the options given, or why the command line is refused.
pub fn try_parse(program: &'static str, about: &str, opts: &[Opt], argv: &[String]) -> Result<Option<Args>, String> {
    let names = || opts.iter().map(|o| o.name).collect::<Vec<_>>().join(", ");
    let mut given: Vec<(&'static str, Option<String>)> = Vec::new();
    let mut i = 0;
    while i < argv.len() {
        let a = argv[i].as_str();
        if a == "--help" || a == "-h" {
            return Ok(None);
        }
        let Some(o) = opts.iter().find(|o| o.name == a) else {
            if a.starts_with('-') && a.parse::<f64>().is_err() {
                return Err(format!("unknown option {a}; the options are {}, --help", names()));
            }
            return Err(format!(
                "unexpected argument {a:?}: the options are named, each value after its option (--NAME VALUE); the options are {}, --help",
                names()
            ));
        };
        if given.iter().any(|(n, _)| *n == o.name) {
            return Err(format!("option {} is given twice", o.name));
        }
        match o.value {
            None => given.push((o.name, None)),
            Some(v) => {
                let value = argv.get(i + 1).filter(|s| !s.starts_with("--"));
                let Some(value) = value else { return Err(format!("option {} needs a value {v}", o.name)) };
                given.push((o.name, Some(value.clone())));
                i += 1;
            }
        }
        i += 1;
    }
    Ok(Some(Args { program, usage: usage(program, about, opts), given }))
}

/// The command line of this process: prints the usage and exits 0 on `--help`; prints the
/// reason and the usage and exits 2 when it is refused.
pub fn parse(program: &'static str, about: &str, opts: &[Opt]) -> Args {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    match try_parse(program, about, opts, &argv) {
        Ok(Some(a)) => a,
        Ok(None) => {
            print!("{}", usage(program, about, opts));
            std::process::exit(0);
        }
        Err(e) => {
            eprintln!("{program}: {e}\n\n{}", usage(program, about, opts));
            std::process::exit(2);
        }
    }
}

impl Args {
    /// Whether the flag was given.
    pub fn flag(&self, name: &str) -> bool {
        self.given.iter().any(|(n, _)| *n == name)
    }

    /// The value of an option, if given.
    pub fn str(&self, name: &str) -> Option<&str> {
        self.given.iter().find(|(n, _)| *n == name).and_then(|(_, v)| v.as_deref())
    }

    /// The value of an option parsed as `T`; a value that does not parse ends the program with
    /// status 2, naming the option, the value and the expected type.
    pub fn get<T: FromStr>(&self, name: &str) -> Option<T> {
        let v = self.str(name)?;
        match v.parse() {
            Ok(x) => Some(x),
            Err(_) => self.fail(&format!(
                "option {name} = {v:?} is not a valid {}",
                std::any::type_name::<T>().rsplit("::").next().unwrap_or("value")
            )),
        }
    }

    /// The value of an option, or `default`.
    pub fn get_or<T: FromStr>(&self, name: &str, default: T) -> T {
        self.get(name).unwrap_or(default)
    }

    /// The value of an option that must be one of `choices` (case-insensitive), mapped.
    pub fn choice<T: Copy>(&self, name: &str, choices: &[(&str, T)]) -> Option<T> {
        let v = self.str(name)?;
        match choices.iter().find(|(c, _)| c.eq_ignore_ascii_case(v)) {
            Some((_, t)) => Some(*t),
            None => self.fail(&format!(
                "option {name} = {v:?} is not one of {}",
                choices.iter().map(|(c, _)| *c).collect::<Vec<_>>().join(", ")
            )),
        }
    }

    /// Ends the program with status 2 and the reason.
    pub fn fail(&self, why: &str) -> ! {
        eprintln!("{}: {why}\n\n{}", self.program, self.usage);
        std::process::exit(2);
    }
}
