//! `gearc modes`: the linearisation and modal analysis against closed forms, the
//! Lin & Parker (1999) structure of planetary stages with 3 to 6 planets, and the peaks
//! of a simulated free response.

use gearc::lang::LoadOptions;
use gearc::linear::{linearise, modal_analysis, prepare, ModalAnalysis, ModeType};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn thesis() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models/uofa_stage2.gear")
}

fn sets(pairs: &[(&str, &str)]) -> LoadOptions {
    LoadOptions {
        sets: pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        case: None,
    }
}

fn analyse(path: &Path, opts: &LoadOptions) -> ModalAnalysis {
    let lm = prepare(path, opts).unwrap_or_else(|e| panic!("{e}"));
    let lin = linearise(&lm.compiled).unwrap();
    modal_analysis(&lm, &lin)
}

/// A torsional spur pair (rotations only) with a constant mesh stiffness.
const TORSIONAL_PAIR: &str = r#"
param k = 1.6e9 N/m
param m = 3.175 mm
param rb1 = m * 19 * cos(20 deg) / 2
param rb2 = m * 31 * cos(20 deg) / 2
param j1 = 3.1e-4 kg*m^2
param j2 = 1.7e-3 kg*m^2
body pinion(mass = 0.7 kg, inertia = j1, dofs = [rot], speed = 1200 rpm, base_radius = rb1)
body wheel(mass = 1.8 kg, inertia = j2, dofs = [rot], speed = -1200 rpm * 19 / 31,
           base_radius = rb2, position = [m * (19 + 31) / 2, 0 m])
mesh pair(a = pinion, b = wheel, teeth = [19, 31], module = m, stiffness = k,
          damping = 100 N*s/m)
load drive(body = pinion, torque = 50 N*m)
load brake(body = wheel, torque = 50 N*m * 31 / 19)
"#;

#[test]
fn torsional_spur_pair_matches_the_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pair.gear");
    std::fs::write(&path, TORSIONAL_PAIR).unwrap();
    let a = analyse(&path, &LoadOptions::default());
    assert_eq!(a.modes.len(), 2);
    let rigid = &a.modes[0];
    assert!(rigid.rigid && rigid.frequency_hz == 0.0, "{rigid:?}");
    assert!(rigid.frequency_hz.is_finite());
    let (k, m) = (1.6e9, 3.175e-3);
    let c = (20.0f64).to_radians().cos();
    let (rb1, rb2) = (m * 19.0 * c / 2.0, m * 31.0 * c / 2.0);
    let expected = (k * (rb1 * rb1 / 3.1e-4 + rb2 * rb2 / 1.7e-3)).sqrt() / (2.0 * PI);
    let f = a.modes[1].frequency_hz;
    assert!((f - expected).abs() < 1e-9 * expected, "{f} vs {expected}");
    // All of its strain energy is in the mesh.
    let (name, share) = &a.modes[1].energy[0];
    assert_eq!(name, "pair");
    assert!((share - 1.0).abs() < 1e-6, "{:?}", a.modes[1].energy);
    // The damped eigenvalue: zeta = c / (2 sqrt(k m_eq)) for the equivalent mass.
    let m_eq = 1.0 / (rb1 * rb1 / 3.1e-4 + rb2 * rb2 / 1.7e-3);
    let zeta = 100.0 / (2.0 * (k * m_eq).sqrt());
    let z = a.modes[1].damping_ratio.unwrap();
    assert!((z - zeta).abs() < 1e-6 * zeta, "{z} vs {zeta}");
}

/// Types and multiplicities of distinct eigenvalues: (type, multiplicity, frequency).
fn multiplets(a: &ModalAnalysis) -> Vec<(ModeType, usize, f64)> {
    let mut out: Vec<(ModeType, usize, f64)> = Vec::new();
    let mut i = 0;
    while i < a.modes.len() {
        let m = &a.modes[i];
        out.push((m.kind, m.multiplicity, m.frequency_hz));
        i += m.multiplicity;
    }
    out
}

