//! The command lines of the examples (core/examples/common/args.rs): named options only. Every
//! example answers `--help` and refuses an unknown option and a positional number (such as
//! `free_fall 0.5`, which once set rtol silently) with a message naming it; the parser refuses a
//! missing value, a repeated option and a malformed value.

#[path = "../examples/common/args.rs"]
mod args;

use std::path::PathBuf;
use std::process::Command;

const EXAMPLES: &[&str] = &[
    "free_fall",
    "closed_loop",
    "closed_loop_csv",
    "reproduce_ch5",
    "modelica_reference",
    "controller_sample_count",
    "step_cost",
    "plant_cost",
];

/// target/<profile>/examples/<name>: `cargo test` builds the examples beside the test binaries.
fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let p = exe.parent().unwrap().parent().unwrap().join("examples").join(name);
    assert!(p.is_file(), "{} is missing: cargo test builds the examples (cargo build --examples)", p.display());
    p
}

fn run(name: &str, argv: &[&str]) -> (i32, String, String) {
    let o = Command::new(example(name)).args(argv).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn every_example_refuses_an_unknown_option_and_a_positional_number_and_answers_help() {
    for name in EXAMPLES {
        let (code, out, err) = run(name, &["--bogus-option", "1"]);
        assert_ne!(code, 0, "{name} accepted an unknown option: {out}");
        assert!(err.contains("unknown option --bogus-option") && err.contains("--help"), "{name}: {err}");
        let (code, out, err) = run(name, &["0.5"]);
        assert_ne!(code, 0, "{name} accepted a positional number: {out}");
        assert!(err.contains("unexpected argument \"0.5\"") && err.contains("the options are named"), "{name}: {err}");
        let (code, out, _) = run(name, &["--help"]);
        assert_eq!(code, 0, "{name} --help");
        assert!(out.contains("usage: ") && out.contains("--help"), "{name}: {out}");
    }
}

#[test]
fn closed_loop_takes_the_load_in_grams() {
    let (_, out, _) = run("closed_loop", &["--help"]);
    assert!(out.contains("--load G") && out.contains("(g,"), "{out}");
}

fn parse(argv: &[&str]) -> Result<Option<args::Args>, String> {
    const OPTS: &[args::Opt] = &[
        args::opt("--duration", "S", "simulated time"),
        args::flag("--deadzone", "a flag"),
        args::opt("--x", "X", ""),
    ];
    let argv: Vec<String> = argv.iter().map(|s| s.to_string()).collect();
    args::try_parse("t", "a test", OPTS, &argv)
}

#[test]
fn the_parser_refuses_missing_repeated_and_unknown_and_reads_values() {
    let a = parse(&["--duration", "0.5", "--deadzone", "--x", "-3"]).unwrap().unwrap();
    assert_eq!(a.get::<f64>("--duration"), Some(0.5));
    assert!(a.flag("--deadzone"));
    assert_eq!(a.get::<f64>("--x"), Some(-3.0), "a negative number is a value");
    assert!(parse(&["--help"]).unwrap().is_none());
    let e = parse(&["--duration"]).err().unwrap();
    assert!(e.contains("option --duration needs a value S"), "{e}");
    let e = parse(&["--duration", "--deadzone"]).err().unwrap();
    assert!(e.contains("needs a value"), "{e}");
    let e = parse(&["--deadzone", "--deadzone"]).err().unwrap();
    assert!(e.contains("given twice"), "{e}");
    let e = parse(&["--durations", "1"]).err().unwrap();
    assert!(e.contains("unknown option --durations") && e.contains("--duration, --deadzone, --x"), "{e}");
    let e = parse(&["-7"]).err().unwrap();
    assert!(e.contains("unexpected argument \"-7\""), "{e}");
}
