//! Checks that need no simulation: the reference's static bindings (expressions of the
//! model's parameters and elements), its cases (which bearings have a clearance) and the
//! windows where a mesh's table drops below its baseline table.

use super::expr::{glob, Expr, Scope, Value};
use super::reference::{Bind, RefValue, Row, RunOverrides};
use super::runs::{fill, is_run_bind, RunKey};
use super::{judge, Check, Reference, RegressError, Status, Tolerance, Val};
use crate::lang::LoadOptions;
use crate::model::{InstanceModel, SimulationDefaults};
use crate::pipeline::{prepare, Prepared};
use std::path::Path;

/// Time step of the drop-window search, s.
const WINDOW_STEP: f64 = 1e-4;
/// Relative drop of a table below its baseline that counts as a drop.
const DROP_THRESHOLD: f64 = 1e-3;

/// A window where a mesh's table lies below its baseline table.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct DropWindow {
    /// The mesh.
    pub mesh: String,
    /// Start, s.
    pub start: f64,
    /// End, s.
    pub end: f64,
}

/// What the static checks produce.
pub(crate) struct Statics {
    /// The comparisons.
    pub checks: Vec<Check>,
    /// The model's simulation block (default case).
    pub simulation: SimulationDefaults,
    /// gearc's frequency of the report's mesh, Hz (NaN without one).
    pub mesh_frequency: f64,
}

/// Prepared models by run key, so each case and parameter set is loaded once.
struct Models<'a> {
    path: &'a Path,
    loaded: Vec<(RunKey, Prepared)>,
}

impl Models<'_> {
    fn get(&mut self, key: &RunKey) -> Result<&Prepared, RegressError> {
        if let Some(i) = self.loaded.iter().position(|(k, _)| k.same(key)) {
            return Ok(&self.loaded[i].1);
        }
        let p = load(self.path, key)?;
        self.loaded.push((key.clone(), p));
        Ok(&self.loaded.last().expect("just pushed").1)
    }
}

fn load(model: &Path, key: &RunKey) -> Result<Prepared, RegressError> {
    let opts = LoadOptions {
        sets: key
            .sets
            .iter()
            .map(|(k, v)| (k.clone(), format!("{v}")))
            .chain(key.run.set.iter().map(|(k, v)| (k.clone(), v.clone())))
            .collect(),
        case: key.case.clone(),
    };
    prepare(model, &opts).map_err(|e| RegressError::Model(e.to_string()))
}

fn bad(v: &RefValue, b: &Bind, e: String) -> RegressError {
    RegressError::Model(format!(
        "error: reference value `{}`, `{}`: {e}\n",
        v.id, b.quantity
    ))
}

/// Runs every static check of the reference.
pub(crate) fn check(model: &Path, reference: &Reference) -> Result<Statics, RegressError> {
    let mut models = Models {
        path: model,
        loaded: Vec::new(),
    };
    let base = models.get(&RunKey::default())?;
    let simulation = base.model.simulation.clone();
    let mesh_frequency = reference
        .report
        .mesh
        .as_ref()
        .and_then(|m| base.model.meshes.iter().position(|x| &x.name == m))
        .map_or(f64::NAN, |i| base.system.mesh_kinematics[i].frequency);
    let mut checks = case_checks(&mut models, reference)?;
    for v in &reference.values {
        for b in v.binds.iter().filter(|b| !is_run_bind(b)) {
            for row in v.data_rows() {
                checks.extend(bind_checks(&mut models, reference, v, b, &row)?);
            }
        }
    }
    Ok(Statics {
        checks,
        simulation,
        mesh_frequency,
    })
}

/// The model state of a static binding's row.
fn static_key(b: &Bind, row: &Row) -> RunKey {
    let mut sets: Vec<(String, f64)> = b.at.iter().map(|(k, v)| (k.clone(), *v)).collect();
    sets.extend(
        b.set
            .iter()
            .zip(&row.numbers)
            .map(|(n, p)| (n.clone(), p.value)),
    );
    let case = b.case.clone().or_else(|| row.case.clone());
    let run = RunOverrides {
        set: b.run.set.clone(),
        ..RunOverrides::default()
    };
    RunKey::new(case, sets, run)
}

