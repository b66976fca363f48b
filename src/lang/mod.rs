//! The .gear language: syntax, diagnostics, units and elaboration into the instance model.
//!
//! Pipeline: read (UTF-8 and size checks) -> [`parser`] (tree plus syntax errors, never
//! fails) -> imports, resolved relative to the importing file and then in the standard
//! library (embedded, or the directory `$GEARC_STDLIB`) -> [`elab`] (names, units, overrides, checks) -> [`InstanceModel`].
//! The language is documented in `docs/language.md`.

mod describe;
mod describe_json;
pub mod diag;
mod elab;
pub mod parser;
pub mod syntax;
pub mod units;

pub use describe::describe;
pub use describe_json::{describe_json, describe_value};
pub use diag::{render, Diagnostic, Located, Severity, Sources};

use crate::mesh_stiffness::StiffnessCache;
use crate::model::InstanceModel;
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// Largest source file accepted, in bytes (16 MiB); larger files get error E0003.
pub const MAX_FILE_BYTES: usize = 16 << 20;

/// Command-line choices applied while loading.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// `--set path=value` pairs, applied after the case; bare numbers are SI.
    pub sets: Vec<(String, String)>,
    /// `--case NAME`; without it the model's `default case`, if any.
    pub case: Option<String>,
}

/// A successfully loaded model.
#[derive(Debug)]
pub struct Loaded {
    /// The instance model.
    pub model: InstanceModel,
    /// Warnings found on the way.
    pub warnings: Vec<Diagnostic>,
    /// The sources, for [`render`].
    pub sources: Sources,
}

/// A model that failed to load.
#[derive(Debug)]
pub struct Failed {
    /// Errors (and warnings), in the order found.
    pub diagnostics: Vec<Diagnostic>,
    /// The sources, for [`render`].
    pub sources: Sources,
}

/// Loads a model file with its imports, computing its stiffness tables afresh (a caller
/// that loads many variants, such as a sweep, passes its own cache to [`load_with`]).
pub fn load(path: &Path, opts: &LoadOptions) -> Result<Loaded, Failed> {
    load_with(path, opts, &StiffnessCache::new())
}

/// Loads a model file with its imports; `potential_energy(...)` tables are looked up in
/// and added to `cache`, so that loads sharing it compute each pair once.
pub fn load_with(
    path: &Path,
    opts: &LoadOptions,
    cache: &StiffnessCache,
) -> Result<Loaded, Failed> {
    let mut ld = Loader::default();
    let name = path.display().to_string();
    let main = ld.read(path, &name, None);
    ld.finish(main, path, opts, cache)
}

/// Loads a model from text; `name` is its file name (imports and CSV files resolve
/// relative to its directory). Computes its stiffness tables afresh.
pub fn load_str(name: &str, text: &str, opts: &LoadOptions) -> Result<Loaded, Failed> {
    load_str_with(name, text, opts, &StiffnessCache::new())
}

/// [`load_str`] with the caller's stiffness cache (see [`load_with`]).
pub fn load_str_with(
    name: &str,
    text: &str,
    opts: &LoadOptions,
    cache: &StiffnessCache,
) -> Result<Loaded, Failed> {
    let mut ld = Loader::default();
    let main = ld.decode(name, Path::new(name), text.as_bytes().to_vec());
    ld.finish(main, Path::new(name), opts, cache)
}

/// The standard library compiled into the binary: (file name, text). An installed
/// `gearc` needs no source checkout.
const STDLIB: &[(&str, &str)] = &[
    ("bearings.gear", include_str!("../../stdlib/bearings.gear")),
    ("elements.gear", include_str!("../../stdlib/elements.gear")),
    ("gears.gear", include_str!("../../stdlib/gears.gear")),
    (
        "planetary.gear",
        include_str!("../../stdlib/planetary.gear"),
    ),
];

/// The environment variable naming a directory that replaces the embedded standard
/// library (to try changes to it without rebuilding).
pub const STDLIB_ENV: &str = "GEARC_STDLIB";

/// The stdlib directory override, `$GEARC_STDLIB`, if set; without it imports that are
/// not next to the importing file come from the embedded standard library.
pub fn stdlib_dir() -> Option<PathBuf> {
    std::env::var_os(STDLIB_ENV).map(PathBuf::from)
}

/// The text of an embedded standard-library file.
pub fn embedded_stdlib(name: &str) -> Option<&'static str> {
    STDLIB.iter().find(|f| f.0 == name).map(|f| f.1)
}

#[derive(Default)]
struct Loader {
    sources: Sources,
    diags: Vec<Diagnostic>,
    files: Vec<(usize, syntax::File)>,
    seen: HashSet<PathBuf>,
}

impl Loader {
    /// Reads a file; on failure records a diagnostic (at `from`, the import) and returns None.
    fn read(
        &mut self,
        path: &Path,
        name: &str,
        from: Option<&crate::model::Span>,
    ) -> Option<usize> {
        let located = |d: Diagnostic| match from {
            Some(s) => d.at(s, "imported here"),
            None => d,
        };
        if let Ok(meta) = std::fs::metadata(path) {
            if meta.len() > MAX_FILE_BYTES as u64 {
                self.diags.push(located(too_large(name, meta.len())));
                return None;
            }
        }
        match std::fs::read(path) {
            Ok(bytes) => self.decode(name, path, bytes),
            Err(e) => {
                let why = if e.kind() == std::io::ErrorKind::NotFound {
                    "no such file".to_string()
                } else {
                    e.to_string()
                };
                self.diags.push(located(Diagnostic::error(
                    diag::codes::CANNOT_READ,
                    format!("cannot read `{name}`: {why}"),
                )));
                None
            }
        }
    }

