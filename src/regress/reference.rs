//! The reference file: the numbers of a paper or thesis, each with its kind, unit and
//! source, and the *bindings* that say what in the model each number is compared with
//! (an output or expression and an indicator, or a static quantity of the model; the case
//! and parameter values; the tolerance tier and its reason). Conclusions carry their
//! relations between runs. Nothing about a particular model is written in Rust: the file
//! names every body, mesh, output and case (`docs/regress.md` describes the format).
//!
//! Besides the values, each number keeps the precision it is printed with (the number of
//! digits written in the file), so derived quantities can be checked "to the printed
//! digits": within half a unit of the last printed digit.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The whole reference file.
#[derive(Clone, Debug, Default)]
pub struct Reference {
    /// Case name -> the labels (of `[bind.cases]`) whose bearings have a clearance.
    pub cases: BTreeMap<String, Vec<String>>,
    /// Case label (`sun`) -> the bearings it stands for (name patterns, `*` any run).
    pub case_bearings: BTreeMap<String, Vec<String>>,
    /// Key -> explanation of one of the source's own inconsistencies.
    pub known_inconsistencies: BTreeMap<String, String>,
    /// Key of an inconsistency -> how the bindings use it (for the report).
    pub inconsistency_use: BTreeMap<String, String>,
    /// The tolerance tiers, in file order.
    pub tolerances: Vec<Tier>,
    /// Named measures used by conclusions, trends and the runs table, in file order.
    pub metrics: Vec<NamedMeasure>,
    /// Every stated number, in file order.
    pub values: Vec<RefValue>,
    /// The conclusions (relations between runs), in file order.
    pub conclusions: Vec<RefConclusion>,
    /// The runs of `--quick`.
    pub quick: Quick,
    /// What the report plots and says.
    pub report: ReportSettings,
}

/// A tolerance tier: what it applies to, the bound, and why.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tier {
    /// Its name, used by bindings (`amplitude`).
    pub name: String,
    /// What it applies to, readably.
    pub what: String,
    /// |gearc / reference - 1| bound.
    pub relative: Option<f64>,
    /// |gearc - reference| bound in the reference's unit.
    pub absolute: Option<f64>,
    /// Half a unit of the last printed digit.
    #[serde(default)]
    pub printed: bool,
    /// `inequalities`: for conclusions (no bound of its own).
    #[serde(default)]
    pub relations: bool,
    /// Why this bound.
    pub reason: String,
}

/// What to measure on a run: a signal (an output or an expression of outputs and
/// parameters) and an indicator of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Measure {
    /// The signal, an expression (`x_signal`, `hypot(sun_x, sun_y)`, `sum(planet_x[*])`).
    pub signal: String,
    /// `rms`, `kurtosis`, `peak` (largest value), `mean`, `line` (spectrum line),
    /// `dominant_frequency` (frequency of the largest line of the signal less its mean).
    pub indicator: String,
    /// For `line`: the mesh whose frequency is the fundamental.
    pub mesh: Option<String>,
    /// For `line`: the harmonic (1 = the mesh frequency).
    pub harmonic: Option<usize>,
    /// For `line`: `flattop` (default) or `rectangular`.
    pub window: Option<String>,
}

impl Measure {
    /// A short label: `rms(x_signal)`, `line(x_signal; sun_planet[1] x27)`.
    pub fn label(&self) -> String {
        match self.indicator.as_str() {
            "line" => format!(
                "line{}({}; {} x{})",
                match self.window.as_deref() {
                    Some("rectangular") => "_rect",
                    _ => "",
                },
                self.signal,
                self.mesh.as_deref().unwrap_or("?"),
                self.harmonic.unwrap_or(1)
            ),
            i => format!("{i}({})", self.signal),
        }
    }
}