/// The element names a binding repeats over (one empty name when it does not).
fn each(b: &Bind, m: &InstanceModel) -> Vec<String> {
    let names: Vec<&str> = if let Some(p) = &b.each_body {
        m.bodies
            .iter()
            .map(|x| x.name.as_str())
            .filter(|n| glob(p, n))
            .collect()
    } else if let Some(p) = &b.each_mesh {
        m.meshes
            .iter()
            .map(|x| x.name.as_str())
            .filter(|n| glob(p, n))
            .collect()
    } else if let Some(p) = &b.each_bearing {
        m.bearings
            .iter()
            .map(|x| x.name.as_str())
            .filter(|n| glob(p, n))
            .collect()
    } else {
        return vec![String::new()];
    };
    names.into_iter().map(String::from).collect()
}

/// The checks of one static binding on one row.
fn bind_checks(
    models: &mut Models,
    reference: &Reference,
    v: &RefValue,
    b: &Bind,
    row: &Row,
) -> Result<Vec<Check>, RegressError> {
    let nums: Vec<f64> = row.numbers.iter().map(|p| p.value).collect();
    let key = static_key(b, row);
    if let Some(ind @ ("drop_start" | "drop_end")) = b.indicator.as_deref() {
        let mesh = fill(b.mesh.as_deref().unwrap_or_default(), &nums);
        let mut base = key.clone();
        base.sets.retain(|s| !b.baseline.contains_key(&s.0));
        base.sets
            .extend(b.baseline.iter().map(|(k, x)| (k.clone(), *x)));
        let base = RunKey::new(base.case, base.sets, RunOverrides::default());
        let windows = windows_of(models, &mesh, &key, &base)?;
        let col = b.column.unwrap_or(nums.len().saturating_sub(1));
        let want = nums.get(col).copied().unwrap_or(f64::NAN);
        let pick = |w: &DropWindow| if ind == "drop_start" { w.start } else { w.end };
        let got = windows
            .iter()
            .map(pick)
            .min_by(|a, c| (a - want).abs().total_cmp(&(c - want).abs()))
            .unwrap_or(f64::NAN);
        return Ok(vec![judge(reference, v, b, row, got, Some(&key))?]);
    }
    let text = b
        .model
        .as_deref()
        .ok_or_else(|| bad(v, b, "needs `model`, `signal` or a drop indicator".into()))?;
    let p = models.get(&key)?;
    let mut out = Vec::new();
    for name in each(b, &p.model) {
        let expr =
            Expr::parse(&fill(&text.replace("{}", &name), &nums)).map_err(|e| bad(v, b, e))?;
        let got = expr
            .eval(&ModelScope { p, row: &nums })
            .and_then(Value::scalar)
            .map_err(|e| bad(v, b, e))?;
        let mut bind = b.clone();
        bind.quantity = b.quantity.replace("{}", &name);
        out.push(judge(reference, v, &bind, row, got, Some(&key))?);
    }
    if out.is_empty() {
        return Err(bad(
            v,
            b,
            "no element of the model matches the `each_*` pattern".into(),
        ));
    }
    Ok(out)
}

/// `[cases]`: which of the labels of `[bind.cases]` have a bearing with a clearance in
/// each case of the model; a bearing with clearance no label covers shows as its name.
fn case_checks(models: &mut Models, reference: &Reference) -> Result<Vec<Check>, RegressError> {
    let mut out = Vec::new();
    for case in reference.case_names() {
        let mut want = reference.cases[&case].clone();
        want.sort();
        let key = RunKey::new(Some(case.clone()), Vec::new(), RunOverrides::default());
        let p = models.get(&key)?;
        let mut got: Vec<String> = Vec::new();
        for b in p.model.bearings.iter().filter(|b| b.clearance > 0.0) {
            let label = reference
                .case_bearings
                .iter()
                .find(|(_, pats)| pats.iter().any(|pat| glob(pat, &b.name)))
                .map_or_else(|| b.name.clone(), |(l, _)| l.clone());
            if !got.contains(&label) {
                got.push(label);
            }
        }
        got.sort();
        let status = if got == want {
            Status::Pass
        } else {
            Status::Fail
        };
        out.push(Check {
            id: "cases".into(),
            quantity: "bearings with clearance".into(),
            case: Some(case),
            sets: Vec::new(),
            unit: String::new(),
            published: Val::Text(format!("[{}]", want.join(", "))),
            gearc: Val::Text(format!("[{}]", got.join(", "))),
            tolerance: Tolerance::Exact,
            status,
        });
    }
    Ok(out)
}

