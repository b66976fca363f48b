//! A sweep checked before any run starts: the model loads in every case with the first
//! grid point's parameter names (an unknown `--param` name, a `--cases` the model lacks
//! or a malformed value is an up-front error, exit 1, not a table of failed rows); the
//! run settings are resolved once, from the command line over the model's
//! `simulation(...)` block over gearc's defaults; one run's size is estimated; and the
//! table's outputs (with units) and the trends' outputs (the model's `primary` ones) are
//! fixed.

use super::{grid, grid_hash, shard, Axis, RunSpec, SweepError};
use crate::lang::diag::codes;
use crate::lang::LoadOptions;
use crate::model::InstanceModel;
use crate::pipeline::{Estimate, PipelineError, RunSettings};
use crate::simulate::SimOptions;
use std::path::{Path, PathBuf};

/// What a sweep is asked to do, before checking.
#[derive(Clone, Debug)]
pub struct SweepRequest<'a> {
    /// The model file.
    pub model: &'a Path,
    /// Cases (outermost), `None` for the model's default case.
    pub cases: &'a [Option<String>],
    /// The swept parameters.
    pub axes: &'a [Axis],
    /// Fixed overrides applied to every run (a column each, with one value).
    pub fixed: &'a [(String, String)],
    /// The shard `(K, N)`, if any.
    pub shard: Option<(usize, usize)>,
    /// The run settings the command line states.
    pub settings: &'a RunSettings,
    /// Everything else about a run (initial state, solver).
    pub base: &'a SimOptions,
    /// Outputs whose indicators go into the table (empty: all).
    pub outputs: &'a [String],
    /// The size limit of one run, bytes.
    pub size_limit: f64,
}

/// A checked sweep, ready to run.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The model file.
    pub model: PathBuf,
    /// Runs in the whole grid (all shards).
    pub grid_runs: usize,
    /// [`grid_hash`] of the whole grid.
    pub grid_hash: String,
    /// The runs of this shard (the whole grid when unsharded).
    pub runs: Vec<RunSpec>,
    /// The shard `(K, N)`, if any.
    pub shard: Option<(usize, usize)>,
    /// The table's parameter columns: the swept axes, then the fixed overrides.
    pub axes: Vec<Axis>,
    /// The resolved settings of every run.
    pub sim: SimOptions,
    /// The outputs in the table, with their units.
    pub outputs: Vec<(String, String)>,
    /// The SI unit of each parameter column whose values are all plain numbers (SI, as
    /// `--set` reads them); a column with a value written with its unit holds text.
    pub axis_units: Vec<(String, String)>,
    /// The outputs whose trends are plotted: those of `--outputs`, else the model's
    /// primary outputs in the table, else the table's first output.
    pub trend_outputs: Vec<String>,
    /// Each declared case's doc string, by case name, for the trend legends.
    pub case_docs: std::collections::BTreeMap<String, String>,
    /// The case a run without `--cases` gets (the model's default case), for its legend.
    pub default_case: Option<String>,
    /// The stiffness tables computed so far, shared by the plan's loads and every run.
    pub stiffness: std::sync::Arc<crate::mesh_stiffness::StiffnessCache>,
    /// The compiled models so far: the runs of one case that differ only in tables (a
    /// crack level) share one compile.
    pub compiled: std::sync::Arc<crate::compile::CompileCache>,
}

/// Whether a failed load is the sweep's own fault (a case or a parameter name the model
/// does not have, a malformed override) rather than one value's.
fn is_argument_error(f: &crate::lang::Failed) -> bool {
    f.diagnostics.iter().any(|d| {
        matches!(
            d.code,
            codes::UNKNOWN_CASE | codes::UNKNOWN_OVERRIDE | codes::BAD_SET
        )
    })
}

fn load_error(f: &crate::lang::Failed) -> SweepError {
    SweepError::Model(PipelineError::Load(Box::new(
        crate::pipeline::Rendered::new(&f.diagnostics, &f.sources),
    )))
}

/// Loads the model in `case` with `sets`; when those values are wrong in themselves
/// (recorded as failed runs later), with the case alone.
fn load_case(
    path: &Path,
    case: &Option<String>,
    sets: &[(String, String)],
    cache: &crate::mesh_stiffness::StiffnessCache,
) -> Result<InstanceModel, SweepError> {
    let with_sets = LoadOptions {
        sets: sets.to_vec(),
        case: case.clone(),
    };
    match crate::lang::load_with(path, &with_sets, cache) {
        Ok(l) => Ok(l.model),
        Err(f) if is_argument_error(&f) => Err(load_error(&f)),
        Err(_) => {
            let bare = LoadOptions {
                sets: Vec::new(),
                case: case.clone(),
            };
            crate::lang::load_with(path, &bare, cache)
                .map(|l| l.model)
                .map_err(|f| load_error(&f))
        }
    }
}

