//! The regression suite: runs what a reference file (`data/reference.toml` for the
//! thesis model) needs and compares every number it states with gearc's, each within the
//! tolerance tier its binding names, and checks the source's conclusions as relations
//! between runs.
//!
//! Nothing here knows a particular model: the reference file binds each number to the
//! model (an output or expression and an indicator, or a static quantity; the case and
//! parameter values; the tolerance tier and its reason). See `docs/regress.md`.
//!
//! A check has one of five statuses ([`Status`]): it passes, fails, misses for a reason
//! the source itself documents (`known`: e.g. the thesis's module 3.2 mm against its own
//! base radii), was used for calibration, or is information only. Only `fail` makes the
//! command exit non-zero; every other miss is listed with its reason.

mod conclusions;
pub mod expr;
mod reference;
mod report;
mod runs;
mod statics;

pub use conclusions::{ConclusionCheck, Relation};
pub use reference::{
    case_order, Bind, Measure, Printed, RefConclusion, RefValue, Reference, ReferenceError, Row,
    Tier,
};
pub use runs::{RunKey, RunMetrics};

use crate::simulate::SimOptions;
use std::path::Path;

/// How a check came out.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Within tolerance.
    Pass,
    /// Outside tolerance, no documented reason.
    Fail,
    /// Outside tolerance for a reason the thesis itself documents (the text says which).
    Known(String),
    /// The thesis number the model was calibrated to: not evidence.
    Calibration,
    /// Not judged (the text says why).
    Info(String),
}

impl Status {
    /// Short label for tables.
    pub fn label(&self) -> &'static str {
        match self {
            Status::Pass => "pass",
            Status::Fail => "FAIL",
            Status::Known(_) => "known",
            Status::Calibration => "calibration",
            Status::Info(_) => "info",
        }
    }
}

/// A tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tolerance {
    /// |gearc - published| <= this (half a unit of the last printed digit).
    Printed(f64),
    /// |gearc / published - 1| <= this.
    Relative(f64),
    /// |gearc - published| <= this, in the quantity's unit.
    Absolute(f64),
    /// The strings must be equal.
    Exact,
    /// Not compared.
    None,
}

impl Tolerance {
    /// Whether `gearc` is within this tolerance of `published`.
    pub fn holds(&self, published: f64, gearc: f64) -> bool {
        match *self {
            Tolerance::Printed(h) | Tolerance::Absolute(h) => (gearc - published).abs() <= h,
            Tolerance::Relative(r) => (gearc / published - 1.0).abs() <= r,
            Tolerance::Exact | Tolerance::None => false,
        }
    }

    /// How it reads in a table.
    pub fn describe(&self) -> String {
        match *self {
            Tolerance::Printed(h) => format!("±{}", report::num(h)),
            Tolerance::Absolute(h) => format!("±{}", report::num(h)),
            Tolerance::Relative(r) if r < 1e-6 => "exact".into(),
            Tolerance::Relative(r) => format!("±{:.0} %", 100.0 * r),
            Tolerance::Exact => "equal".into(),
            Tolerance::None => "-".into(),
        }
    }
}

/// A value in a comparison: a number in the reference's unit, or text (sets of bearings).
#[derive(Clone, Debug, PartialEq)]
pub enum Val {
    /// A number.
    Num(f64),
    /// Text.
    Text(String),
}

/// One comparison of a published number with gearc's.
#[derive(Clone, Debug)]
pub struct Check {
    /// The reference entry it belongs to (`result.rms_x`, `cases`).
    pub id: String,
    /// What is compared, readably (`RMS of x_signal`, `base radius, sun`).
    pub quantity: String,
    /// The case, if any.
    pub case: Option<String>,
    /// The parameter values set for it (`crack = 0.5`), if any.
    pub sets: Vec<(String, f64)>,
    /// The unit of both values (the reference's).
    pub unit: String,
    /// The published value (the reference's number).
    pub published: Val,
    /// gearc's value.
    pub gearc: Val,
    /// The tolerance applied.
    pub tolerance: Tolerance,
    /// The outcome.
    pub status: Status,
}

impl Check {
    /// Relative difference gearc / published - 1 (NaN for text or a zero published value).
    pub fn relative_difference(&self) -> f64 {
        match (&self.published, &self.gearc) {
            (Val::Num(t), Val::Num(g)) if *t != 0.0 => g / t - 1.0,
            _ => f64::NAN,
        }
    }
}

