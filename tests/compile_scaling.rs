//! Compile time that grows linearly with the model: the Jacobian of every force is
//! taken term by term (`Differentiator::sum_gradient`), building exactly the nodes the
//! general differentiation builds, and the work it does per coordinate does not grow
//! with the number of planets. Counts, not wall time, so the test cannot flake.

use gearc::assemble::EquationSystem;
use gearc::compile::{Backend, CompiledModel};
use gearc::lang::LoadOptions;
use gearc::pipeline::prepare;
use gearc::symbolic::{Differentiator, NodeId, Wrt};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One planetary stage with `planets` planets (geometry valid up to 400 planets: 2583 +
/// 2617 teeth is a multiple of every count used (13, 25, 100), and the planet circle is wide enough).
fn stage_model(planets: usize) -> String {
    format!(
        "import \"planetary.gear\"\nimport \"gears.gear\"\npart k = SquareWaveStiffness()\n\
         part s1 = PlanetaryStage(sun_teeth = 2583, planet_teeth = 17, ring_teeth = 2617, \
         planets = {planets}, module = 3.175 mm, sun_speed = 20 rad/s, sun_mass = 0.7 kg, \
         planet_mass = 1.822 kg, ring_mass = 5.982 kg, carrier_mass = 3 kg, \
         carrier_disc_radius = 100 mm, sun_mesh_stiffness = k.k, ring_mesh_stiffness = k.k)\n\
         load input(body = s1.sun, torque = 100 N*m)\n\
         load output(body = s1.carrier, torque = -100 N*m * s1.ratio)\n\
         output x = s1.x_signal\n"
    )
}

fn system(path: &Path, case: Option<&str>) -> EquationSystem {
    let load = LoadOptions {
        case: case.map(String::from),
        ..LoadOptions::default()
    };
    prepare(path, &load)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .system
}

/// Every force's gradient, row by row, with the general differentiation (`vars`, then
/// `diff` of the force for each) and with `sum_gradient`: the same derivative nodes, and
/// the graph grows identically after every row (so the tapes, and every result, are
/// bit-identical to what the general differentiation gave).
fn assert_same_gradients(make: impl Fn() -> EquationSystem, what: &str) {
    let mut a = make();
    let mut b = make();
    let (mut da, mut db) = (Differentiator::new(), Differentiator::new());
    for i in 0..a.n() {
        let f = a.forces[i];
        let general: Vec<(u32, NodeId)> = da
            .vars(&a.graph, f)
            .into_iter()
            .map(|j| (j, da.diff(&mut a.graph, f, Wrt::Var(j))))
            .collect();
        let (sum, by_terms) = db.sum_gradient(&mut b.graph, &b.force_terms[i]);
        assert_eq!(sum, b.forces[i], "{what}: force {i}");
        assert_eq!(general, by_terms, "{what}: force {i}");
        assert_eq!(
            a.graph.len(),
            b.graph.len(),
            "{what}: graph after force {i}"
        );
    }
}

#[test]
fn sum_gradient_builds_what_diff_builds() {
    let mut models: Vec<PathBuf> = Vec::new();
    for dir in ["models", "examples"] {
        for e in std::fs::read_dir(root().join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "gear") {
                models.push(p);
            }
        }
    }
    models.sort();
    for path in &models {
        assert_same_gradients(|| system(path, None), &path.display().to_string());
    }
    let thesis = root().join("models/uofa_stage2.gear");
    for case in ["1", "3", "8"] {
        assert_same_gradients(
            || system(&thesis, Some(case)),
            &format!("thesis case {case}"),
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stage.gear");
    std::fs::write(&path, stage_model(13)).unwrap();
    assert_same_gradients(|| system(&path, None), "13 planets");
}

/// Graph nodes, derivatives taken and tape instructions per coordinate stay level from
/// 25 to 100 planets (differentiating each whole sum took 1.8x more derivatives per
/// coordinate at 100 planets than at 25: 1319 against 744).
#[test]
fn compile_work_per_coordinate_does_not_grow() {
    let dir = tempfile::tempdir().unwrap();
    let per_coordinate = |planets: usize| {
        let path = dir.path().join(format!("stage_{planets}.gear"));
        std::fs::write(&path, stage_model(planets)).unwrap();
        let (model, times) = CompiledModel::timed(system(&path, None), Backend::Interpreter);
        let n = model.n as f64;
        [
            times.graph_nodes as f64 / n,
            times.derivatives as f64 / n,
            times.instructions as f64 / n,
        ]
    };
    let small = per_coordinate(25);
    let large = per_coordinate(100);
    for (k, what) in ["graph nodes", "derivatives", "tape instructions"]
        .iter()
        .enumerate()
    {
        assert!(
            large[k] <= 1.1 * small[k],
            "{what} per coordinate: {:.1} at 25 planets, {:.1} at 100",
            small[k],
            large[k]
        );
    }
}

/// The thesis model at another crack level changes tables and nothing else (the cracked
/// sun meshes' tables become one revolution long), so a
/// sweep's compile cache reuses the first compile (a third of a short run's time), and a
/// run on the reused code equals a run on a fresh compile bit for bit.
#[test]
fn crack_levels_share_one_compile_and_run_bit_identically() {
    use gearc::compile::{CacheUse, CompileCache};
    use gearc::simulate::SimOptions;
    let model = root().join("models/uofa_stage2.gear");
    let at = |crack: &str, case: &str| LoadOptions {
        sets: vec![("crack".into(), crack.into())],
        case: Some(case.into()),
    };
    let cache = CompileCache::new();
    let (_, first) = cache.compile(
        prepare(&model, &at("0", "3")).unwrap().system,
        Backend::Native,
    );
    assert_eq!(first, CacheUse::Compiled);
    let (_, other_crack) = cache.compile(
        prepare(&model, &at("0.35", "3")).unwrap().system,
        Backend::Native,
    );
    assert_eq!(
        other_crack,
        CacheUse::Reused,
        "a crack level changes only a table"
    );
    let (_, other_case) = cache.compile(
        prepare(&model, &at("0.35", "1")).unwrap().system,
        Backend::Native,
    );
    assert_eq!(
        other_case,
        CacheUse::Compiled,
        "a case changes the clearances"
    );

    let sim = SimOptions {
        t_end: 0.01,
        ..SimOptions::default()
    };
    let run = |cached: bool| {
        let p = prepare(&model, &at("0.5", "3")).unwrap();
        let limit = gearc::pipeline::DEFAULT_SIZE_LIMIT;
        let r = if cached {
            gearc::pipeline::execute_cached(p, &sim, limit, None, &cache, |_| {})
        } else {
            gearc::pipeline::execute(p, &sim, limit, |_| {})
        };
        r.unwrap().result
    };
    let (reused, fresh) = (run(true), run(false));
    assert_eq!(cache.len(), 2, "the 50 % run reused the case-3 compile");
    assert_eq!(reused.stats.solver.steps, fresh.stats.solver.steps);
    assert_eq!(reused.columns.len(), fresh.columns.len());
    for (a, b) in reused.columns.iter().zip(&fresh.columns) {
        let bits = |c: &Vec<f64>| c.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(a), bits(b));
    }
}