/// A measure with a name (`[[metric]]`).
#[derive(Clone, Debug)]
pub struct NamedMeasure {
    /// Its name (`peak`, `fm`).
    pub name: String,
    /// What it measures.
    pub measure: Measure,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMetric {
    name: String,
    signal: String,
    indicator: String,
    mesh: Option<String>,
    harmonic: Option<usize>,
    window: Option<String>,
}

/// Run-setting overrides of one binding (the model's `simulation` block otherwise).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunOverrides {
    /// `equilibrium` or `zero`.
    pub init: Option<String>,
    /// Simulated time, s.
    pub t_end: Option<f64>,
    /// Output rate, Hz.
    pub rate: Option<f64>,
    /// Settings given as text, passed to the model like `--set NAME=TEXT` (expressions with
    /// units, tables): `{ "pair.damping" = "0 N*s/m" }`.
    #[serde(default)]
    pub set: BTreeMap<String, String>,
}

/// A miss the source itself explains: within `absolute` / `relative` it is `known`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KnownSpec {
    /// Widest absolute miss explained, in the reference's unit.
    pub absolute: Option<f64>,
    /// Widest relative miss explained.
    pub relative: Option<f64>,
    /// The `known_inconsistencies` key that explains it.
    pub inconsistency: Option<String>,
    /// The explanation, when it is not an inconsistency entry.
    pub reason: Option<String>,
}

/// One binding of a `[[value]]`: which of its numbers, compared with what.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bind {
    /// What is compared, readably; `{}` becomes the element of `each_*`, `{v0}` a row number.
    pub quantity: String,
    /// Which number of a row is the reference value (default: the last).
    pub column: Option<usize>,
    /// The reference value as an expression of the row's numbers `v0`, `v1`, ...
    pub reference: Option<String>,
    /// Parameters set from the row's leading numbers, in order (`["crack"]`).
    #[serde(default)]
    pub set: Vec<String>,
    /// Parameters set to fixed values.
    #[serde(default)]
    pub at: BTreeMap<String, f64>,
    /// The case (default: the entry's `by_case` key, else the model's default case).
    pub case: Option<String>,
    /// A static quantity: an expression of the model (parameters and element functions).
    pub model: Option<String>,
    /// Repeat for every body / mesh / bearing matching this pattern (`{}` in `model`).
    pub each_body: Option<String>,
    /// See `each_body`.
    pub each_mesh: Option<String>,
    /// See `each_body`.
    pub each_bearing: Option<String>,
    /// A run quantity: the signal and the indicator (see [`Measure`]).
    pub signal: Option<String>,
    /// See [`Measure::indicator`]; also `drop_start` / `drop_end` (static: the window
    /// where `mesh`'s table lies below its table at `baseline`) and `impulse_times`.
    pub indicator: Option<String>,
    /// See [`Measure::mesh`]; a pattern for `impulse_times` (the crack windows' meshes).
    pub mesh: Option<String>,
    /// See [`Measure::harmonic`].
    pub harmonic: Option<usize>,
    /// See [`Measure::window`].
    pub window: Option<String>,
    /// Parameters of the reference state for `drop_*` and `impulse_times`.
    #[serde(default)]
    pub baseline: BTreeMap<String, f64>,
    /// Run-setting overrides.
    #[serde(default)]
    pub run: RunOverrides,
    /// The tolerance tier's name.
    pub tolerance: String,
    /// Added to the tier's absolute bound: an expression of the row's numbers.
    pub extra: Option<String>,
    /// A documented cause for a miss.
    pub known: Option<KnownSpec>,
    /// `calibration` (the number the model was calibrated to) or `info` (not judged).
    pub role: Option<String>,
    /// Why, for `role = "info"`.
    pub reason: Option<String>,
}

/// One `[[value]]` entry.
#[derive(Clone, Debug)]
pub struct RefValue {
    /// Identifier, e.g. `result.rms_x`.
    pub id: String,
    /// `input`, `derived` or `result`.
    pub kind: String,
    /// Unit of the numbers, as written (`mm`, `[s, deg]`).
    pub unit: String,
    /// Where in the source it is stated.
    pub source: String,
    /// The entry's note, if any.
    pub note: Option<String>,
    /// What explains a failure of this entry (shown in the report when one fails).
    pub why: Option<String>,
    /// The `value` field, if present.
    pub value: Option<toml::Value>,
    /// The numbers of `value` flattened in reading order, with their printed precision.
    pub printed: Vec<Printed>,
    /// The `by_case` table: case name -> rows of numbers with their printed precision.
    pub by_case: Vec<(String, Vec<Vec<Printed>>)>,
    /// The bindings.
    pub binds: Vec<Bind>,
}