/// Names and functions of a prepared model: parameters, the row's numbers `v0`, ..., and
/// properties of named elements.
struct ModelScope<'a> {
    p: &'a Prepared,
    row: &'a [f64],
}

impl ModelScope<'_> {
    fn element<'b>(&self, args: &'b [Expr], f: &str) -> Result<&'b str, String> {
        args.first()
            .and_then(Expr::as_name)
            .ok_or_else(|| format!("`{f}` takes an element name first"))
    }

    fn index(&self, args: &[Expr], f: &str) -> Result<usize, String> {
        match args.get(1) {
            None => Ok(0),
            Some(e) => {
                let v = e.eval(self)?.scalar()?;
                Ok(v.max(0.0) as usize).and_then(|i| {
                    if v.fract() == 0.0 {
                        Ok(i)
                    } else {
                        Err(format!("`{f}`: index {v} is not a whole number"))
                    }
                })
            }
        }
    }

    fn body(&self, name: &str) -> Result<&crate::model::Body, String> {
        let m = &self.p.model;
        m.bodies
            .iter()
            .find(|b| b.name == name)
            .ok_or_else(|| format!("no body `{name}` in the model"))
    }

    fn mesh(&self, name: &str) -> Result<usize, String> {
        self.p
            .model
            .meshes
            .iter()
            .position(|x| x.name == name)
            .ok_or_else(|| format!("no mesh `{name}` in the model"))
    }

    fn bearing(&self, name: &str) -> Result<&crate::model::Bearing, String> {
        self.p
            .model
            .bearings
            .iter()
            .find(|b| b.name == name)
            .ok_or_else(|| format!("no bearing `{name}` in the model"))
    }
}

impl Scope for ModelScope<'_> {
    fn name(&self, name: &str) -> Result<Value, String> {
        if let Some(v) = name
            .strip_prefix('v')
            .and_then(|i| i.parse::<usize>().ok())
            .and_then(|i| self.row.get(i))
        {
            return Ok(Value::Scalar(*v));
        }
        self.p
            .model
            .parameters
            .iter()
            .find(|p| p.path == name)
            .map(|p| Value::Scalar(p.value))
            .ok_or_else(|| format!("no parameter `{name}` in the model"))
    }

    fn call(&self, f: &str, args: &[Expr]) -> Result<Value, String> {
        let m = &self.p.model;
        let sys = &self.p.system;
        let v = match f {
            "t_end" => m.simulation.t_end.unwrap_or(f64::NAN),
            "count_bodies" => {
                let p = self.element(args, f)?;
                m.bodies.iter().filter(|b| glob(p, &b.name)).count() as f64
            }
            "mass" => self.body(self.element(args, f)?)?.mass,
            "inertia" => self.body(self.element(args, f)?)?.inertia,
            "speed" => self.body(self.element(args, f)?)?.speed,
            "base_radius" => {
                let name = self.element(args, f)?;
                self.body(name)?
                    .base_radius
                    .ok_or_else(|| format!("body `{name}` has no base radius"))?
            }
            "teeth" => {
                let i = self.mesh(self.element(args, f)?)?;
                let k = self.index(args, f)?;
                *m.meshes[i]
                    .teeth
                    .get(k)
                    .ok_or_else(|| format!("`teeth`: index {k} of a pair (0 or 1)"))?
                    as f64
            }
            "module" => m.meshes[self.mesh(self.element(args, f)?)?].module,
            "pressure_angle" => m.meshes[self.mesh(self.element(args, f)?)?].pressure_angle,
            "mesh_frequency" => sys.mesh_kinematics[self.mesh(self.element(args, f)?)?].frequency,
            "mesh_phase" => sys.mesh_kinematics[self.mesh(self.element(args, f)?)?].phase,
            "k_min" | "k_max" => {
                let t = &sys.tables[self.mesh(self.element(args, f)?)?];
                let (init, pick): (f64, fn(f64, f64) -> f64) = if f == "k_min" {
                    (f64::INFINITY, f64::min)
                } else {
                    (f64::NEG_INFINITY, f64::max)
                };
                t.y.iter().copied().fold(init, pick)
            }
            "stiffness" | "damping" => {
                let b = self.bearing(self.element(args, f)?)?;
                let k = self.index(args, f)?.min(1);
                if f == "stiffness" {
                    b.stiffness[k]
                } else {
                    b.damping[k]
                }
            }
            "clearance" => self.bearing(self.element(args, f)?)?.clearance,
            _ => {
                return Err(format!(
                    "unknown function `{f}` (static quantities know t_end, count_bodies, mass, \
                     inertia, speed, base_radius, teeth, module, pressure_angle, \
                     mesh_frequency, mesh_phase, k_min, k_max, stiffness, damping, clearance)"
                ))
            }
        };
        Ok(Value::Scalar(v))
    }
}