#[test]
fn planetary_stages_have_the_lin_parker_structure() {
    let mut planet_freqs: Vec<Vec<f64>> = Vec::new();
    for n in [3, 4, 5, 6] {
        // The thesis stage with smaller planets, so that six fit without their tip
        // circles touching: sun 40, planets 20, ring 80; (40 + 80) / N is whole for
        // N = 3 to 6, so the planets are equally spaced in every variant.
        let n_text = n.to_string();
        let opts = sets(&[
            ("planets", &n_text),
            ("sun_teeth", "40"),
            ("planet_teeth", "20"),
            ("ring_teeth", "80"),
        ]);
        let a = analyse(&thesis(), &opts);
        assert_eq!(a.modes.len(), 3 * (n + 3));
        let groups = multiplets(&a);
        let count = |t: ModeType| groups.iter().filter(|g| g.0 == t).count();
        assert_eq!(count(ModeType::Other), 0, "N = {n}: {groups:?}");
        assert_eq!(count(ModeType::Rotational), 6, "N = {n}: {groups:?}");
        assert_eq!(count(ModeType::Translational), 6, "N = {n}: {groups:?}");
        let planet: Vec<_> = groups.iter().filter(|g| g.0 == ModeType::Planet).collect();
        if n == 3 {
            assert!(planet.is_empty(), "{groups:?}");
        } else {
            assert_eq!(planet.len(), 3, "N = {n}: {groups:?}");
            assert!(planet.iter().all(|g| g.1 == n - 3), "N = {n}: {groups:?}");
            planet_freqs.push(planet.iter().map(|g| g.2).collect());
        }
        for g in &groups {
            match g.0 {
                ModeType::Rotational => assert_eq!(g.1, 1),
                ModeType::Translational => assert_eq!(g.1, 2),
                _ => {}
            }
        }
    }
    for f in &planet_freqs[1..] {
        for (x, y) in f.iter().zip(&planet_freqs[0]) {
            assert!((x - y).abs() < 1e-6 * y, "{planet_freqs:?}");
        }
    }
}

#[test]
fn modal_strain_energy_fractions_sum_to_one() {
    let a = analyse(&thesis(), &LoadOptions::default());
    for m in a.modes.iter().filter(|m| !m.rigid && m.eigenvalue > 0.0) {
        let sum: f64 = m.energy.iter().map(|e| e.1).sum();
        assert!((sum - 1.0).abs() < 1e-9, "mode {}: {sum}", m.index);
        assert!(m.energy.iter().all(|e| e.1 >= 0.0));
    }
    // Planet modes: no energy in the sun, carrier or ring bearings (they do not move).
    for m in a.modes.iter().filter(|m| m.kind == ModeType::Planet) {
        for (name, share) in &m.energy {
            if ["sun_bearing", "carrier_bearing", "ring_bearing"].contains(&name.as_str()) {
                assert!(*share < 1e-6, "mode {}: {name} {share}", m.index);
            }
        }
    }
}

#[test]
fn free_response_peaks_sit_at_damped_natural_frequencies() {
    use gearc::simulate::{Init, SimOptions};
    // The shipped spur pair started from rest under its full load: the step response
    // rings at the damped natural frequencies, on top of the mesh-frequency lines.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/spur_pair.gear");
    let opts = LoadOptions::default();
    let a = analyse(&path, &opts);
    let sim = SimOptions {
        t_end: 0.2,
        rate: 100_000.0,
        rtol: 1e-8,
        atol: 1e-14,
        init: Init::Zero,
        ..SimOptions::default()
    };
    let run = gearc::pipeline::run(&path, &opts, &sim, |_| {}).unwrap();
    assert!(run.result.error.is_none(), "{:?}", run.result.error);
    let fm = run.summary.mesh_frequency.unwrap();
    let damped: Vec<f64> = a
        .damped_eigenvalues
        .iter()
        .filter(|z| z[1] > 0.0)
        .map(|z| z[1] / (2.0 * PI))
        .collect();
    // The bearing modes in the pinion's displacement (the mesh deflection's spectrum is
    // crowded with aliases of the square-wave stiffness's harmonics).
    for output in ["pinion_x"] {
        let col = run
            .result
            .outputs
            .iter()
            .position(|o| o.0 == output)
            .unwrap();
        let x = &run.result.columns[col];
        let (f, amp) = gearc::signal::spectrum(x, sim.rate, gearc::signal::Window::Hann);
        let df = f[1] - f[0];
        // The two largest local maxima in 200 Hz - 20 kHz, away from mesh harmonics.
        let mut peaks: Vec<(f64, f64)> = (3..f.len() - 3)
            .filter(|&i| f[i] > 200.0 && f[i] < 20_000.0)
            .filter(|&i| (1..=3).all(|d| amp[i] > amp[i - d] && amp[i] > amp[i + d]))
            .filter(|&i| {
                let h = (f[i] / fm).round();
                (f[i] - h * fm).abs() > 2.0 * df
            })
            .map(|i| (f[i], amp[i]))
            .collect();
        peaks.sort_by(|p, q| q.1.total_cmp(&p.1));
        println!(
            "{output}: largest peaks (Hz, amplitude): {:?}",
            &peaks[..peaks.len().min(8)]
        );
        peaks.truncate(2);
        assert_eq!(peaks.len(), 2, "{peaks:?}");
        for (fp, _) in &peaks {
            let nearest = damped
                .iter()
                .map(|fd| (fd - fp).abs() / fd)
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest <= 0.02,
                "{output}: peak at {fp} Hz is {nearest} (relative) from every mode; {damped:?}"
            );
        }
    }
}
