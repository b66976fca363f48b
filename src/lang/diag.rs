//! Diagnostics: located messages with stable codes, rendered with ariadne (no colour).

use crate::model::Span;
use ariadne::{Config, IndexType, Label, Report, ReportKind};

/// Stable diagnostic codes. Tests assert them; never renumber.
pub mod codes {
    /// A syntax error: something else was expected here.
    pub const SYNTAX: &str = "E0001";
    /// The file is not valid UTF-8.
    pub const NOT_UTF8: &str = "E0002";
    /// The file is larger than [`super::super::MAX_FILE_BYTES`].
    pub const TOO_LARGE: &str = "E0003";
    /// Expressions or blocks nest deeper than the parser allows.
    pub const TOO_DEEP: &str = "E0004";
    /// A string or block comment is not closed.
    pub const UNTERMINATED: &str = "E0005";
    /// A file (model, import or CSV table) cannot be read.
    pub const CANNOT_READ: &str = "E0006";
    /// A name that is not declared.
    pub const UNKNOWN_NAME: &str = "E0101";
    /// A name declared twice in one scope.
    pub const DUPLICATE: &str = "E0102";
    /// A name used before its declaration.
    pub const USED_BEFORE: &str = "E0103";
    /// An array index outside the declared indices.
    pub const INDEX_RANGE: &str = "E0104";
    /// An array used without an index, or a scalar with one.
    pub const INDEXING: &str = "E0105";
    /// An attribute or argument the construct does not have.
    pub const UNKNOWN_ATTRIBUTE: &str = "E0106";
    /// A required attribute or parameter value is missing.
    pub const MISSING: &str = "E0107";
    /// A value of the wrong kind (a body where a number is expected, ...).
    pub const WRONG_KIND: &str = "E0108";
    /// A construct in a place where it is not allowed.
    pub const MISPLACED: &str = "E0109";
    /// An import that cannot be found.
    pub const UNKNOWN_IMPORT: &str = "E0110";
    /// A `--case` the model does not declare.
    pub const UNKNOWN_CASE: &str = "E0111";
    /// A `--set` or case entry naming no parameter or attribute.
    pub const UNKNOWN_OVERRIDE: &str = "E0112";
    /// A malformed `--set` pair.
    pub const BAD_SET: &str = "E0113";
    /// Models instantiating each other without end.
    pub const RECURSION: &str = "E0114";
    /// Two operands of different units added, subtracted or compared.
    pub const UNIT_MISMATCH: &str = "E0201";
    /// A value of the wrong dimension for its attribute.
    pub const WRONG_DIMENSION: &str = "E0202";
    /// A plain number where a dimensional value is expected.
    pub const NEEDS_UNIT: &str = "E0203";
    /// A unit name the language does not know.
    pub const UNKNOWN_UNIT: &str = "E0204";
    /// An angular speed whose value is in Hz (cycles per second), not rad/s.
    pub const SPEED_IN_HZ: &str = "E0205";
    /// A value that is NaN or infinite.
    pub const NOT_FINITE: &str = "E0301";
    /// A value outside its physical range (negative mass, clearance, stiffness...).
    pub const OUT_OF_RANGE: &str = "E0302";
    /// A body with zero mass that is not declared `massless = true`.
    pub const MASSLESS: &str = "E0303";
    /// Too few teeth, or a ring smaller than its planet.
    pub const TEETH: &str = "E0304";
    /// A mesh or joint between a body and itself, or a bearing on itself.
    pub const SELF_LINK: &str = "E0305";
    /// The mesh stiffness cannot be computed.
    pub const STIFFNESS: &str = "E0306";
    /// An invalid stiffness table (inline or CSV).
    pub const TABLE: &str = "E0307";
    /// A time- or state-dependent expression where a constant is required.
    pub const NOT_CONSTANT: &str = "E0308";
    /// A value that must be an integer is not.
    pub const NOT_INTEGER: &str = "E0309";
    /// A stated speed contradicts the speed the meshes and joints give the body.
    pub const SPEED_CONTRADICTION: &str = "E0310";
    /// Two gears placed where their teeth cannot engage.
    pub const CANNOT_ENGAGE: &str = "E0311";
    /// Gears sharing two coaxial mates at angles where their teeth cannot all mesh.
    pub const ASSEMBLY: &str = "E0312";
    /// Gears on one mate whose tip circles overlap.
    pub const TIPS_OVERLAP: &str = "E0313";
    /// An element whose physics breaks a rule of elements (a velocity in a potential, a
    /// `gap` outside an element, a statement elements do not take).
    pub const ELEMENT: &str = "E0314";
    /// Loops and sums running more iterations in all than an elaboration may.
    pub const TOO_MUCH_WORK: &str = "E0320";
    /// Warning: the file declares nothing.
    pub const EMPTY: &str = "W0001";
    /// Warning: a body with no bearing or joint.
    pub const UNSUPPORTED: &str = "W0002";
    /// Warning: a body's base radius disagrees with its mesh geometry.
    pub const BASE_RADIUS: &str = "W0003";
    /// Warning: a mesh off its standard centre distance (the operating pressure angle).
    pub const OFF_STANDARD_DISTANCE: &str = "W0004";
    /// A mesh whose static force pulls (a tooth contact in tension): loaded on the wrong
    /// flank.
    pub const MESH_TENSION: &str = "W0005";
    /// A statically unstable (negative-stiffness) mode at the equilibrium.
    pub const DIVERGENT_MODE: &str = "W0006";
}