/// One row of numbers of an entry, with the case it belongs to.
#[derive(Clone, Debug)]
pub struct Row {
    /// The `by_case` key, if any.
    pub case: Option<String>,
    /// The numbers.
    pub numbers: Vec<Printed>,
}

/// One number as printed in the reference file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Printed {
    /// Its value.
    pub value: f64,
    /// Half a unit of its last printed digit (0.0005 for `11.970`, 0.05e9 for `1.1e9`).
    pub half_unit: f64,
}

/// Which run: a case and parameter values (`{ case = "1", crack = 0.5 }`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSelector {
    /// The case (None: the model's default).
    pub case: Option<String>,
    /// Parameter values; a list expands into one relation per value.
    pub sets: Vec<(String, Vec<f64>)>,
}

/// One relation of a conclusion, as written.
#[derive(Clone, Debug)]
pub struct RelationSpec {
    /// `ratio` (metric(a) / metric(b)), `close` (|ratio - 1|), `min_step` (smallest
    /// ratio of consecutive `levels`), `sharp` ((m(l2) - m(l1)) / (m(l1) - m(l0))).
    pub kind: String,
    /// The metrics (one relation each).
    pub metrics: Vec<String>,
    /// First run (ratio, close).
    pub a: RunSelector,
    /// Second run (ratio, close).
    pub b: RunSelector,
    /// Cases (min_step, sharp); `*` for every case of `[cases]`.
    pub cases: Vec<String>,
    /// The parameter stepped (min_step, sharp).
    pub over: Option<String>,
    /// Its levels.
    pub levels: Vec<f64>,
    /// `<` or `>`.
    pub op: String,
    /// The bound.
    pub limit: f64,
}

/// One `[[conclusion]]` entry.
#[derive(Clone, Debug)]
pub struct RefConclusion {
    /// Identifier, e.g. `sun_clearance_reduces`.
    pub id: String,
    /// The conclusion as the source states it.
    pub text: String,
    /// Where.
    pub source: String,
    /// How the words are read as numbers.
    pub reading: Option<String>,
    /// What explains a failure (shown in the report when it fails).
    pub why: Option<String>,
    /// Its relations.
    pub relations: Vec<RelationSpec>,
}

/// The runs of `--quick`.
#[derive(Clone, Debug, Default)]
pub struct Quick {
    /// Simulated time, s.
    pub t_end: Option<f64>,
    /// The runs.
    pub runs: Vec<RunSelector>,
}

/// What the report plots and says about conventions.
#[derive(Clone, Debug, Default)]
pub struct ReportSettings {
    /// The report's title.
    pub title: Option<String>,
    /// What the published values are called in the report's tables ("reference" unless
    /// the file says, e.g. "thesis" or "paper").
    pub source_label: String,
    /// The signal plotted (time series, spectra).
    pub signal: Option<String>,
    /// The mesh whose frequency is the report's f_m.
    pub mesh: Option<String>,
    /// Harmonics marked on the spectra.
    pub markers: Vec<usize>,
    /// Runs of the time-series figure.
    pub time_series: Vec<RunSelector>,
    /// Runs whose spectrum is plotted.
    pub spectra: Vec<RunSelector>,
    /// The parameter of the trend plots.
    pub trend_parameter: Option<String>,
    /// The metrics plotted against it.
    pub trends: Vec<String>,
    /// How spectrum lines are read (stated in the report).
    pub line_convention: Option<String>,
    /// Which parameters the source leaves open, and how the model sets them.
    pub open_parameters: Option<String>,
    /// Further sections of the report, (title, markdown text), in file order.
    pub sections: Vec<(String, String)>,
}

