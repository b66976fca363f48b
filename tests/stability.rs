//! `gearc stability`: Floquet analysis against the Mathieu equation's first instability
//! tongue, against the growth of a direct simulation, and on the thesis model.

use gearc::lang::LoadOptions;
use gearc::linear::floquet::{floquet, Floquet};
use gearc::linear::{linearise, prepare};
use std::path::Path;

/// x'' + c x' + (a + 2 q cos 2t) x = 0 as a model: a gear of unit inertia and unit base
/// radius meshing with a fixed gear, the mesh stiffness a table of a + 2 q cos(2 pi s)
/// over one tooth cycle s, turned at one cycle per pi seconds. A torque `load` makes a
/// direct simulation start away from rest.
fn mathieu_model(a: f64, q: f64, c: f64, load: f64) -> String {
    let knots = 512;
    let xs: Vec<String> = (0..=knots)
        .map(|i| format!("{}", i as f64 / knots as f64))
        .collect();
    let ys: Vec<String> = (0..=knots)
        .map(|i| {
            let s = i as f64 / knots as f64;
            format!("{:e}", a + 2.0 * q * (2.0 * std::f64::consts::PI * s).cos())
        })
        .collect();
    format!(
        r#"
param m = 2 m / (20 * cos(20 deg))
body x(mass = 1 kg, inertia = 1 kg*m^2, dofs = [rot], speed = 0.1 rad/s, base_radius = 1 m)
body fixed(mass = 1 kg, inertia = 1 kg*m^2, dofs = [], speed = -0.1 rad/s, base_radius = 1 m,
           position = [m * 20, 0 m])
mesh pair(a = x, b = fixed, teeth = [20, 20], module = m, damping = {c} N*s/m,
          stiffness = table(period = 1, x = [{}], y = [{}] N/m))
load push(body = x, torque = {load} N*m)
output deflection = mesh_deflection(pair)
"#,
        xs.join(", "),
        ys.join(", ")
    )
}