    fn decode(&mut self, name: &str, path: &Path, bytes: Vec<u8>) -> Option<usize> {
        if bytes.len() > MAX_FILE_BYTES {
            self.diags.push(too_large(name, bytes.len() as u64));
            return None;
        }
        match String::from_utf8(bytes) {
            // A byte-order mark (some Windows editors write one) is not part of the text.
            Ok(text) => match text.strip_prefix('\u{feff}') {
                Some(rest) => Some(self.sources.add_at(name, path, rest.to_string())),
                None => Some(self.sources.add_at(name, path, text)),
            },
            Err(e) => {
                let at = e.utf8_error().valid_up_to();
                let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
                let idx = self.sources.add_at(name, path, text);
                let span = self.sources.files[idx].span(idx, at, at + 1);
                self.diags.push(
                    Diagnostic::error(
                        diag::codes::NOT_UTF8,
                        format!("the file is not valid UTF-8 (byte offset {at})"),
                    )
                    .at(&span, "invalid byte here")
                    .hint("save the file as UTF-8"),
                );
                None
            }
        }
    }

    fn parse(&mut self, idx: usize) {
        let (file, errs) = parser::parse_file(&self.sources.files[idx], idx);
        self.diags.extend(errs);
        let imports: Vec<(String, crate::model::Span)> = file
            .items
            .iter()
            .filter_map(|i| match &i.kind {
                syntax::ItemKind::Import { path, path_span } => {
                    Some((path.clone(), path_span.clone()))
                }
                _ => None,
            })
            .collect();
        self.files.push((idx, file));
        let dir = Path::new(&self.sources.files[idx].name)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        for (p, span) in imports {
            self.import(&dir, &p, &span);
        }
    }

    /// Resolves and parses one import: next to the importing file, else in the stdlib
    /// directory override, else in the embedded standard library.
    fn import(&mut self, dir: &Path, p: &str, span: &crate::model::Span) {
        let local = dir.join(p);
        let found = if local.is_file() {
            Some((local.clone(), None))
        } else if let Some(lib) = stdlib_dir() {
            let file = lib.join(p);
            file.is_file().then_some((file, None))
        } else {
            embedded_stdlib(p).map(|text| (Path::new("<stdlib>").join(p), Some(text)))
        };
        let Some((found, embedded)) = found else {
            self.diags.push(
                Diagnostic::error(diag::codes::UNKNOWN_IMPORT, format!("cannot find the import `{p}`"))
                    .at(span, "not found")
                    .hint("imports are looked up next to the importing file, then in the stdlib directory (GEARC_STDLIB)"),
            );
            return;
        };
        let key = found.canonicalize().unwrap_or_else(|_| found.clone());
        if !self.seen.insert(key) {
            return;
        }
        let name = if found == local {
            found.display().to_string()
        } else {
            format!("<stdlib>/{p}")
        };
        let idx = match embedded {
            Some(text) => Some(self.sources.add_at(&name, &found, text.to_string())),
            None => self.read(&found, &name, Some(span)),
        };
        if let Some(i) = idx {
            self.parse(i);
        }
    }

    fn finish(
        mut self,
        main: Option<usize>,
        path: &Path,
        opts: &LoadOptions,
        cache: &StiffnessCache,
    ) -> Result<Loaded, Failed> {
        if let Some(m) = main {
            if let Ok(c) = path.canonicalize() {
                self.seen.insert(c);
            }
            self.parse(m);
        }
        let mut sets = Vec::new();
        for (k, v) in &opts.sets {
            let idx = self.sources.add("--set", format!("{k}={v}"));
            match parser::parse_set(&self.sources.files[idx], idx) {
                Ok(e) => sets.push(e),
                Err(d) => {
                    let mut d = *d;
                    d.code = diag::codes::BAD_SET;
                    d.message = format!("cannot read `--set {k}={v}`: {}", d.message);
                    self.diags.push(d);
                }
            }
        }
        if main.is_none() || self.diags.iter().any(Diagnostic::is_error) {
            return Err(Failed {
                diagnostics: self.diags,
                sources: self.sources,
            });
        }
        let name = path
            .file_stem()
            .map_or("model".into(), |s| s.to_string_lossy().into_owned());
        let (model, mut diags) = {
            let el = elab::Elab::new(&self.sources, &self.files, cache);
            el.run(&name, &self.files[0].1, sets, opts.case.as_deref())
        };
        let mut all = self.diags;
        all.append(&mut diags);
        match model {
            Some(model) => Ok(Loaded {
                model,
                warnings: all,
                sources: self.sources,
            }),
            None => Err(Failed {
                diagnostics: all,
                sources: self.sources,
            }),
        }
    }
}

fn too_large(name: &str, len: u64) -> Diagnostic {
    Diagnostic::error(
        diag::codes::TOO_LARGE,
        format!(
            "`{name}` is {len} bytes; model files are limited to {MAX_FILE_BYTES} bytes (16 MiB)"
        ),
    )
    .hint("generate large tables as CSV files and read them with `csv(\"file.csv\")`")
}
