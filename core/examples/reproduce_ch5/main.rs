//! Chapter-5 reproduction in simulation: the error tables 5-1 to 5-10 of the thesis computed with
//! the sampled controller (0.8 ms, filter (5.1), quantization, (5.2) inverted, backlash
//! compensation, 15 V), the DC motor model and the plant (by default the GGL DAE of the five-bar
//! integrated by IDA), written side by side with the printed numbers into docs/results.md
//! (between the markers of the chapter-5 section).
//!
//! Usage: cargo run --release -p fivebar-core --example reproduce_ch5 -- [--full] [--out FILE]
//!        [--no-deadzone] [--csv-dir DIR] [--plant ggl|ode|rk4]
//! * `--plant`: `ggl` (default) the GGL-stabilised DAE (IDA, `plant::new_plant`), `ode` the
//!   reduced ODE (2.8) by ARKODE, `rk4` the reduced ODE by fixed-step RK4 (2 steps per sample, the
//!   plant of the tests; no SUNDIALS);
//! * default: set point (Tables 5-1, 5-2), circles at f = 0.2 Hz (5-7, 5-8), line and square
//!   (5-9, 5-10); `--full` adds f = 0.05 and 0.1 Hz (5-3 to 5-6);
//! * the motor has the voltage dead zone that the section-5.1 compensation inverts, unless
//!   `--no-deadzone` (then the compensation is an uncompensated 0.05-0.65 V disturbance).

mod thesis_tables;

use std::fmt::Write as _;

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_core::control::trajectory::{StartState, Trajectory};
use fivebar_core::physics::{RobotParams, CONFIG1_Q};
use fivebar_core::plant::motor::{DcMotors, MotorConfig};
use fivebar_core::plant::Rk4ReducedPlant;
use fivebar_core::plant::{new_plant, Formulation, Plant, PlantConfig};
use fivebar_core::sim::closed_loop::{run_sampled, Series};

const BEGIN: &str = "<!-- reproduce_ch5:begin -->";
const END: &str = "<!-- reproduce_ch5:end -->";
const SWITCH: f64 = 5.0;

struct Opts {
    full: bool,
    out: Option<String>,
    deadzone: bool,
    csv_dir: Option<String>,
    plant: PlantKind,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum PlantKind {
    Ggl,
    Ode,
    Rk4,
}

impl PlantKind {
    fn parse(s: &str) -> Self {
        match s {
            "ggl" => PlantKind::Ggl,
            "ode" => PlantKind::Ode,
            "rk4" => PlantKind::Rk4,
            other => panic!("unknown plant {other} (ggl, ode, rk4)"),
        }
    }
    fn describe(&self) -> String {
        let d = PlantConfig::default();
        match self {
            PlantKind::Ggl => format!(
                "the GGL-stabilised index-2 DAE of the five-bar in q', v, λ, μ integrated by IDA (rtol {:e}, atol {:e})",
                d.rtol, d.atol
            ),
            PlantKind::Ode => format!("the reduced model (2.8) integrated by ARKODE (rtol {:e}, atol {:e})", d.rtol, d.atol),
            PlantKind::Rk4 => "the reduced model (2.8) integrated by RK4 (2 steps per sample)".into(),
        }
    }
    fn flag(&self) -> &'static str {
        match self {
            PlantKind::Ggl => "",
            PlantKind::Ode => "--plant ode ",
            PlantKind::Rk4 => "--plant rk4 ",
        }
    }
}