/// The windows of meshes matching `pattern` where the table at `at` lies below the table
/// at `baseline`, over the model's simulated span, sorted by start.
pub(crate) fn drop_windows(
    model: &Path,
    pattern: &str,
    at: &RunKey,
    baseline: &RunKey,
) -> Result<Vec<DropWindow>, RegressError> {
    let mut models = Models {
        path: model,
        loaded: Vec::new(),
    };
    let at = RunKey::new(at.case.clone(), at.sets.clone(), RunOverrides::default());
    let baseline = RunKey::new(
        baseline.case.clone(),
        baseline.sets.clone(),
        RunOverrides::default(),
    );
    windows_of(&mut models, pattern, &at, &baseline)
}

fn windows_of(
    models: &mut Models,
    pattern: &str,
    at: &RunKey,
    baseline: &RunKey,
) -> Result<Vec<DropWindow>, RegressError> {
    models.get(baseline)?;
    let i_base = models
        .loaded
        .iter()
        .position(|(k, _)| k.same(baseline))
        .expect("loaded");
    models.get(at)?;
    let i_at = models
        .loaded
        .iter()
        .position(|(k, _)| k.same(at))
        .expect("loaded");
    let (cracked, healthy) = (&models.loaded[i_at].1, &models.loaded[i_base].1);
    let t_end = cracked.model.simulation.t_end.unwrap_or(1.0);
    let steps = (t_end / WINDOW_STEP).round() as usize;
    let mut out = Vec::new();
    for (i, mesh) in cracked.model.meshes.iter().enumerate() {
        if !glob(pattern, &mesh.name) {
            continue;
        }
        let kin = &cracked.system.mesh_kinematics[i];
        let (kc, kh) = (&cracked.system.tables[i], &healthy.system.tables[i]);
        let mut start = None;
        for s in 0..=steps {
            let t = s as f64 * WINDOW_STEP;
            let u = kin.position(t);
            let dropped = kc.eval(u) < kh.eval(u) * (1.0 - DROP_THRESHOLD);
            match (dropped, start) {
                (true, None) => start = Some(t),
                (false, Some(t0)) => {
                    out.push(DropWindow {
                        mesh: mesh.name.clone(),
                        start: t0,
                        end: t - WINDOW_STEP,
                    });
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(t0) = start {
            out.push(DropWindow {
                mesh: mesh.name.clone(),
                start: t0,
                end: t_end,
            });
        }
    }
    out.sort_by(|a, b| a.start.total_cmp(&b.start));
    Ok(out)
}
