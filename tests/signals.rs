//! Signals as a sensor sees them (docs/signals.md): accelerations exact from the
//! equations of motion, and the transmission-path functions against their formulas.

use gearc::compile::CompiledModel;
use gearc::lang::LoadOptions;
use gearc::model::path;
use gearc::pipeline::prepare;
use gearc::simulate::{simulate, Init, SimOptions, SimResult};
use std::f64::consts::PI;

/// Loads model text from a temporary file and runs it from rest.
fn run_text(text: &str, t_end: f64, rate: f64) -> SimResult {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.gear");
    std::fs::write(&path, text).unwrap();
    let opts = LoadOptions {
        sets: Vec::new(),
        case: None,
    };
    let p = prepare(&path, &opts).unwrap_or_else(|e| panic!("{e}"));
    let bps = p.system.breakpoints(t_end);
    let cm = CompiledModel::new(p.system);
    let sim = SimOptions {
        t_end,
        rate,
        rtol: 1e-11,
        atol: 1e-14,
        init: Init::Zero,
        ..Default::default()
    };
    let r = simulate(&cm, &bps, &sim, |_| {});
    assert!(r.error.is_none(), "{:?}", r.error);
    r
}

fn column<'a>(r: &'a SimResult, name: &str) -> &'a [f64] {
    let i = r.outputs.iter().position(|o| o.0 == name).unwrap();
    &r.columns[i]
}

const OSCILLATOR: &str = "
param m = 2 kg
param k = 8e4 N/m
param f = 10 N
body mass(mass = m, dofs = [x])
bearing spring(body = mass, on = ground, stiffness = k, damping = 0 N*s/m)
load push(body = mass, force_x = f)
output x = x(mass)
output vx = vx(mass)
output ax = ax(mass)
";

/// A step force on an undamped oscillator from rest: x = F/k (1 - cos wt), so
/// a = (F/m) cos wt = -w^2 (x - F/k) exactly, and the acceleration output is that, not a
/// difference of samples.
#[test]
fn oscillator_acceleration_is_the_analytic_one() {
    let (m, k, f) = (2.0_f64, 8e4_f64, 10.0_f64);
    let w = (k / m).sqrt();
    let r = run_text(OSCILLATOR, 0.05, 20_000.0);
    let (x, a) = (column(&r, "x"), column(&r, "ax"));
    let scale = f / m;
    let mut worst: f64 = 0.0;
    let mut worst_balance: f64 = 0.0;
    for (j, &t) in r.t.iter().enumerate() {
        worst = worst.max((a[j] - scale * (w * t).cos()).abs());
        worst_balance = worst_balance.max((a[j] + w * w * (x[j] - f / k)).abs());
    }
    assert!(worst < 1e-6 * scale, "analytic: {worst} against {scale}");
    // The output is force / inertia at the sample: the balance holds to rounding.
    assert!(worst_balance < 1e-9 * scale, "balance: {worst_balance}");
    assert_eq!(r.outputs[2].1, "m/s^2");
}

/// The largest |a - central difference of v| over the interior samples of a run at
/// `rate`.
fn difference_error(r: &SimResult, v: &str, a: &str) -> f64 {
    let (v, a) = (column(r, v), column(r, a));
    let h = r.t[1] - r.t[0];
    (1..v.len() - 1)
        .map(|j| (a[j] - (v[j + 1] - v[j - 1]) / (2.0 * h)).abs())
        .fold(0.0, f64::max)
}

const SPINNING: &str = "
frame spin(speed = 40 rad/s * (1 + 0.3 * sin(2 * pi * 5 Hz * time)))
body b(mass = 1.5 kg, inertia = 0.01 kg*m^2, dofs = [x, y, rot], frame = spin, speed = 40 rad/s)
bearing s(body = b, on = ground, stiffness = 3e4 N/m, damping = 2 N*s/m,
          torsional_stiffness = 50 N*m/rad, torsional_damping = 0.01 N*m*s/rad)
load fx(body = b, force_x = 5 N * (1 + sin(2 * pi * 7 Hz * time)))
load tq(body = b, torque = 0.2 N*m)
output fixed_vx = fixed_vx(b)
output fixed_ax = fixed_ax(b)
output fixed_vy = fixed_vy(b)
output fixed_ay = fixed_ay(b)
output vrot = vrot(b)
output arot = arot(b)
output rel_vx = rel_vx(b, ground)
output rel_ax = rel_ax(b, ground)
";

/// In a frame with a time-varying speed (an auxiliary angle state), every acceleration
/// agrees with the central difference of its velocity to O(h^2): halving the sample
/// interval cuts the difference by about 4.
#[test]
fn accelerations_match_differenced_velocities_to_second_order() {
    let coarse = run_text(SPINNING, 0.2, 2_000.0);
    let fine = run_text(SPINNING, 0.2, 4_000.0);
    for (v, a) in [
        ("fixed_vx", "fixed_ax"),
        ("fixed_vy", "fixed_ay"),
        ("vrot", "arot"),
        ("rel_vx", "rel_ax"),
    ] {
        let (ec, ef) = (
            difference_error(&coarse, v, a),
            difference_error(&fine, v, a),
        );
        let size = column(&fine, a).iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(ec < 0.05 * size, "{a}: {ec} against {size}");
        let ratio = ec / ef;
        assert!(
            (3.5..4.5).contains(&ratio),
            "{a}: ratio {ratio} ({ec} / {ef})"
        );
    }
}

const PATHS: &str = "
param w = 90 deg
param lambda = 0.7
frame spin(speed = 2 * pi * 3 Hz)
body b(mass = 1 kg, inertia = 1 kg*m^2, frame = spin)
bearing s(body = b, on = ground, stiffness = 1e3 N/m, damping = 1 N*s/m, torsional_stiffness = 1 N*m/rad)
output angle = 2 * pi * 3 Hz * time + 30 deg
output hann = hann_path(2 * pi * 3 Hz * time + 30 deg, w)
output decay = decay_path(2 * pi * 3 Hz * time + 30 deg, lambda)
";

/// The path outputs equal their formulas (model::path) at every sample, over several
/// turns: the window and the attenuation as the source passes the sensor.
#[test]
fn path_outputs_follow_their_formulas() {
    let r = run_text(PATHS, 1.0, 1_000.0);
    let (angle, hann, decay) = (column(&r, "angle"), column(&r, "hann"), column(&r, "decay"));
    let w = PI / 2.0;
    let mut inside = 0;
    for (j, &a) in angle.iter().enumerate() {
        let wrapped = path::wrap_angle(a);
        let want = if wrapped.abs() < w / 2.0 {
            inside += 1;
            0.5 * (1.0 + (2.0 * PI * wrapped / w).cos())
        } else {
            0.0
        };
        assert!((hann[j] - want).abs() < 1e-12, "hann at {}", r.t[j]);
        let want = (-wrapped.abs() / 0.7).exp();
        assert!((decay[j] - want).abs() < 1e-12, "decay at {}", r.t[j]);
    }
    // A quarter-turn window sees the source a quarter of the time.
    let share = inside as f64 / angle.len() as f64;
    assert!((share - 0.25).abs() < 0.01, "{share}");
}