/// Checks a sweep request (see the module docs).
pub fn plan(req: &SweepRequest) -> Result<Plan, SweepError> {
    if let Some(kind) = crate::pipeline::special_file_kind(req.model) {
        return Err(SweepError::Model(PipelineError::NotAFile {
            path: req.model.to_path_buf(),
            kind,
        }));
    }
    let stiffness = std::sync::Arc::new(crate::mesh_stiffness::StiffnessCache::new());
    // Every case loads with the grid's first point (each axis's first value).
    let first: Vec<(String, String)> = req
        .axes
        .iter()
        .filter_map(|a| a.values.first().map(|v| (a.name.clone(), v.clone())))
        .chain(req.fixed.iter().cloned())
        .collect();
    let mut base: Option<InstanceModel> = None;
    for case in req.cases {
        let m = load_case(req.model, case, &first, &stiffness)?;
        base.get_or_insert(m);
    }
    let Some(base_model) = base else {
        return Err(SweepError::Argument("the sweep has no cases".into()));
    };
    let sim = req
        .settings
        .resolve(&base_model.simulation, req.base)
        .map_err(|e| SweepError::Model(e.into()))?;
    if let Ok(system) = crate::assemble::assemble(&base_model) {
        Estimate::of_run(&system, &sim)
            .check(req.size_limit)
            .map_err(|e| SweepError::Model(e.into()))?;
    }
    let all: Vec<(String, String)> = base_model
        .outputs
        .iter()
        .map(|o| (o.name.clone(), o.unit.clone()))
        .collect();
    let outputs = if req.outputs.is_empty() {
        all.clone()
    } else {
        let mut v = Vec::new();
        for name in req.outputs {
            match all.iter().find(|(n, _)| n == name) {
                Some(o) => v.push(o.clone()),
                None => {
                    return Err(SweepError::UnknownOutput {
                        name: name.clone(),
                        available: all
                            .iter()
                            .map(|(n, _)| n.as_str())
                            .collect::<Vec<_>>()
                            .join(", "),
                    })
                }
            }
        }
        v
    };
    // The table's size, before the grid is built (a 4,004,001-run grid of the thesis
    // model would be a 20 GB table).
    let runs = req
        .axes
        .iter()
        .fold(req.cases.len() as f64, |n, a| n * a.values.len() as f64);
    let names: Vec<String> = outputs.iter().map(|(n, _)| n.clone()).collect();
    let columns = super::run::columns(req.axes, &names).len() + req.fixed.len();
    Estimate::of_table(runs, columns)
        .check(req.size_limit)
        .map_err(|e| {
            SweepError::Argument(format!(
                "the grid has {runs} runs; for its results table, {e}"
            ))
        })?;
    let mut whole = grid(req.cases, req.axes);
    for r in &mut whole {
        r.sets.extend(req.fixed.iter().cloned());
    }
    // The outputs the user named, else the model's primary outputs in the table.
    let in_table = |n: &String| outputs.iter().any(|(o, _)| o == n);
    let mut trend_outputs: Vec<String> = if req.outputs.is_empty() {
        base_model
            .outputs
            .iter()
            .filter(|o| o.primary)
            .map(|o| o.name.clone())
            .filter(in_table)
            .collect()
    } else {
        req.outputs.to_vec()
    };
    if trend_outputs.is_empty() {
        trend_outputs.extend(outputs.first().map(|(n, _)| n.clone()));
    }
    let mut axes = req.axes.to_vec();
    axes.extend(req.fixed.iter().map(|(k, v)| Axis {
        name: k.clone(),
        values: vec![v.clone()],
    }));
    let axis_units = axes
        .iter()
        .filter(|a| a.values.iter().all(|v| v.trim().parse::<f64>().is_ok()))
        .filter_map(|a| {
            let p = base_model.parameters.iter().find(|p| p.path == a.name)?;
            Some((a.name.clone(), p.unit.clone()))
        })
        .collect();
    let grid_runs = whole.len();
    let hash = grid_hash(&whole);
    let runs = match req.shard {
        Some((k, n)) => shard(whole, k, n),
        None => whole,
    };
    Ok(Plan {
        model: req.model.to_path_buf(),
        grid_runs,
        grid_hash: hash,
        runs,
        shard: req.shard,
        axes,
        sim,
        outputs,
        axis_units,
        trend_outputs,
        case_docs: base_model
            .cases
            .iter()
            .filter_map(|c| Some((c.name.clone(), c.doc.clone()?)))
            .collect(),
        default_case: base_model.case.clone(),
        stiffness,
        compiled: Default::default(),
    })
}
