//! The invariants ARCHITECTURE.md states, as tests on the source tree:
//! - `unsafe` appears only in the modules allowed to use it (`src/solver/`,
//!   `src/symbolic/jit.rs`, the test build's counting allocator), and the crate denies it
//!   everywhere else;
//! - the generic code knows no gearbox: no identifier or string of non-test code names a
//!   sun, planet, ring, carrier or thesis (topology lives in `.gear` files; each allowed
//!   exception is listed with its reason);
//! - imports point down the pipeline: each top-level module uses only modules of a lower
//!   layer (the table below is the picture in ARCHITECTURE.md).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn src() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir`, as (path relative to `src/`, text).
fn rust_files(dir: &Path, out: &mut Vec<(String, String)>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            let rel = p
                .strip_prefix(src())
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            out.push((rel, std::fs::read_to_string(&p).unwrap()));
        }
    }
}

fn sources() -> Vec<(String, String)> {
    let mut out = Vec::new();
    rust_files(&src(), &mut out);
    assert!(out.len() > 50, "found only {} source files", out.len());
    out
}

/// A file's non-test code with its comments removed: the text before its first
/// `#[cfg(test)]` (a `tests.rs` file is all test code), without `//` comments (string
/// literals are kept, with a `//` inside them).
fn code(rel: &str, text: &str) -> String {
    if rel.ends_with("/tests.rs") || rel == "alloc_count.rs" {
        return String::new();
    }
    let body = text.split("#[cfg(test)]").next().unwrap_or("");
    let mut out = String::new();
    for line in body.lines() {
        let mut in_str = false;
        let mut prev = ' ';
        let mut cut = line.len();
        for (i, c) in line.char_indices() {
            if c == '"' && prev != '\\' {
                in_str = !in_str;
            }
            if !in_str && c == '/' && prev == '/' {
                cut = i - 1;
                break;
            }
            prev = if prev == '\\' && c == '\\' { ' ' } else { c };
        }
        out.push_str(&line[..cut]);
        out.push('\n');
    }
    out
}

/// The top-level module a file belongs to (`lang` for `lang/elab/mesh.rs`).
fn top(rel: &str) -> &str {
    rel.split('/').next().unwrap().trim_end_matches(".rs")
}

#[test]
fn unsafe_code_stays_in_the_allowed_modules() {
    let allowed = ["solver/", "symbolic/jit.rs", "alloc_count.rs"];
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    assert!(
        lib.contains("#![deny(unsafe_code)]"),
        "src/lib.rs must deny unsafe code"
    );
    let main = std::fs::read_to_string(src().join("main.rs")).unwrap();
    assert!(main.contains("#![forbid(unsafe_code)]"));
    let mut found = Vec::new();
    for (rel, text) in sources() {
        if allowed.iter().any(|a| rel.starts_with(a)) {
            continue;
        }
        // Test modules too: nothing outside the allowed files needs `unsafe`.
        for (n, line) in text.lines().enumerate() {
            let l = line.trim_start();
            if l.starts_with("//") {
                continue;
            }
            if l.contains("unsafe ") || l.contains("unsafe{") || l.contains("allow(unsafe_code)") {
                found.push(format!("src/{rel}:{}: {}", n + 1, line.trim()));
            }
        }
    }
    // The allowances themselves sit in lib.rs and symbolic/mod.rs, on the allowed modules.
    found.retain(|f| {
        !(f.starts_with("src/lib.rs:") || f.starts_with("src/symbolic/mod.rs:"))
            || !f.contains("allow(unsafe_code)")
    });
    assert!(
        found.is_empty(),
        "unsafe outside its modules:\n{}",
        found.join("\n")
    );
    for (file, module) in [
        ("lib.rs", "pub mod solver;"),
        ("lib.rs", "mod alloc_count;"),
        ("symbolic/mod.rs", "pub mod jit;"),
    ] {
        let text = std::fs::read_to_string(src().join(file)).unwrap();
        let allowed_here: Vec<&str> = text
            .lines()
            .collect::<Vec<_>>()
            .windows(2)
            .filter(|w| w[0].contains("allow(unsafe_code)"))
            .map(|w| w[1].trim())
            .collect();
        assert!(
            allowed_here.contains(&module),
            "{file}: `{module}` should carry the allowance"
        );
    }
    let allowances = ["lib.rs", "symbolic/mod.rs"]
        .iter()
        .map(|f| {
            std::fs::read_to_string(src().join(f))
                .unwrap()
                .matches("allow(unsafe_code)")
                .count()
        })
        .sum::<usize>();
    assert_eq!(allowances, 3, "one allowance per allowed module");
}

/// Words of the planetary gearbox and of the thesis model, which generic code must not
/// name (compared with the lower-cased parts of identifiers and strings).
const VOCABULARY: [&str; 12] = [
    "sun",
    "suns",
    "planet",
    "planets",
    "planetary",
    "ring",
    "rings",
    "carrier",
    "carriers",
    "thesis",
    "uofa",
    "epicyclic",
];

