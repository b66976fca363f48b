//! The statics `gearc check` reports after the equilibrium solve: each mesh's static
//! force (in tension: W0005, with the `drive_side` fix), the floating (zero-stiffness)
//! modes named by the coordinates they move, and divergent (negative-stiffness) modes
//! (W0006). The corpus `tests/broken_statics/` holds models that load and assemble but
//! whose statics warn (insta snapshots); the shipped models give no false alarm.

use gearc::lang::{load, render, LoadOptions};
use gearc::linear::statics::{of_model, Statics};
use gearc::linear::LinearModel;
use std::path::Path;

fn statics_of(path: &Path, case: Option<&str>) -> (LinearModel, Statics, gearc::lang::Loaded) {
    let opts = LoadOptions {
        sets: Vec::new(),
        case: case.map(str::to_string),
    };
    let loaded =
        load(path, &opts).unwrap_or_else(|f| panic!("{}", render(&f.diagnostics, &f.sources)));
    let (lm, s) = of_model(&loaded.model, 600).unwrap();
    (lm, s, loaded)
}

#[test]
fn corpus() {
    let mut files: Vec<_> = std::fs::read_dir("tests/broken_statics")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "gear"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for f in files {
        let stem = f.file_stem().unwrap().to_string_lossy().into_owned();
        let (lm, s, loaded) = statics_of(&f, None);
        let warnings = s.warnings(&lm);
        assert!(!warnings.is_empty(), "{stem}: no warning");
        let text = format!("{}{}", render(&warnings, &loaded.sources), s.describe(&lm));
        insta::assert_snapshot!(format!("statics_{stem}"), text);
    }
}

#[test]
fn the_thesis_model_has_one_free_rotation_and_no_tension() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/uofa_stage2.gear");
    let (lm, s, _) = statics_of(&path, Some("1"));
    assert!(s.warnings(&lm).is_empty());
    assert!(s.meshes.iter().all(|m| m.force > 0.0));
    // The train turns freely with the ring held: one zero-stiffness mode, moving the
    // sun, the carrier and the planets' rotations.
    assert_eq!(s.floating.len(), 1, "{:?}", s.floating);
    assert_eq!(s.floating[0].multiplicity, 1);
    let names: Vec<&str> = s.floating[0]
        .coordinates
        .iter()
        .map(|c| c.0.as_str())
        .collect();
    assert!(
        names.contains(&"carrier.rot") && names.contains(&"sun.rot"),
        "{names:?}"
    );
    assert!(s.divergent.is_empty());
}

#[test]
fn a_floating_sun_and_carrier_are_a_divergent_pair() {
    // Case 8: sun and carrier in their clearances. The mesh preload's geometric
    // stiffness makes their joint translation statically unstable (docs/equations.md):
    // a W0006 pair that says how fast it grows.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/uofa_stage2.gear");
    let (lm, s, _) = statics_of(&path, Some("8"));
    assert_eq!(s.divergent.len(), 1, "{:?}", s.divergent);
    assert_eq!(s.divergent[0].multiplicity, 2);
    assert!(s.divergent[0].eigenvalue < 0.0);
    let w = s.warnings(&lm);
    assert_eq!(w.len(), 1);
    assert_eq!(w[0].code, "W0006");
}

#[test]
fn shipped_models_raise_no_tension_warning() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<_> = ["models", "examples"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "gear"))
        .collect();
    files.sort();
    for f in files {
        let loaded = load(&f, &LoadOptions::default()).unwrap();
        let Ok((lm, s)) = of_model(&loaded.model, 600) else {
            continue;
        };
        let tension: Vec<_> = s
            .warnings(&lm)
            .into_iter()
            .filter(|d| d.code == "W0005")
            .map(|d| d.message)
            .collect();
        assert!(tension.is_empty(), "{}: {tension:?}", f.display());
    }
}