/// Why the reference file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// The file cannot be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid TOML or not of the expected shape.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawReference {
    #[serde(default)]
    cases: BTreeMap<String, Vec<String>>,
    #[serde(default)]
    bind: RawBindings,
    #[serde(default)]
    known_inconsistencies: BTreeMap<String, String>,
    #[serde(default)]
    inconsistency_use: BTreeMap<String, String>,
    #[serde(default)]
    tolerance: Vec<Tier>,
    #[serde(default)]
    metric: Vec<RawMetric>,
    #[serde(default)]
    value: Vec<RawValue>,
    #[serde(default)]
    conclusion: Vec<RawConclusion>,
    #[serde(default)]
    quick: RawQuick,
    #[serde(default)]
    report: RawReport,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBindings {
    #[serde(default)]
    cases: BTreeMap<String, Vec<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawValue {
    id: String,
    kind: String,
    #[serde(default)]
    unit: String,
    #[serde(default)]
    source: String,
    note: Option<String>,
    why: Option<String>,
    value: Option<toml::Spanned<toml::Value>>,
    #[serde(default)]
    by_case: BTreeMap<String, toml::Spanned<toml::Value>>,
    #[serde(default)]
    bind: Vec<Bind>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConclusion {
    id: String,
    text: String,
    source: String,
    reading: Option<String>,
    why: Option<String>,
    #[serde(default)]
    relation: Vec<RawRelation>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRelation {
    kind: String,
    metric: Option<String>,
    #[serde(default)]
    metrics: Vec<String>,
    #[serde(default)]
    a: BTreeMap<String, toml::Value>,
    #[serde(default)]
    b: BTreeMap<String, toml::Value>,
    #[serde(default)]
    at: BTreeMap<String, toml::Value>,
    case: Option<String>,
    over: Option<String>,
    #[serde(default)]
    levels: Vec<f64>,
    op: String,
    limit: f64,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawQuick {
    t_end: Option<f64>,
    #[serde(default)]
    runs: Vec<BTreeMap<String, toml::Value>>,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawReport {
    title: Option<String>,
    signal: Option<String>,
    mesh: Option<String>,
    #[serde(default)]
    markers: Vec<usize>,
    #[serde(default)]
    time_series: Vec<BTreeMap<String, toml::Value>>,
    #[serde(default)]
    spectra: Vec<BTreeMap<String, toml::Value>>,
    trend_parameter: Option<String>,
    #[serde(default)]
    trends: Vec<String>,
    line_convention: Option<String>,
    open_parameters: Option<String>,
    source_label: Option<String>,
    #[serde(default)]
    section: Vec<RawSection>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSection {
    title: String,
    text: String,
}

/// A run selector from an inline table: `case` is the case, every other key a parameter
/// (a number, or a list of numbers).
fn selector(t: &BTreeMap<String, toml::Value>) -> Result<RunSelector, String> {
    let mut sel = RunSelector::default();
    for (k, v) in t {
        if k == "case" {
            let c = match v {
                toml::Value::String(s) => s.clone(),
                toml::Value::Integer(i) => i.to_string(),
                other => return Err(format!("`case = {other}`: give the case name as text")),
            };
            sel.case = Some(c);
        } else {
            let vals = flatten(v);
            if vals.is_empty() {
                return Err(format!("`{k} = {v}`: a parameter needs a number"));
            }
            sel.sets.push((k.clone(), vals));
        }
    }
    Ok(sel)
}

fn selectors(list: &[BTreeMap<String, toml::Value>]) -> Result<Vec<RunSelector>, String> {
    list.iter().map(selector).collect()
}

impl Reference {
    /// Reads and parses a reference file.
    pub fn load(path: &Path) -> Result<Reference, ReferenceError> {
        let text = std::fs::read_to_string(path).map_err(|source| ReferenceError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Reference::parse(&text).map_err(|message| ReferenceError::Parse {
            path: path.display().to_string(),
            message,
        })
    }

    /// Parses the text of a reference file.
    pub fn parse(text: &str) -> Result<Reference, String> {
        let raw: RawReference = toml::from_str(text).map_err(|e| e.to_string())?;
        let values = raw
            .value
            .into_iter()
            .map(|v| value(v, text))
            .collect::<Result<Vec<_>, String>>()?;
        let conclusions = raw
            .conclusion
            .into_iter()
            .map(conclusion)
            .collect::<Result<Vec<_>, String>>()?;
        let r = raw.report;
        let reference = Reference {
            cases: raw.cases,
            case_bearings: raw.bind.cases,
            known_inconsistencies: raw.known_inconsistencies,
            inconsistency_use: raw.inconsistency_use,
            tolerances: raw.tolerance,
            metrics: raw
                .metric
                .into_iter()
                .map(|m| NamedMeasure {
                    name: m.name,
                    measure: Measure {
                        signal: m.signal,
                        indicator: m.indicator,
                        mesh: m.mesh,
                        harmonic: m.harmonic,
                        window: m.window,
                    },
                })
                .collect(),
            values,
            conclusions,
            quick: Quick {
                t_end: raw.quick.t_end,
                runs: selectors(&raw.quick.runs)?,
            },
            report: ReportSettings {
                title: r.title,
                source_label: r.source_label.unwrap_or_else(|| "reference".into()),
                signal: r.signal,
                mesh: r.mesh,
                markers: r.markers,
                time_series: selectors(&r.time_series)?,
                spectra: selectors(&r.spectra)?,
                trend_parameter: r.trend_parameter,
                trends: r.trends,
                line_convention: r.line_convention,
                open_parameters: r.open_parameters,
                sections: r.section.into_iter().map(|x| (x.title, x.text)).collect(),
            },
        };
        reference.validate()?;
        Ok(reference)
    }

    /// Cross-references: every binding names a known tolerance tier, every relation a
    /// known metric, every case label of `[cases]` a `[bind.cases]` entry.
    fn validate(&self) -> Result<(), String> {
        for v in &self.values {
            for b in &v.binds {
                if self.tier(&b.tolerance).is_none() {
                    return Err(format!(
                        "value `{}`: tolerance `{}` is not a [[tolerance]] name",
                        v.id, b.tolerance
                    ));
                }
                if b.model.is_none() && b.signal.is_none() && b.indicator.is_none() {
                    return Err(format!(
                        "value `{}`, `{}`: a binding needs `model` (a static quantity) or \
                         `signal` and `indicator` (a run quantity)",
                        v.id, b.quantity
                    ));
                }
            }
        }
        for c in &self.conclusions {
            for r in &c.relations {
                if !["ratio", "close", "min_step", "sharp"].contains(&r.kind.as_str()) {
                    return Err(format!(
                        "conclusion `{}`: relation kind `{}`: use ratio, close, min_step or sharp",
                        c.id, r.kind
                    ));
                }
                if r.op != "<" && r.op != ">" {
                    return Err(format!("conclusion `{}`: op `{}`: use < or >", c.id, r.op));
                }
                for m in &r.metrics {
                    if self.metric(m).is_none() {
                        return Err(format!(
                            "conclusion `{}`: metric `{m}` is not a [[metric]] name",
                            c.id
                        ));
                    }
                }
            }
        }
        for (case, labels) in &self.cases {
            for l in labels {
                if !self.case_bearings.contains_key(l) {
                    return Err(format!(
                        "case {case}: `{l}` has no entry in [bind.cases] (which bearings it means)"
                    ));
                }
            }
        }
        Ok(())
    }

    /// The entry with this id.
    pub fn value(&self, id: &str) -> Option<&RefValue> {
        self.values.iter().find(|v| v.id == id)
    }

    /// The tolerance tier with this name.
    pub fn tier(&self, name: &str) -> Option<&Tier> {
        self.tolerances.iter().find(|t| t.name == name)
    }

    /// The metric with this name.
    pub fn metric(&self, name: &str) -> Option<&Measure> {
        self.metrics
            .iter()
            .find(|m| m.name == name)
            .map(|m| &m.measure)
    }

    /// The case names in numeric order where they are numbers (`1` .. `8`).
    pub fn case_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.cases.keys().cloned().collect();
        names.sort_by(|a, b| case_order(a, b));
        names
    }
}

fn value(v: RawValue, text: &str) -> Result<RefValue, String> {
    let (value, printed) = match v.value {
        Some(s) => {
            let span = s.span();
            (Some(s.into_inner()), printed_numbers(&text[span]))
        }
        None => (None, Vec::new()),
    };
    let mut by_case: Vec<(String, Vec<Vec<Printed>>)> = v
        .by_case
        .into_iter()
        .map(|(case, s)| {
            let span = s.span();
            let rows = printed_rows(&s.into_inner(), &printed_numbers(&text[span]));
            (case, rows)
        })
        .collect();
    by_case.sort_by(|a, b| case_order(&a.0, &b.0));
    Ok(RefValue {
        id: v.id,
        kind: v.kind,
        unit: v.unit,
        source: v.source,
        note: v.note,
        why: v.why,
        value,
        printed,
        by_case,
        binds: v.bind,
    })
}

fn conclusion(c: RawConclusion) -> Result<RefConclusion, String> {
    let relations = c
        .relation
        .into_iter()
        .map(|r| {
            let mut metrics = r.metrics;
            metrics.extend(r.metric);
            let mut a = selector(&r.a)?;
            let mut b = selector(&r.b)?;
            let at = selector(&r.at)?;
            a.sets.extend(at.sets.iter().cloned());
            b.sets.extend(at.sets);
            Ok(RelationSpec {
                kind: r.kind,
                metrics,
                a,
                b,
                cases: r.case.into_iter().collect(),
                over: r.over,
                levels: r.levels,
                op: r.op,
                limit: r.limit,
            })
        })
        .collect::<Result<Vec<_>, String>>()
        .map_err(|e| format!("conclusion `{}`: {e}", c.id))?;
    Ok(RefConclusion {
        id: c.id,
        text: c.text,
        source: c.source,
        reading: c.reading,
        why: c.why,
        relations,
    })
}

/// Orders case names numerically where both parse as numbers, else as text.
pub fn case_order(a: &str, b: &str) -> std::cmp::Ordering {
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x.total_cmp(&y),
        _ => a.cmp(b),
    }
}

impl RefValue {
    /// The rows of `value` when it is a list of lists (`[[a, b], [c, d]]`), or one row
    /// when it is a flat list, or a single row of one number.
    pub fn rows(&self) -> Vec<Vec<f64>> {
        self.value.as_ref().map(as_rows).unwrap_or_default()
    }

    /// Every row of numbers of the entry: those of `value` (no case), then those of
    /// `by_case` (cases in numeric order).
    pub fn data_rows(&self) -> Vec<Row> {
        let mut out: Vec<Row> = match &self.value {
            Some(v) => printed_rows(v, &self.printed)
                .into_iter()
                .map(|numbers| Row {
                    case: None,
                    numbers,
                })
                .collect(),
            None => Vec::new(),
        };
        for (case, rows) in &self.by_case {
            out.extend(rows.iter().map(|numbers| Row {
                case: Some(case.clone()),
                numbers: numbers.clone(),
            }));
        }
        out
    }
}

/// The printed numbers of a value shaped like [`as_rows`]; numbers whose text was not
/// found keep half_unit NaN.
fn printed_rows(v: &toml::Value, printed: &[Printed]) -> Vec<Vec<Printed>> {
    let mut it = printed.iter().copied();
    as_rows(v)
        .into_iter()
        .map(|r| {
            r.into_iter()
                .map(|value| match it.next() {
                    Some(p) if p.value == value => p,
                    _ => Printed {
                        value,
                        half_unit: f64::NAN,
                    },
                })
                .collect()
        })
        .collect()
}

/// A number of a TOML value (integers widen to f64).
fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Every number of a TOML value, depth first.
fn flatten(v: &toml::Value) -> Vec<f64> {
    match v {
        toml::Value::Array(a) => a.iter().flat_map(flatten).collect(),
        other => number(other).into_iter().collect(),
    }
}

/// A value as rows of numbers (see [`RefValue::rows`]).
fn as_rows(v: &toml::Value) -> Vec<Vec<f64>> {
    match v {
        toml::Value::Array(a) if a.iter().all(|x| x.is_array()) => a.iter().map(flatten).collect(),
        other => vec![flatten(other)],
    }
}

/// The numbers written in a piece of TOML value text, with half a unit of each one's last
/// printed digit: `11.970` -> 0.0005, `3.7` -> 0.05, `1.1e9` -> 0.05e9, `72` -> 0.5.
fn printed_numbers(text: &str) -> Vec<Printed> {
    text.split(|c: char| c == '[' || c == ']' || c == ',' || c.is_whitespace())
        .filter(|tok| !tok.is_empty())
        .filter_map(|tok| {
            let value: f64 = tok.replace('_', "").parse().ok()?;
            let lower = tok.to_ascii_lowercase();
            let (mantissa, exponent) = match lower.split_once('e') {
                Some((m, e)) => (m.to_string(), e.parse::<i32>().ok()?),
                None => (lower.clone(), 0),
            };
            let decimals = mantissa
                .split_once('.')
                .map(|(_, frac)| frac.len() as i32)
                .unwrap_or(0);
            Some(Printed {
                value,
                half_unit: 0.5 * 10f64.powi(exponent - decimals),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printed_precision_follows_the_digits() {
        let p = printed_numbers("[[0.07, 3.7], [11.970, 1.1e9], 72, 6.0e-7]");
        let halves: Vec<f64> = p.iter().map(|p| p.half_unit).collect();
        let want = [0.005, 0.05, 0.0005, 0.05e9, 0.5, 0.05e-7];
        for (h, w) in halves.iter().zip(want) {
            assert!((h / w - 1.0).abs() < 1e-12, "{halves:?}");
        }
        assert_eq!(p[2].value, 11.97);
    }

    const SMALL: &str = r#"
[cases]
1 = []
10 = ["sun"]
2 = ["sun"]

[bind.cases]
sun = ["sun_bearing"]

[[tolerance]]
name = "amp"
what = "amplitudes"
relative = 0.25
reason = "r"

[[metric]]
name = "rms"
signal = "x"
indicator = "rms"

[[value]]
id = "derived.x"
kind = "derived"
value = [[0.07, 3.7], [0.47, 25.0]]
unit = "[s, deg]"

[[value]]
id = "result.y"
kind = "result"
unit = "m"
by_case = { 2 = [[0.0, 1.0e-6], [0.5, 2.0e-6]], 1 = [[0.5, 3.0e-6]] }
[[value.bind]]
quantity = "RMS of x"
signal = "x"
indicator = "rms"
set = ["crack"]
tolerance = "amp"

[[conclusion]]
id = "c"
text = "t"
source = "s"
[[conclusion.relation]]
kind = "ratio"
metric = "rms"
a = { case = "2" }
b = { case = "1" }
at = { crack = [0.0, 0.5] }
op = "<"
limit = 1.0
"#;

    #[test]
    fn parses_values_rows_bindings_and_relations() {
        let r = Reference::parse(SMALL).unwrap();
        assert_eq!(r.case_names(), ["1", "2", "10"]);
        let x = r.value("derived.x").unwrap();
        assert_eq!(x.rows(), vec![vec![0.07, 3.7], vec![0.47, 25.0]]);
        assert_eq!(x.data_rows()[1].numbers[1].half_unit, 0.05);
        let y = r.value("result.y").unwrap().data_rows();
        assert_eq!(y[0].case.as_deref(), Some("1"));
        assert_eq!(y[0].numbers[1].value, 3.0e-6);
        assert!((y[0].numbers[1].half_unit - 0.05e-6).abs() < 1e-20);
        assert_eq!(y.len(), 3);
        let rel = &r.conclusions[0].relations[0];
        assert_eq!(rel.a.case.as_deref(), Some("2"));
        assert_eq!(rel.a.sets, vec![("crack".to_string(), vec![0.0, 0.5])]);
        assert_eq!(r.metric("rms").unwrap().label(), "rms(x)");
    }

    #[test]
    fn unknown_names_are_reported() {
        let bad = SMALL.replace("tolerance = \"amp\"", "tolerance = \"ampl\"");
        assert!(Reference::parse(&bad).unwrap_err().contains("`ampl`"));
        let bad = SMALL.replace("metric = \"rms\"", "metric = \"rmx\"");
        assert!(Reference::parse(&bad).unwrap_err().contains("`rmx`"));
        let bad = SMALL.replace("sun = [\"sun_bearing\"]", "");
        assert!(Reference::parse(&bad).unwrap_err().contains("[bind.cases]"));
        let bad = SMALL.replace("quantity = \"RMS of x\"", "quantity = \"q\"\nfoo = 1");
        assert!(Reference::parse(&bad).unwrap_err().contains("foo"));
    }
}