/// (file, word, reason) for each use the rule allows.
/// A file ending in `/` stands for every file under that folder.
const EXCEPTIONS: [(&str, &str, &str); 4] = [
    (
        "solver/",
        "sun",
        "SUNDIALS' own prefix (SUN_ERR_ARG_DIMSMISMATCH, SUNMatrix)",
    ),
    (
        "linear/classify.rs",
        "planet",
        "Lin & Parker's (1999) name for the mode type whose axis bodies do not move",
    ),
    (
        "lang/mod.rs",
        "planetary",
        "the file name of the embedded standard library's planetary stage",
    ),
    (
        "lang/elab/mesh.rs",
        "ring",
        "the hint says what `a` of an internal mesh is, in the word users write",
    ),
];

/// Words of a text: alphanumeric runs split at `_` and at lower-to-upper case changes,
/// lower-cased.
fn words(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut word = String::new();
        let mut prev_lower = false;
        for c in line.chars().chain(std::iter::once(' ')) {
            let boundary = !c.is_ascii_alphabetic() || (c.is_ascii_uppercase() && prev_lower);
            if boundary && !word.is_empty() {
                out.push((n + 1, word.to_ascii_lowercase()));
                word.clear();
            }
            if c.is_ascii_alphabetic() {
                word.push(c);
            }
            prev_lower = c.is_ascii_lowercase();
        }
    }
    out
}

#[test]
fn generic_code_names_no_gearbox() {
    let mut found = Vec::new();
    let mut used = vec![false; EXCEPTIONS.len()];
    for (rel, text) in sources() {
        for (line, w) in words(&code(&rel, &text)) {
            if !VOCABULARY.contains(&w.as_str()) {
                continue;
            }
            match EXCEPTIONS.iter().position(|(f, x, _)| {
                (*f == rel || (f.ends_with('/') && rel.starts_with(f))) && *x == w
            }) {
                Some(i) => used[i] = true,
                None => found.push(format!("src/{rel}:{line}: `{w}`")),
            }
        }
    }
    assert!(
        found.is_empty(),
        "generic code names a gearbox (topology belongs in .gear files):\n{}",
        found.join("\n")
    );
    for (i, (f, w, why)) in EXCEPTIONS.iter().enumerate() {
        assert!(used[i], "exception ({f}, {w}: {why}) is no longer needed");
    }
}

#[test]
fn the_word_splitter_finds_identifiers_and_strings() {
    let got: Vec<String> = words("let ring_mesh = ModeType::Planet; \"sun gear\" // carrier")
        .into_iter()
        .map(|(_, w)| w)
        .collect();
    for w in [
        "ring", "mesh", "mode", "type", "planet", "sun", "gear", "carrier",
    ] {
        assert!(got.contains(&w.to_string()), "{w} in {got:?}");
    }
    let inner: Vec<String> = words("let string = during;")
        .into_iter()
        .map(|(_, w)| w)
        .collect();
    assert!(!inner.contains(&"ring".to_string()), "{inner:?}");
    let stripped = code("x.rs", "let a = 1; // the sun\nlet s = \"http://sun\";\n");
    assert!(!stripped.contains("the sun") && stripped.contains("http://sun"));
}

/// The pipeline's layers, bottom up: a module may use only modules of lower layers.
fn layers() -> BTreeMap<&'static str, usize> {
    [
        ("model", 0),
        ("symbolic", 1),
        ("mesh_stiffness", 1),
        ("solver", 1),
        ("signal", 1),
        ("output", 1),
        ("plot", 1),
        ("lang", 2),
        ("assemble", 2),
        ("compile", 3),
        ("simulate", 4),
        ("analysis", 5),
        ("linear", 6),
        ("pipeline", 6),
        ("regress", 7),
        ("sweep", 7),
        ("dataset", 7),
        ("cluster", 7),
        ("cli", 8),
        ("lib", 9),
        ("main", 9),
        ("alloc_count", 0),
    ]
    .into_iter()
    .collect()
}

#[test]
fn imports_point_down_the_pipeline() {
    let layers = layers();
    let mut found = Vec::new();
    for (rel, text) in sources() {
        let from = top(&rel);
        let Some(&level) = layers.get(from) else {
            found.push(format!(
                "src/{rel}: module `{from}` has no layer (add it to tests/architecture.rs and ARCHITECTURE.md)"
            ));
            continue;
        };
        let body = code(&rel, &text);
        let mut rest = body.as_str();
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + 7..];
            let to: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if to == from || to.is_empty() {
                continue;
            }
            match layers.get(to.as_str()) {
                Some(&l) if l < level => {}
                Some(&l) => found.push(format!(
                    "src/{rel}: `{from}` (layer {level}) uses `{to}` (layer {l})"
                )),
                None => found.push(format!("src/{rel}: uses `{to}`, which has no layer")),
            }
        }
    }
    assert!(
        found.is_empty(),
        "imports against the pipeline:\n{}",
        found.join("\n")
    );
}
