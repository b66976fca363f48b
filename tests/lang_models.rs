//! Every model, example and stdlib file loads; the thesis model's cases match
//! `data/reference.toml`.

use gearc::lang::{describe, load, load_str, render, LoadOptions};
use std::path::{Path, PathBuf};

/// The only failure tolerated: the potential-energy stub of `mesh_stiffness` ("not built
/// yet"), until the real implementation is merged.
fn is_stub_error(f: &gearc::lang::Failed) -> bool {
    f.diagnostics
        .iter()
        .filter(|d| d.is_error())
        .all(|d| d.code == "E0306" && d.message.contains("not built yet"))
}

fn gear_files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "gear"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_model_example_and_stdlib_file_loads() {
    let mut count = 0;
    for dir in ["models", "examples", "stdlib"] {
        for f in gear_files(dir) {
            count += 1;
            match load(&f, &LoadOptions::default()) {
                Ok(l) => {
                    let warnings = render(&l.warnings, &l.sources);
                    assert!(warnings.is_empty(), "{}: {warnings}", f.display());
                }
                Err(e) if is_stub_error(&e) => {}
                Err(e) => panic!("{}:\n{}", f.display(), render(&e.diagnostics, &e.sources)),
            }
        }
    }
    assert!(count >= 9, "{count} files");
}

/// The thesis model with constant mesh stiffnesses in place of its potential-energy
/// tables, so these tests read the model's structure without computing tables.
fn uofa(case: Option<&str>, extra: &[(&str, &str)]) -> gearc::model::InstanceModel {
    let mut sets: Vec<(String, String)> = vec![
        ("sun_mesh_stiffness".into(), "1.5e9 N/m".into()),
        ("ring_mesh_stiffness".into(), "2e9 N/m".into()),
    ];
    sets.extend(extra.iter().map(|(k, v)| (k.to_string(), v.to_string())));
    let opts = LoadOptions {
        sets,
        case: case.map(str::to_string),
    };
    match load(Path::new("models/uofa_stage2.gear"), &opts) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", render(&e.diagnostics, &e.sources)),
    }
}

/// The numbers of reference entry `id`, times `scale` (to SI).
fn thesis_numbers(reference: &toml::Value, id: &str, scale: f64) -> Vec<f64> {
    let entry = reference["value"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["id"].as_str() == Some(id))
        .unwrap_or_else(|| panic!("no {id} in data/reference.toml"));
    entry["value"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_float().unwrap() * scale)
        .collect()
}

#[test]
fn uofa_cases_switch_the_clearances_as_in_reference_toml() {
    let text = std::fs::read_to_string("data/reference.toml").unwrap();
    let reference: toml::Value = toml::from_str(&text).unwrap();
    let cases = reference["cases"].as_table().unwrap();
    assert_eq!(cases.len(), 8);
    for (name, on) in cases {
        let on: Vec<&str> = on
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        let m = uofa(Some(name), &[]);
        assert_eq!(m.case.as_deref(), Some(name.as_str()));
        let clearance = |b: &str| m.bearings.iter().find(|x| x.name == b).unwrap().clearance;
        let want = |what: &str, v: f64| if on.contains(&what) { v } else { 0.0 };
        let [carrier_on, sun_on, planet_on] =
            thesis_numbers(&reference, "input.clearance", 1e-3)[..]
        else {
            panic!("input.clearance: carrier, sun, planet")
        };
        assert!(
            (clearance("sun_bearing") - want("sun", sun_on)).abs() < 1e-12,
            "case {name}"
        );
        assert!(
            (clearance("carrier_bearing") - want("carrier", carrier_on)).abs() < 1e-12,
            "case {name}"
        );
        for n in 1..=4 {
            let c = clearance(&format!("planet_bearing[{n}]"));
            assert!((c - want("planet", planet_on)).abs() < 1e-12, "case {name}");
        }
    }
}