/// The unit of column `col` of a unit string (`[s, deg]` -> `deg` for column 1; a plain
/// unit applies to every column).
fn column_unit(unit: &str, col: usize) -> String {
    let u = unit.trim();
    match u.strip_prefix('[').and_then(|x| x.strip_suffix(']')) {
        Some(list) => {
            let parts: Vec<&str> = list.split(',').map(str::trim).collect();
            parts
                .get(col)
                .or(parts.last())
                .copied()
                .unwrap_or("")
                .to_string()
        }
        None => u.to_string(),
    }
}

/// The size of one reference unit in SI (gearc's units): `mm` -> 1e-3.
fn unit_factor(unit: &str) -> Option<f64> {
    Some(match unit {
        "mm" => 1e-3,
        "deg" => std::f64::consts::PI / 180.0,
        "rpm" => std::f64::consts::TAU / 60.0,
        "" | "-" | "fraction" | "m" | "s" | "Hz" | "kg" | "Pa" | "N/m" | "N*s/m" | "N*m"
        | "rad" | "rad/s" | "kg*m^2" => 1.0,
        _ => return None,
    })
}

/// The row numbers as named values `v0`, `v1`, ... of an expression.
pub(crate) struct RowScope<'a>(pub &'a [f64]);

impl expr::Scope for RowScope<'_> {
    fn name(&self, name: &str) -> Result<expr::Value, String> {
        name.strip_prefix('v')
            .and_then(|i| i.parse::<usize>().ok())
            .and_then(|i| self.0.get(i))
            .map(|v| expr::Value::Scalar(*v))
            .ok_or_else(|| format!("`{name}`: only the row's numbers v0, v1, ... are known here"))
    }
    fn call(&self, name: &str, _: &[expr::Expr]) -> Result<expr::Value, String> {
        Err(format!("unknown function `{name}`"))
    }
}

/// Evaluates an expression of a row's numbers.
pub(crate) fn row_expr(text: &str, row: &[f64]) -> Result<f64, String> {
    expr::Expr::parse(text)?.eval(&RowScope(row))?.scalar()
}

/// One check of a binding on one row: gearc's value `gearc` (in SI) against the row's
/// reference number, judged by the binding's tier, known cause and role.
pub(crate) fn judge(
    reference: &Reference,
    v: &RefValue,
    b: &Bind,
    row: &Row,
    gearc: f64,
    key: Option<&RunKey>,
) -> Result<Check, RegressError> {
    let bad = |e: String| {
        RegressError::Reference(ReferenceError::Parse {
            path: "reference".into(),
            message: format!("value `{}`, `{}`: {e}", v.id, b.quantity),
        })
    };
    let nums: Vec<f64> = row.numbers.iter().map(|p| p.value).collect();
    let col = b.column.unwrap_or(nums.len().saturating_sub(1));
    let unit = column_unit(&v.unit, col);
    let factor = unit_factor(&unit).ok_or_else(|| {
        bad(format!(
            "unit `{unit}`: gearc converts mm, deg, rpm and SI units (m, s, Hz, kg, Pa, N/m, N*s/m, N*m, rad, rad/s, kg*m^2, none)"
        ))
    })?;
    let printed = row.numbers.get(col).copied();
    let published = match &b.reference {
        Some(e) => row_expr(e, &nums).map_err(bad)?,
        None => printed.map_or(f64::NAN, |p| p.value),
    };
    let tier = reference
        .tier(&b.tolerance)
        .ok_or_else(|| bad(format!("no tolerance tier `{}`", b.tolerance)))?;
    let extra = match &b.extra {
        Some(e) => row_expr(e, &nums).map_err(bad)?,
        None => 0.0,
    };
    let tolerance = if tier.printed {
        Tolerance::Printed(printed.map_or(f64::NAN, |p| p.half_unit) + extra)
    } else if let Some(r) = tier.relative {
        Tolerance::Relative(r)
    } else if let Some(a) = tier.absolute {
        Tolerance::Absolute(a + extra)
    } else {
        Tolerance::None
    };
    let gearc = gearc / factor;
    let status = match b.role.as_deref() {
        Some("calibration") => Status::Calibration,
        Some("info") => Status::Info(b.reason.clone().unwrap_or_default()),
        Some(other) => return Err(bad(format!("role `{other}`: use calibration or info"))),
        None if !gearc.is_finite() => Status::Fail,
        None if tolerance.holds(published, gearc) => Status::Pass,
        None => known_status(reference, b, published, gearc),
    };
    let (case, sets) = match key {
        Some(k) => (k.case.clone(), k.sets.clone()),
        None => (
            b.case.clone().or_else(|| row.case.clone()),
            b.set
                .iter()
                .zip(&nums)
                .map(|(n, x)| (n.clone(), *x))
                .chain(b.at.iter().map(|(k, x)| (k.clone(), *x)))
                .collect(),
        ),
    };
    Ok(Check {
        id: v.id.clone(),
        quantity: runs::fill(&b.quantity, &nums),
        case,
        sets,
        unit,
        published: Val::Num(published),
        gearc: Val::Num(gearc),
        tolerance,
        status,
    })
}