fn simulate(law: LawKind, traj: Trajectory, load_g: f64, duration: f64, o: &Opts) -> Series {
    let params = RobotParams::thesis().with_load(load_g * 1e-3);
    let mut cfg = if traj.is_set_point() {
        ControllerConfig::experiment_set_point(law)
    } else {
        ControllerConfig::experiment_tracking(law, traj)
    };
    cfg.set_trajectory(traj);
    let mut ctl = SampledController::new(cfg).expect("controller");
    let (q0, qd0) = traj.initial_state(&params.geometry(), StartState::AtRest, CONFIG1_Q).expect("initial state");
    let mut plant: Box<dyn Plant> = match o.plant {
        PlantKind::Rk4 => Box::new(Rk4ReducedPlant::new(params, q0, qd0, 2).expect("plant")),
        PlantKind::Ggl | PlantKind::Ode => {
            let formulation = if o.plant == PlantKind::Ggl { Formulation::Ggl } else { Formulation::ReducedOde };
            new_plant(PlantConfig { params, formulation, ..Default::default() }, q0, qd0).expect("plant")
        }
    };
    let mut motor = DcMotors::new(MotorConfig { backlash: o.deadzone, ..Default::default() });
    let n = (duration / ctl.config.ts).round() as usize;
    let s = run_sampled(plant.as_mut(), &mut ctl, &mut motor, n).expect("closed loop");
    if let Some(dir) = &o.csv_dir {
        let name = format!("{dir}/{}_{}_{}g.csv", law.short(), label(&traj), load_g);
        std::fs::write(&name, s.to_csv()).expect("csv");
    }
    s
}

fn label(t: &Trajectory) -> String {
    match t {
        Trajectory::SetPoint { .. } => "setpoint".into(),
        Trajectory::Circle { r, f, .. } => format!("circle_r{r}_f{f}"),
        Trajectory::Line { .. } => "line".into(),
        Trajectory::Square { .. } => "square".into(),
    }
}

fn thesis_row<'a>(table: &'a [(&'a str, &'a [f64])], key: &str) -> Option<&'a [f64]> {
    table.iter().find(|(l, _)| *l == key).map(|(_, v)| *v)
}

fn cell(ours: f64, thesis: Option<f64>) -> String {
    match thesis {
        Some(t) => format!("{ours:.4} ({t})"),
        None => format!("{ours:.4} (–)"),
    }
}

/// One 8-column table (q1: ABS BS APD PD, q2: ABS BS APD PD) and its 4-column average table.
fn write_tables(
    md: &mut String,
    title8: &str,
    title4: &str,
    keys: &[String],
    results: &[[[f64; 2]; 4]],
    t8: &[(&str, &[f64])],
    t4: &[(&str, &[f64])],
) {
    let _ = writeln!(md, "\n**{title8}** — ours (thesis)\n");
    let _ = writeln!(md, "| row | q1 ABS | q1 BS | q1 APD | q1 PD | q2 ABS | q2 BS | q2 APD | q2 PD |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for (key, res) in keys.iter().zip(results) {
        let th = thesis_row(t8, key);
        let mut line = format!("| {key} |");
        for j in 0..2 {
            for (l, r) in res.iter().enumerate() {
                let _ = write!(line, " {} |", cell(r[j], th.map(|v| v[4 * j + l])));
            }
        }
        let _ = writeln!(md, "{line}");
    }
    let _ = writeln!(md, "\n**{title4}** — ours (thesis)\n");
    let _ = writeln!(md, "| row | ABS | BS | APD | PD |");
    let _ = writeln!(md, "|---|---|---|---|---|");
    for (key, res) in keys.iter().zip(results) {
        let th = thesis_row(t4, key);
        let mut line = format!("| {key} |");
        for (l, r) in res.iter().enumerate() {
            let _ = write!(line, " {} |", cell(0.5 * (r[0] + r[1]), th.map(|v| v[l])));
        }
        let _ = writeln!(md, "{line}");
    }
}

#[path = "../common/args.rs"]
mod args;

const OPTS: &[args::Opt] = &[
    args::flag("--full", "also the circles at f = 0.05 and 0.1 Hz (Tables 5-3 to 5-6)"),
    args::opt("--out", "FILE", "write the markdown section into FILE (docs/results.md)"),
    args::flag("--no-deadzone", "the motor without the voltage dead zone"),
    args::opt("--csv-dir", "DIR", "write each run's samples as CSV into DIR"),
    args::opt("--plant", "ggl|ode|rk4", "the plant (default ggl)"),
];