#[test]
fn uofa_structure_and_kinematics() {
    let m = uofa(None, &[]);
    assert_eq!(m.case.as_deref(), Some("1"), "default case");
    assert_eq!(m.bodies.len(), 7);
    assert_eq!(m.meshes.len(), 8);
    assert_eq!(m.frames.len(), 2);
    let fc = m.frames[1].speed.as_const().unwrap() / (2.0 * std::f64::consts::PI);
    assert!((fc - 0.14778).abs() < 1e-5, "carrier {fc} Hz");
    let sun = &m.bodies[0];
    assert!((sun.speed / (2.0 * std::f64::consts::PI) - 0.77778).abs() < 1e-5);
    let p2 = m.bodies.iter().find(|b| b.name == "planet[2]").unwrap();
    assert!(p2.position[0].abs() < 1e-12 && (p2.position[1] - 0.079375).abs() < 1e-12);
    let rb: Vec<f64> = m.meshes[1].base_radius.to_vec();
    let text = std::fs::read_to_string("data/reference.toml").unwrap();
    let reference: toml::Value = toml::from_str(&text).unwrap();
    let radii = thesis_numbers(&reference, "input.base_radius", 1e-3); // sun, planet, ring
    assert!((rb[0] - radii[2]).abs() < 1e-4 && (rb[1] - radii[1]).abs() < 1e-4);
    assert!(m.meshes.iter().all(|x| x.phase.is_none()));
    let torque = |n: &str| {
        m.loads
            .iter()
            .find(|l| l.name == n)
            .unwrap()
            .value
            .as_const()
            .unwrap()
    };
    let param = |p: &str| m.parameters.iter().find(|x| x.path == p).unwrap().value;
    // Ring fixed: the carrier's torque balances the sun's times (Z_s + Z_r) / Z_s.
    let ratio = (param("sun_teeth") + param("ring_teeth")) / param("sun_teeth");
    assert!(
        (torque("output") + torque("input") * ratio).abs() < 1e-9,
        "torques balance"
    );
    let names: Vec<&str> = m.outputs.iter().map(|o| o.name.as_str()).collect();
    for n in ["x_signal", "y_signal", "sun_x", "planet_y[4]", "rho_cp[3]"] {
        assert!(names.contains(&n), "{n}");
    }
    let crack = m.parameters.iter().find(|p| p.path == "crack").unwrap();
    assert_eq!(crack.value, 0.5);
    let m = uofa(
        Some("8"),
        &[("crack", "0.3"), ("sun_bearing.clearance", "0")],
    );
    assert_eq!(m.bearings[0].clearance, 0.0);
    assert_eq!(
        m.parameters
            .iter()
            .find(|p| p.path == "crack")
            .unwrap()
            .value,
        0.3
    );
}

#[test]
fn describe_lists_the_spur_pair() {
    let l = load(
        Path::new("examples/spur_pair.gear"),
        &LoadOptions::default(),
    )
    .unwrap();
    insta::assert_snapshot!("describe_spur_pair", describe(&l.model));
    let json = gearc::lang::describe_json(&l.model);
    assert!(json.contains("\"model\": \"spur_pair\""), "{json}");
}

#[test]
fn the_two_stage_rig_ties_its_shaft() {
    let m = load(
        Path::new("examples/two_stage.gear"),
        &LoadOptions::default(),
    )
    .unwrap()
    .model;
    assert_eq!(m.joints.len(), 1);
    let j = &m.joints[0];
    assert_eq!(m.bodies[j.a].name, "stage1.carrier");
    assert_eq!(m.bodies[j.b].name, "stage2.sun");
    assert!(j.dofs.rot && !j.dofs.x);
    assert_eq!(m.bodies.len(), 6 + 7);
}

#[test]
fn imports_resolve_through_gearc_stdlib_relative_names() {
    let src = "import \"gears.gear\"\npart g = SpurGear(teeth = 20, module = 2 mm, mass = 1 kg)\n";
    let m = load_str("inline.gear", src, &LoadOptions::default())
        .unwrap()
        .model;
    assert_eq!(m.bodies[0].name, "g.gear");
    assert!((m.bodies[0].base_radius.unwrap() - 0.02 * 20f64.to_radians().cos()).abs() < 1e-12);
}