fn analyse_text(text: &str) -> Floquet {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mathieu.gear");
    std::fs::write(&path, text).unwrap();
    let lm = prepare(&path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let lin = linearise(&lm.compiled).unwrap();
    let period = lm.period.clone().expect("the stiffness varies");
    floquet(&lm.compiled, &lin, &period, &lm.breakpoints).unwrap()
}

fn unstable(a: f64, q: f64) -> bool {
    let f = analyse_text(&mathieu_model(a, q, 0.0, 0.0));
    f.max_exponent_per_s > 1e-4
}

/// The boundary of instability in `a` between a stable `lo` and an unstable `hi`.
fn boundary(mut stable_a: f64, mut unstable_a: f64, q: f64) -> f64 {
    for _ in 0..16 {
        let mid = 0.5 * (stable_a + unstable_a);
        if unstable(mid, q) {
            unstable_a = mid;
        } else {
            stable_a = mid;
        }
    }
    0.5 * (stable_a + unstable_a)
}

#[test]
fn mathieu_period_is_pi() {
    let f = analyse_text(&mathieu_model(1.0, 0.2, 0.0, 0.0));
    assert!(
        (f.period.seconds - std::f64::consts::PI).abs() < 1e-9,
        "{}",
        f.period.seconds
    );
    // Undamped: the multipliers' product is det Phi = 1 (Liouville).
    let m = &f.multipliers;
    let prod = [
        m[0][0] * m[1][0] - m[0][1] * m[1][1],
        m[0][0] * m[1][1] + m[0][1] * m[1][0],
    ];
    assert!(
        (prod[0] - 1.0).abs() < 1e-6 && prod[1].abs() < 1e-6,
        "{m:?}"
    );
}

#[test]
fn mathieu_first_tongue_matches_the_published_boundaries() {
    // Abramowitz & Stegun 20.2.25: the characteristic values bounding the first tongue.
    for q in [0.1f64, 0.3] {
        let a1 = 1.0 + q - q * q / 8.0 - q.powi(3) / 64.0 - q.powi(4) / 1536.0
            + 11.0 * q.powi(5) / 36864.0;
        let b1 = 1.0 - q - q * q / 8.0 + q.powi(3) / 64.0
            - q.powi(4) / 1536.0
            - 11.0 * q.powi(5) / 36864.0;
        let lower = boundary(b1 - 0.05, 1.0, q);
        let upper = boundary(a1 + 0.05, 1.0, q);
        assert!((lower - b1).abs() < 2e-4, "q = {q}: lower {lower} vs {b1}");
        assert!((upper - a1).abs() < 2e-4, "q = {q}: upper {upper} vs {a1}");
    }
}

#[test]
fn floquet_exponent_matches_the_growth_of_a_direct_simulation() {
    use gearc::simulate::{Init, SimOptions};
    let (a, q, c) = (1.0, 0.2, 0.02);
    let text = mathieu_model(a, q, c, 1.0);
    let f = analyse_text(&text);
    assert_eq!(f.verdict(), "unstable");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mathieu.gear");
    std::fs::write(&path, &text).unwrap();
    let sim = SimOptions {
        t_end: 150.0,
        rate: 50.0,
        rtol: 1e-9,
        atol: 1e-12,
        init: Init::Equilibrium,
        ..SimOptions::default()
    };
    let run = gearc::pipeline::run(&path, &LoadOptions::default(), &sim, |_| {}).unwrap();
    assert!(run.result.error.is_none(), "{:?}", run.result.error);
    let x = &run.result.columns[0];
    let t = &run.result.t;
    // Peak |x| over each period pi, then the slope of its log over the second half.
    let period = std::f64::consts::PI;
    let mut peaks: Vec<(f64, f64)> = Vec::new();
    let mut k = 0.0;
    while (k + 1.0) * period <= t[t.len() - 1] {
        let peak = t
            .iter()
            .zip(x)
            .filter(|(ti, _)| **ti >= k * period && **ti < (k + 1.0) * period)
            .map(|(_, v)| v.abs())
            .fold(0.0, f64::max);
        peaks.push(((k + 0.5) * period, peak.ln()));
        k += 1.0;
    }
    let late: Vec<_> = peaks[peaks.len() / 2..].to_vec();
    let n = late.len() as f64;
    let (mx, my) = (
        late.iter().map(|p| p.0).sum::<f64>() / n,
        late.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = late.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / late.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    let mu = f.max_exponent_per_s;
    assert!(mu > 0.05, "{mu}");
    assert!(
        (slope - mu).abs() < 0.02 * mu,
        "simulated growth {slope} vs Floquet {mu}"
    );
}

/// The thesis stage floats in rotation (no torque resists a rigid turn of the train):
/// that pair is taken out by the symmetry, and every other solution decays.
#[test]
fn thesis_model_has_no_growing_solution() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/uofa_stage2.gear");
    let lm = prepare(&path, &LoadOptions::default()).unwrap();
    let lin = linearise(&lm.compiled).unwrap();
    let period = lm.period.clone().unwrap();
    let f = floquet(&lm.compiled, &lin, &period, &lm.breakpoints).unwrap();
    println!(
        "T = {} s, max exponent {} 1/s (tolerance {}), {} rigid multipliers, {} steps",
        period.seconds, f.max_exponent_per_s, f.tolerance_per_s, f.rigid, f.steps
    );
    assert!(f.stable(), "max exponent {} 1/s", f.max_exponent_per_s);
    assert!(f.exponents.iter().all(|&e| e <= f.tolerance_per_s));
    // One rigid shape: its angle (multiplier 1) and its rate.
    assert_eq!(f.rigid, 2);
    assert_eq!(f.multipliers.len(), 42);
    // Every elastic mode decays at least as fast as its damping at mean stiffness
    // allows to resolve: nothing within 1e-6 of |mu| = 1 besides the rigid pair.
    for m in &f.multipliers[..f.multipliers.len() - f.rigid] {
        assert!(m[0].hypot(m[1]) < 1e-6, "{m:?}");
    }
    // Left in, the rigid pair shows the quasi-static orbit's error (reported, not used).
    let u = f.undeflated_max_exponent_per_s.unwrap();
    assert!(u > f.max_exponent_per_s, "{u}");
}