/// `known` when the binding's documented cause covers the miss, else `fail`.
fn known_status(reference: &Reference, b: &Bind, published: f64, gearc: f64) -> Status {
    let Some(k) = &b.known else {
        return Status::Fail;
    };
    let within = k
        .absolute
        .map(|a| Tolerance::Absolute(a).holds(published, gearc))
        .or(k
            .relative
            .map(|r| Tolerance::Relative(r).holds(published, gearc)))
        .unwrap_or(false);
    let reason = k
        .inconsistency
        .as_ref()
        .and_then(|key| reference.known_inconsistencies.get(key))
        .or(k.reason.as_ref());
    match reason {
        Some(r) if within => Status::Known(r.clone()),
        _ => Status::Fail,
    }
}

/// How one reference entry is accounted for in the report.
#[derive(Clone, Debug)]
pub struct Accounting {
    /// The reference id (`[cases]`, `value` ids, `known_inconsistencies.<key>`).
    pub id: String,
    /// Its kind (`input`, `derived`, `result`, `cases`, `inconsistency`, `conclusion`).
    pub kind: String,
    /// What the suite did with it.
    pub how: String,
    /// Whether it was handled at all (false: the suite does not know this entry, a failure).
    pub handled: bool,
}

/// Settings of a regression run.
#[derive(Clone, Debug)]
pub struct RegressOptions {
    /// The fast subset: static checks, plus the reference's `[quick]` runs, whose
    /// numbers are reported but not compared (short records have none of the indicators).
    pub quick: bool,
    /// Simulated time of the quick runs when the reference's `[quick]` gives none, s.
    pub quick_t_end: f64,
    /// Runs in parallel (0: one per core).
    pub jobs: usize,
    /// The settings the command line states: they win over the model's `simulation`
    /// block, which wins over `sim` (the one resolution of every command,
    /// [`crate::pipeline::settings`]); quick runs take the reference's `[quick]` t_end,
    /// else [`RegressOptions::quick_t_end`], unless the command line gives one.
    pub settings: crate::pipeline::RunSettings,
    /// The base solver settings (gearc's defaults).
    pub sim: SimOptions,
}

impl Default for RegressOptions {
    fn default() -> Self {
        Self {
            quick: false,
            quick_t_end: 0.15,
            jobs: 0,
            settings: Default::default(),
            sim: SimOptions::default(),
        }
    }
}

/// The outcome of a regression run.
#[derive(Clone, Debug)]
pub struct Regression {
    /// The model file compared.
    pub model: String,
    /// Whether this was the quick subset.
    pub quick: bool,
    /// Solver settings of the runs.
    pub sim: SimOptions,
    /// gearc's frequency of the report's mesh (`[report] mesh`), Hz.
    pub mesh_frequency: f64,
    /// Every comparison, in reference order.
    pub checks: Vec<Check>,
    /// Every conclusion, in reference order.
    pub conclusions: Vec<ConclusionCheck>,
    /// How each reference entry was used.
    pub accounting: Vec<Accounting>,
    /// The runs made, with their indicators.
    pub runs: Vec<RunMetrics>,
    /// The reference file's tolerance tiers, report settings, notes and inconsistencies.
    pub reference: Reference,
}

/// Why a regression could not be run at all (a failed check is not an error).
#[derive(Debug, thiserror::Error)]
pub enum RegressError {
    /// The reference file.
    #[error(transparent)]
    Reference(#[from] ReferenceError),
    /// The model cannot be prepared (the diagnostics, rendered).
    #[error("{0}")]
    Model(String),
    /// Writing the report or its plots.
    #[error("{0}")]
    Report(String),
    /// A run setting outside the range gearc accepts.
    #[error("{0}")]
    Settings(String),
}

impl Regression {
    /// Number of checks and conclusions with each status label, and unhandled entries
    /// (counted as failures).
    pub fn counts(&self) -> Counts {
        let mut c = Counts::default();
        let statuses = self
            .checks
            .iter()
            .map(|k| &k.status)
            .chain(self.conclusions.iter().map(|k| &k.status));
        for s in statuses {
            match s {
                Status::Pass => c.pass += 1,
                Status::Fail => c.fail += 1,
                Status::Known(_) => c.known += 1,
                Status::Calibration => c.calibration += 1,
                Status::Info(_) => c.info += 1,
            }
        }
        c.fail += self
            .accounting
            .iter()
            .filter(|a| !a.handled && a.kind != "conclusion")
            .count();
        c
    }

