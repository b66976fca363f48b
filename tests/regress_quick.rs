//! The quick subset of the thesis regression suite, through the library API: every
//! static check (inputs, kinematics, mesh stiffness, cases) passes or misses only for a
//! documented reason, and the two short runs give finite numbers.

use gearc::regress::{run, Reference, RegressOptions, Status};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn quick_regression_static_checks_pass_and_runs_are_finite() {
    let reference = Reference::load(&root().join("data/reference.toml")).unwrap();
    let opts = RegressOptions {
        quick: true,
        ..Default::default()
    };
    let reg = run(
        &root().join("models/uofa_stage2.gear"),
        &reference,
        &opts,
        |_| {},
    )
    .unwrap();

    // Kinematics, inputs, stiffness and cases: no failure.
    let failed: Vec<String> = reg
        .checks
        .iter()
        .filter(|c| c.status == Status::Fail)
        .map(|c| {
            format!(
                "{} {}: {:?} vs {:?}",
                c.id, c.quantity, c.gearc, c.published
            )
        })
        .collect();
    assert!(failed.is_empty(), "{failed:#?}");
    for id in [
        "derived.mesh_frequency",
        "derived.sun_speed",
        "derived.carrier_angle",
        "result.k_sp1_min",
        "input.base_radius",
    ] {
        assert!(
            reg.checks
                .iter()
                .any(|c| c.id == id && c.status == Status::Pass),
            "{id} not checked"
        );
    }
    // A known miss must carry its reason.
    for c in &reg.checks {
        if let Status::Known(why) = &c.status {
            assert!(!why.is_empty(), "{}", c.id);
        }
    }
    // Every reference entry is accounted for.
    assert!(
        reg.accounting.iter().all(|a| a.handled),
        "{:#?}",
        reg.accounting
    );
    assert_eq!(
        reg.accounting.len(),
        1 + reference.values.len()
            + reference.conclusions.len()
            + reference.known_inconsistencies.len()
    );
    // The calibration does what the model file says: the planet-bearing spring deflection
    // of Case 1 is the calibration target of the reference (within 1 %).
    let target = reference
        .value("result.planet_bearing_differential")
        .and_then(|v| v.data_rows().first().map(|r| r.numbers[0].value))
        .unwrap();
    let case1 = reg
        .runs
        .iter()
        .find(|r| r.key.case.as_deref() == Some("1"))
        .unwrap();
    let rho = case1.value("mean(avg(rho_cp[*]))");
    assert!((rho / target - 1.0).abs() < 0.01, "{rho} vs {target}");

    // The short runs: complete, every indicator finite.
    assert_eq!(reg.runs.len(), 2);
    for r in &reg.runs {
        assert!(r.error.is_none(), "{:?}", r.error);
        for (name, v) in &r.values {
            assert!(v.is_finite(), "case {:?} {name} = {v}", r.key.case);
        }
    }
    assert!(reg.passed());
    let text = reg.text();
    assert!(text.contains("derived.mesh_frequency"), "{text}");
}
