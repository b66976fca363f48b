//! The thesis comparison for Cases 1 and 2 (no clearance, planet-bearing clearance) at 0 %
//! and 50 % crack, full 3 s runs, judged by the bindings and tiers of
//! `data/reference.toml`: the RMS, kurtosis and peak of x_signal, planet 1's peak from
//! its pin and the planet-carrier displacement must be within their tiers (25 %), the
//! calibration must hold to 1 %, and the thesis's conclusion that the planet clearance
//! changes nothing must hold. Slow in the debug profile, hence ignored; run with
//! `cargo test --release --test regress_thesis -- --ignored --nocapture`.

use gearc::regress::{run, Reference, RegressOptions, Status};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The entries judged here.
const JUDGED: [&str; 5] = [
    "result.rms_x",
    "result.kurtosis_x",
    "result.peak_x_signal",
    "result.peak_planet1_x",
    "result.planet_carrier_relative_displacement",
];
/// The calibration entry and the conclusion checked.
const CALIBRATION: &str = "result.planet_bearing_differential";
const CONCLUSION: &str = "planet_clearance_negligible";

#[test]
#[ignore = "four full 3 s runs: minutes in the debug profile"]
fn thesis_cases_1_and_2_are_within_the_tiers() {
    let mut reference = Reference::load(&root().join("data/reference.toml")).unwrap();
    let keep = ["1", "2"];
    reference.cases.retain(|c, _| keep.contains(&c.as_str()));
    reference
        .values
        .retain(|v| JUDGED.contains(&v.id.as_str()) || v.id == CALIBRATION);
    for v in &mut reference.values {
        v.by_case.retain(|(c, _)| keep.contains(&c.as_str()));
        // Only the 0 % and 50 % rows: the runs of this test.
        for (_, rows) in &mut v.by_case {
            rows.retain(|r| r.first().is_some_and(|p| p.value == 0.0 || p.value == 0.5));
        }
    }
    reference.conclusions.retain(|c| c.id == CONCLUSION);
    let reg = run(
        &root().join("models/uofa_stage2.gear"),
        &reference,
        &RegressOptions::default(),
        |line| eprintln!("{line}"),
    )
    .unwrap();
    println!("{}", reg.text());
    assert_eq!(reg.runs.len(), 4, "cases 1 and 2 at 0 and 50 %");
    assert!(reg.runs.iter().all(|r| r.error.is_none()));
    for id in JUDGED {
        let mine: Vec<_> = reg.checks.iter().filter(|c| c.id == id).collect();
        assert!(!mine.is_empty(), "{id} not checked");
        for c in mine {
            assert_eq!(
                c.status,
                Status::Pass,
                "{id} {} case {:?} {:?}: thesis {:?}, gearc {:?}",
                c.quantity,
                c.case,
                c.sets,
                c.published,
                c.gearc
            );
        }
    }
    let cal = reg.checks.iter().find(|c| c.id == CALIBRATION).unwrap();
    assert_eq!(cal.status, Status::Calibration);
    assert!(cal.relative_difference().abs() < 0.01, "{cal:#?}");
    let concl = reg.conclusions.iter().find(|c| c.id == CONCLUSION).unwrap();
    assert_eq!(concl.status, Status::Pass, "{concl:#?}");
}