fn main() {
    let cli =
        args::parse("reproduce_ch5", "Chapter-5 error-norm tables (Tables 5-1 to 5-10) by the Rust closed loop.", OPTS);
    let o = Opts {
        full: cli.flag("--full"),
        out: cli.str("--out").map(str::to_string),
        deadzone: !cli.flag("--no-deadzone"),
        csv_dir: cli.str("--csv-dir").map(str::to_string),
        plant: cli.str("--plant").map_or(PlantKind::Ggl, |p| {
            if !matches!(p, "ggl" | "ode" | "rk4") {
                cli.fail(&format!("option --plant = {p:?} is not one of ggl, ode, rk4"));
            }
            PlantKind::parse(p)
        }),
    };
    let start = std::time::Instant::now();
    let mut md = String::new();
    let _ = writeln!(md, "{BEGIN}\n## Chapter 5 in simulation (`reproduce_ch5`)\n");
    let _ = writeln!(
        md,
        "Generated by `cargo run --release -p fivebar-core --example reproduce_ch5 -- {}{}{}--out docs/results.md`. \
Sampled controller at T_s = 0.8 ms (velocity filter (5.1) with τ = 0.1 s, 99 000 counts per link revolution, \
(5.2) inverted, backlash compensation on, 15 V limit), DC motors of (5.2) {}, plant: {}, \
loop order controller → motor → plant. **Timing mode:** computation delay of {} sample(s) (`computation_delay`: \
the voltage computed from the measurement at t_k is applied from t_k+{}; docs/control.md section 8a), velocity \
filter started from the reference's rate q̇_d(0), the motor's direct output (5.2). Gains of sections 5.2/5.3, \
Θ̂(0) = [0.08, 0.08, 0.02, 0.02, 0.03, 0.03, 1.8, 1.8, 0.6, 0.6], BS/PD with the no-load nominal Θ. \
Each run starts at rest at q_d(0). Norm: 2-norm of the sampled (0.8 ms) joint-error sequence q_d - q in degrees over \
one period of the circle (1/f), the line (6 s) and one lap of the square (8 s); average = mean over q1, q2. \
Set point: |q_d - q| at the end of each 5 s phase (Configuration 1 → 2 at t = 0, back at 5 s). Each cell: ours (thesis). \
The thesis's numbers are experiments on the real robot (backlash, friction, unmodelled motor dynamics); \
this is an idealised simulation, so only trends are comparable.\n",
        if o.full { "--full " } else { "" },
        o.plant.flag(),
        if o.deadzone { "" } else { "--no-deadzone " },
        if o.deadzone { "with the voltage dead zone the compensation inverts" } else { "without dead zone" },
        o.plant.describe(),
        ControllerConfig::default().computation_delay,
        ControllerConfig::default().computation_delay
    );

    // Tables 5-1 / 5-2: set point.
    let mut keys = Vec::new();
    let mut res = Vec::new();
    for load in [0.0, 100.0] {
        let mut down = [[0.0; 2]; 4];
        let mut up = [[0.0; 2]; 4];
        for (l, law) in LawKind::ALL.into_iter().enumerate() {
            let s = simulate(law, Trajectory::set_point_1_2_1(SWITCH), load, 2.0 * SWITCH, &o);
            let d = s.error_before_deg(SWITCH);
            let u = s.error_before_deg(2.0 * SWITCH + 1.0);
            down[l] = [d[0].abs(), d[1].abs()];
            up[l] = [u[0].abs(), u[1].abs()];
        }
        keys.push(format!("Downward/{load}"));
        res.push(down);
        keys.push(format!("Upward/{load}"));
        res.push(up);
    }
    // Order as in the thesis: Downward/0, Upward/0, Downward/100, Upward/100.
    write_tables(
        &mut md,
        "Table 5-1 Steady-state error, set point (degrees)",
        "Table 5-2 Average steady-state error (degrees)",
        &keys,
        &res,
        thesis_tables::T5_1,
        thesis_tables::T5_2,
    );
    eprintln!("set point done ({:.1} s)", start.elapsed().as_secs_f64());

    // Tables 5-3 .. 5-8: circles.
    #[allow(clippy::type_complexity)] // (f, label, key, thesis rows at no load, thesis rows with load)
    let freqs: Vec<(f64, &str, &str, &[(&str, &[f64])], &[(&str, &[f64])])> = {
        let mut v: Vec<(f64, &str, &str, &[(&str, &[f64])], &[(&str, &[f64])])> = Vec::new();
        if o.full {
            v.push((
                0.05,
                "Table 5-3 Norms of circle errors, f = 0.05 Hz (degrees)",
                "Table 5-4 Average norms, f = 0.05 Hz (degrees)",
                thesis_tables::T5_3,
                thesis_tables::T5_4,
            ));
            v.push((
                0.1,
                "Table 5-5 Norms of circle errors, f = 0.1 Hz (degrees)",
                "Table 5-6 Average norms, f = 0.1 Hz (degrees)",
                thesis_tables::T5_5,
                thesis_tables::T5_6,
            ));
        }
        v.push((
            0.2,
            "Table 5-7 Norms of circle errors, f = 0.2 Hz (degrees)",
            "Table 5-8 Average norms, f = 0.2 Hz (degrees)",
            thesis_tables::T5_7,
            thesis_tables::T5_8,
        ));
        v
    };
    for (f, t8, t4, th8, th4) in freqs {
        let mut keys = Vec::new();
        let mut res = Vec::new();
        for r in [0.05, 0.1, 0.15, 0.2] {
            for load in [0.0, 100.0, 161.0, 261.0] {
                let mut row = [[0.0; 2]; 4];
                for (l, law) in LawKind::ALL.into_iter().enumerate() {
                    let traj = Trajectory::circle(r, f);
                    let dur = traj.nominal_duration();
                    let s = simulate(law, traj, load, dur, &o);
                    row[l] = s.error_norms_deg(0.0, dur - 1e-9);
                }
                keys.push(format!("{r}/{load}"));
                res.push(row);
            }
        }
        write_tables(&mut md, t8, t4, &keys, &res, th8, th4);
        eprintln!("circles f = {f} done ({:.1} s)", start.elapsed().as_secs_f64());
    }

    // Tables 5-9 / 5-10: line and square.
    let mut keys = Vec::new();
    let mut res = Vec::new();
    for (name, traj) in [("Line", Trajectory::thesis_line()), ("Square", Trajectory::thesis_square())] {
        for load in [0.0, 100.0] {
            let mut row = [[0.0; 2]; 4];
            for (l, law) in LawKind::ALL.into_iter().enumerate() {
                let dur = traj.nominal_duration();
                let s = simulate(law, traj, load, dur, &o);
                row[l] = s.error_norms_deg(0.0, dur - 1e-9);
            }
            keys.push(format!("{name}/{load}"));
            res.push(row);
        }
    }
    write_tables(
        &mut md,
        "Table 5-9 Norms of line and square errors (degrees)",
        "Table 5-10 Average norms, line and square (degrees)",
        &keys,
        &res,
        thesis_tables::T5_9,
        thesis_tables::T5_10,
    );
    let _ = writeln!(md, "\n(computed in {:.1} s)\n{END}", start.elapsed().as_secs_f64());

    match &o.out {
        Some(path) => {
            let old = std::fs::read_to_string(path).unwrap_or_default();
            let new = match (old.find(BEGIN), old.find(END)) {
                (Some(a), Some(b)) if b > a => format!("{}{}{}", &old[..a], md.trim_end(), &old[b + END.len()..]),
                _ => {
                    let sep = if old.is_empty() || old.ends_with("\n\n") {
                        ""
                    } else if old.ends_with('\n') {
                        "\n"
                    } else {
                        "\n\n"
                    };
                    format!("{old}{sep}{}\n", md.trim_end())
                }
            };
            std::fs::write(path, new).expect("write results");
            eprintln!("wrote {path}");
        }
        None => print!("{md}"),
    }
}