/// How serious a diagnostic is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// Loading fails.
    Error,
    /// Loading succeeds; the user should look.
    Warning,
}

/// One located message.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// Error or warning.
    pub severity: Severity,
    /// Stable code, see [`codes`].
    pub code: &'static str,
    /// The headline.
    pub message: String,
    /// Where, when known.
    pub span: Option<Span>,
    /// The text under the caret.
    pub label: String,
    /// A suggestion.
    pub hint: Option<String>,
}

impl Diagnostic {
    /// An error without location yet.
    pub fn error(code: &'static str, message: impl Into<String>) -> Self {
        Self {
            severity: Severity::Error,
            code,
            message: message.into(),
            span: None,
            label: String::new(),
            hint: None,
        }
    }

    /// A warning without location yet.
    pub fn warning(code: &'static str, message: impl Into<String>) -> Self {
        Self {
            severity: Severity::Warning,
            ..Self::error(code, message)
        }
    }

    /// Places it at a span with a label.
    pub fn at(mut self, span: &Span, label: impl Into<String>) -> Self {
        self.span = Some(span.clone());
        self.label = label.into();
        self
    }

    /// Adds a hint.
    pub fn hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }

    /// True for errors.
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// One source file's name and text.
#[derive(Clone, Debug, Default)]
pub struct SourceFile {
    /// Name shown in messages (the path as given, `<stdlib>/x.gear`, or `--set`).
    pub name: String,
    /// Where it was read from, for resolving relative imports and CSV files.
    pub path: std::path::PathBuf,
    /// The text (lossy when the file is not UTF-8).
    pub text: String,
    /// Byte offsets of line starts.
    line_starts: Vec<usize>,
    /// Whether each line is pure ASCII (columns are then byte differences).
    ascii_lines: Vec<bool>,
}

impl SourceFile {
    /// Indexes a text for line/column lookups.
    pub fn new(name: impl Into<String>, text: String) -> Self {
        let mut line_starts = vec![0];
        let mut ascii_lines = Vec::new();
        let mut ascii = true;
        for (i, b) in text.bytes().enumerate() {
            ascii &= b.is_ascii();
            if b == b'\n' {
                line_starts.push(i + 1);
                ascii_lines.push(ascii);
                ascii = true;
            }
        }
        ascii_lines.push(ascii);
        let name = name.into();
        Self {
            path: std::path::PathBuf::from(&name),
            name,
            text,
            line_starts,
            ascii_lines,
        }
    }

    /// The span of bytes `start..end` in file number `file`.
    pub fn span(&self, file: usize, start: usize, end: usize) -> Span {
        let start = start.min(self.text.len());
        let line = self.line_starts.partition_point(|&s| s <= start) - 1;
        let ls = self.line_starts[line];
        let col = if self.ascii_lines[line] {
            start - ls
        } else {
            let mut s = start;
            while !self.text.is_char_boundary(s) {
                s -= 1;
            }
            self.text[ls..s].chars().count()
        };
        Span {
            file,
            start,
            end: end.max(start).min(self.text.len()),
            line: line + 1,
            col: col + 1,
        }
    }
}

/// All source files of one load, indexed like [`crate::model::InstanceModel::files`].
#[derive(Clone, Debug, Default)]
pub struct Sources {
    /// The files.
    pub files: Vec<SourceFile>,
}

impl Sources {
    /// Adds a file and returns its index.
    pub fn add(&mut self, name: impl Into<String>, text: String) -> usize {
        self.files.push(SourceFile::new(name, text));
        self.files.len() - 1
    }