    /// Whether everything that is judged passed (no `fail`, no unhandled entry, no failed
    /// run).
    pub fn passed(&self) -> bool {
        self.counts().fail == 0 && self.runs.iter().all(|r| r.error.is_none())
    }

    /// The plain-text table printed by `gearc regress`.
    pub fn text(&self) -> String {
        report::text(self)
    }

    /// Writes the markdown report to `path` and its plots next to it, in a folder named
    /// after the report (`docs/thesis-reproduction.md` -> `docs/thesis-reproduction/`).
    /// `command` is the command line that produced it, quoted in the report.
    pub fn write_markdown(&self, path: &Path, command: &str) -> Result<(), RegressError> {
        report::write_markdown(self, path, command)
    }
}

/// Counts of statuses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Passed.
    pub pass: usize,
    /// Failed (including reference entries the suite does not handle).
    pub fail: usize,
    /// Missed for a documented reason.
    pub known: usize,
    /// Used for calibration.
    pub calibration: usize,
    /// Information only.
    pub info: usize,
}

/// Runs the regression of `model` against `reference`. `progress` receives one line per
/// finished run.
pub fn run(
    model: &Path,
    reference: &Reference,
    opts: &RegressOptions,
    progress: impl Fn(&str) + Sync,
) -> Result<Regression, RegressError> {
    let statics = statics::check(model, reference)?;
    let plan = runs::plan(reference, opts);
    let sim = runs::sim_options(&statics.simulation, reference, opts)
        .map_err(|e| RegressError::Settings(e.to_string()))?;
    let runs = runs::execute(model, &plan, &sim, opts.jobs, &progress)?;
    let mut checks = statics.checks;
    if !opts.quick {
        checks.extend(runs::response_checks(model, reference, &runs)?);
    }
    let conclusions = conclusions::check(reference, &runs, opts.quick);
    let accounting = account(reference, &checks, &conclusions, opts.quick);
    Ok(Regression {
        model: model.display().to_string(),
        quick: opts.quick,
        sim,
        mesh_frequency: statics.mesh_frequency,
        checks,
        conclusions,
        accounting,
        runs,
        reference: reference.clone(),
    })
}

/// One line per reference entry: what the suite did with it. An entry no check handles
/// is marked unhandled (a failure), so additions to the reference cannot pass unnoticed.
fn account(
    reference: &Reference,
    checks: &[Check],
    conclusions: &[ConclusionCheck],
    quick: bool,
) -> Vec<Accounting> {
    let summary = |id: &str| {
        let mine: Vec<&Check> = checks.iter().filter(|c| c.id == id).collect();
        if mine.is_empty() {
            return None;
        }
        let mut labels: Vec<(&str, usize)> = Vec::new();
        for c in &mine {
            let l = c.status.label();
            match labels.iter_mut().find(|x| x.0 == l) {
                Some(x) => x.1 += 1,
                None => labels.push((l, 1)),
            }
        }
        let parts: Vec<String> = labels.iter().map(|(l, n)| format!("{n} {l}")).collect();
        Some(format!("{} comparisons: {}", mine.len(), parts.join(", ")))
    };
    let mut out = Vec::new();
    if !reference.cases.is_empty() {
        out.push(Accounting {
            id: "cases".into(),
            kind: "cases".into(),
            how: summary("cases").unwrap_or_default(),
            handled: summary("cases").is_some(),
        });
    }
    for v in &reference.values {
        let (how, handled) = match summary(&v.id) {
            Some(s) => (s, true),
            None if quick && v.binds.iter().any(runs::is_run_bind) => (
                "not compared with --quick (needs the full 3 s runs)".to_string(),
                true,
            ),
            None => (
                "no check in the suite handles this entry".to_string(),
                false,
            ),
        };
        out.push(Accounting {
            id: v.id.clone(),
            kind: v.kind.clone(),
            how,
            handled,
        });
    }
    for c in conclusions {
        let (how, handled) = if quick {
            (
                "not evaluated with --quick (needs the full 3 s runs)".into(),
                true,
            )
        } else if c.relations.is_empty() {
            ("no encoding of this conclusion in the suite".into(), false)
        } else {
            (
                format!("{} relations on gearc's runs", c.relations.len()),
                true,
            )
        };
        out.push(Accounting {
            id: c.id.clone(),
            kind: "conclusion".into(),
            how,
            handled,
        });
    }
    out.extend(reference.known_inconsistencies.keys().map(|k| {
        Accounting {
            id: format!("known_inconsistencies.{k}"),
            kind: "inconsistency".into(),
            how: reference
                .inconsistency_use
                .get(k)
                .cloned()
                .unwrap_or_else(|| "noted, not used by any binding".into()),
            handled: true,
        }
    }));
    out
}