    /// Adds a file read from `path`, shown as `name`, and returns its index.
    pub fn add_at(
        &mut self,
        name: impl Into<String>,
        path: &std::path::Path,
        text: String,
    ) -> usize {
        let mut f = SourceFile::new(name, text);
        f.path = path.to_path_buf();
        self.files.push(f);
        self.files.len() - 1
    }
}

/// A diagnostic as plain values, for `--json` and embeddings: its code, headline and
/// place (the file as messages name it, 1-based line and column; `None` when the
/// diagnostic has no location).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Located {
    /// Stable code, see [`codes`].
    pub code: String,
    /// The headline.
    pub message: String,
    /// The file, as messages name it.
    pub file: Option<String>,
    /// 1-based line.
    pub line: Option<usize>,
    /// 1-based column (in characters).
    pub column: Option<usize>,
}

impl Located {
    /// The plain values of `d`, its file named from `sources`.
    pub fn of(d: &Diagnostic, sources: &Sources) -> Located {
        let span = d.span.as_ref();
        Located {
            code: d.code.to_string(),
            message: d.message.clone(),
            file: span.and_then(|s| sources.files.get(s.file).map(|f| f.name.clone())),
            line: span.map(|s| s.line),
            column: span.map(|s| s.col),
        }
    }

    /// The first error among `diags` (else the first diagnostic), as plain values.
    pub fn first_error(diags: &[Diagnostic], sources: &Sources) -> Option<Located> {
        diags
            .iter()
            .find(|d| d.is_error())
            .or_else(|| diags.first())
            .map(|d| Located::of(d, sources))
    }
}

/// Renders diagnostics as plain text (no colour), in order.
pub fn render(diags: &[Diagnostic], sources: &Sources) -> String {
    let mut out = String::new();
    for d in diags {
        out.push_str(&render_one(d, sources));
    }
    out
}

fn render_one(d: &Diagnostic, sources: &Sources) -> String {
    let kind = match d.severity {
        Severity::Error => ReportKind::Error,
        Severity::Warning => ReportKind::Warning,
    };
    let located = d
        .span
        .as_ref()
        .and_then(|s| sources.files.get(s.file).map(|f| (s, f)));
    let Some((span, file)) = located else {
        let mut s = format!("[{}] {kind}: {}\n", d.code, d.message);
        if let Some(h) = &d.hint {
            s.push_str(&format!("    Help: {h}\n"));
        }
        return s;
    };
    let name = file.name.clone();
    let mut range = span.start..span.end.max(span.start);
    // ariadne needs a range that lies on character boundaries inside the text.
    while range.start > 0 && !file.text.is_char_boundary(range.start) {
        range.start -= 1;
    }
    while range.end < file.text.len() && !file.text.is_char_boundary(range.end) {
        range.end += 1;
    }
    range.end = range.end.min(file.text.len()).max(range.start);
    let config = Config::default()
        .with_color(false)
        .with_index_type(IndexType::Byte);
    let mut report = Report::build(kind, name.clone(), range.start)
        .with_config(config)
        .with_code(d.code)
        .with_message(&d.message)
        .with_label(Label::new((name.clone(), range)).with_message(&d.label));
    if let Some(h) = &d.hint {
        report = report.with_help(h);
    }
    let mut buf = Vec::new();
    let cache = ariadne::sources(vec![(name, file.text.as_str())]);
    if report.finish().write(cache, &mut buf).is_err() {
        return format!("[{}] {kind}: {}\n", d.code, d.message);
    }
    String::from_utf8_lossy(&buf).into_owned()
}

/// Levenshtein distance, for "did you mean" hints.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The closest candidate within a small edit distance, as a "did you mean" hint.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    let limit = (name.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .filter(|c| *c != name)
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, _)| *d <= limit)
        .min_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(b.1)))
        .map(|(_, c)| format!("did you mean `{c}`?"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hints_and_spans() {
        assert_eq!(edit_distance("clearence", "clearance"), 1);
        assert_eq!(
            did_you_mean("clearence", ["mass", "clearance"]).as_deref(),
            Some("did you mean `clearance`?")
        );
        assert_eq!(did_you_mean("zzz", ["mass"]), None);
        let f = SourceFile::new("a", "ab\nµx y\n".to_string());
        let s = f.span(0, 6, 7);
        assert_eq!((s.line, s.col), (2, 3));
    }
}
