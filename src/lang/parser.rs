//! The parser: nom lexemes under a recursive-descent grammar. Parsing never fails: it
//! returns a tree and the errors found, resynchronising at the next line that starts
//! with a statement keyword.

use super::diag::{codes, Diagnostic, SourceFile};
use super::syntax::*;
use super::units;
use crate::model::{BinOp, Span};
use nom::bytes::complete::{take_till, take_while, take_while1};
use nom::number::complete::recognize_float;

/// Deepest nesting of parentheses, lists, calls, unary signs and blocks.
pub const MAX_DEPTH: usize = 100;

/// Most operators (and `[i]`, `.name` suffixes) on one path through an expression,
/// counting those of the enclosing expressions: `1 + 1 + ... + 1` builds a tree as deep
/// as it is long, and evaluation walks it recursively.
pub const MAX_CHAIN: usize = 1000;

/// Statement keywords, where the parser resynchronises after an error.
const KEYWORDS: &[&str] = &[
    "import",
    "model",
    "element",
    "port",
    "param",
    "frame",
    "body",
    "bearing",
    "mesh",
    "load",
    "joint",
    "part",
    "output",
    "for",
    "case",
    "default",
    "simulation",
];

/// Statement words of element bodies: the parser also resynchronises at them, but they
/// stay usable as names elsewhere (`output force = ...`).
const ELEMENT_WORDS: &[&str] = &["potential", "dissipation", "force"];

/// A parse error, converted into a [`Diagnostic`].
#[derive(Debug)]
struct PErr {
    code: &'static str,
    start: usize,
    end: usize,
    message: String,
    label: String,
    hint: Option<String>,
}

type Res<'a, T> = Result<(&'a str, T), PErr>;

struct P<'a> {
    src: &'a str,
    file: &'a SourceFile,
    file_idx: usize,
    depth: usize,
    /// Operators on the current path through the expression being parsed.
    chain: usize,
    diags: Vec<Diagnostic>,
    /// Set after a nesting error: parsing stops without further errors.
    aborted: bool,
}

/// Parses a whole file into a tree and its syntax errors.
pub fn parse_file(file: &SourceFile, file_idx: usize) -> (File, Vec<Diagnostic>) {
    let mut p = P {
        src: &file.text,
        file,
        file_idx,
        depth: 0,
        chain: 0,
        diags: Vec::new(),
        aborted: false,
    };
    let (_, items) = p.items(&file.text, true);
    (File { items }, p.diags)
}

/// Parses a `--set` pair `path=value` (text of a pseudo-file).
pub fn parse_set(file: &SourceFile, file_idx: usize) -> Result<SetEntry, Box<Diagnostic>> {
    let mut p = P {
        src: &file.text,
        file,
        file_idx,
        depth: 0,
        chain: 0,
        diags: Vec::new(),
        aborted: false,
    };
    let r = p.set_entry(&file.text).and_then(|(rest, e)| {
        let rest = p.ws(rest)?;
        if rest.is_empty() {
            Ok(e)
        } else {
            Err(p.expected(rest, "the end of the value"))
        }
    });
    r.map_err(|e| Box::new(p.to_diag(e)))
}

/// Parses a number with an optional unit (`600rpm`, `0.08 mm`, `-3 N*m`, `1e-6`) as the
/// language writes it: its value in SI and its dimension. For command-line values.
pub fn parse_quantity(text: &str) -> Result<(f64, units::Dim), String> {
    let file = SourceFile::new("quantity", text.trim().to_string());
    let mut p = P {
        src: &file.text,
        file: &file,
        file_idx: 0,
        depth: 0,
        chain: 0,
        diags: Vec::new(),
        aborted: false,
    };
    let (negative, body) = match file.text.strip_prefix('-') {
        Some(rest) => (true, rest.trim_start()),
        None => (false, file.text.as_str()),
    };
    let parsed = p.primary(body).map_err(|e| e.message)?;
    let rest = p.ws(parsed.0).map_err(|e| e.message)?;
    match parsed.1.kind {
        ExprKind::Number(v, unit) if rest.is_empty() => {
            let (factor, dim) = unit.map_or((1.0, units::Dim::NONE), |u| (u.factor, u.dim));
            let si = if negative { -v * factor } else { v * factor };
            if si.is_finite() {
                Ok((si, dim))
            } else {
                Err(format!("`{text}` is not a finite number"))
            }
        }
        _ => Err(format!("`{text}` is not a number with an optional unit")),
    }
}

fn is_ident_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

impl<'a> P<'a> {
    fn off(&self, i: &str) -> usize {
        self.src.len() - i.len()
    }

    fn span(&self, start: usize, end: usize) -> Span {
        self.file.span(self.file_idx, start, end)
    }

    fn span_from(&self, start: usize, rest: &str) -> Span {
        self.span(start, self.off(rest))
    }

    fn to_diag(&self, e: PErr) -> Diagnostic {
        let mut d = Diagnostic::error(e.code, e.message).at(&self.span(e.start, e.end), e.label);
        d.hint = e.hint;
        d
    }

    /// What the next token looks like, for messages.
    fn found(i: &str) -> String {
        match i.chars().next() {
            None => "the end of the file".into(),
            Some('\n') => "the end of the line".into(),
            Some(c) if is_ident_char(c) => {
                let w: String = i
                    .chars()
                    .take_while(|c| is_ident_char(*c))
                    .take(40)
                    .collect();
                format!("`{w}`")
            }
            Some(c) => format!("`{c}`"),
        }
    }

    fn expected(&self, i: &str, what: &str) -> PErr {
        let start = self.off(i);
        let len = i.chars().next().map_or(0, |c| {
            if is_ident_char(c) {
                i.chars()
                    .take_while(|c| is_ident_char(*c))
                    .map(char::len_utf8)
                    .sum()
            } else {
                c.len_utf8()
            }
        });
        PErr {
            code: codes::SYNTAX,
            start,
            end: start + len,
            message: format!("expected {what}, found {}", Self::found(i)),
            label: format!("expected {what}"),
            hint: None,
        }
    }

    /// Skips whitespace and comments (`//`, `#`, `/* */`).
    fn ws(&self, mut i: &'a str) -> Result<&'a str, PErr> {
        loop {
            let (rest, _) = take_while::<_, _, ()>(char::is_whitespace)(i).unwrap_or((i, ""));
            i = rest;
            if i.starts_with("//") || i.starts_with('#') {
                let (rest, _) = take_till::<_, _, ()>(|c| c == '\n')(i).unwrap_or((i, ""));
                i = rest;
            } else if let Some(body) = i.strip_prefix("/*") {
                match body.find("*/") {
                    Some(k) => i = &body[k + 2..],
                    None => {
                        let start = self.off(i);
                        return Err(PErr {
                            code: codes::UNTERMINATED,
                            start,
                            end: start + 2,
                            message: "this block comment is never closed".into(),
                            label: "comment starts here".into(),
                            hint: Some("close it with `*/`".into()),
                        });
                    }
                }
            } else {
                return Ok(i);
            }
        }
    }

    /// Skips spaces and tabs only.
    fn hs(i: &'a str) -> &'a str {
        i.trim_start_matches([' ', '\t'])
    }

    fn ident(&self, i: &'a str, what: &str) -> Res<'a, Ident> {
        if !i.starts_with(is_ident_start) {
            return Err(self.expected(i, what));
        }
        let (rest, name) =
            take_while1::<_, _, ()>(is_ident_char)(i).map_err(|_| self.expected(i, what))?;
        let start = self.off(i);
        Ok((
            rest,
            Ident {
                name: name.to_string(),
                span: self.span_from(start, rest),
            },
        ))
    }

    fn peek_word(i: &str) -> &str {
        let n = i.find(|c: char| !is_ident_char(c)).unwrap_or(i.len());
        &i[..n]
    }

    fn keyword(&self, i: &'a str, kw: &str) -> Option<&'a str> {
        (Self::peek_word(i) == kw).then(|| &i[kw.len()..])
    }

    fn punct(&self, i: &'a str, c: char, what: &str) -> Result<&'a str, PErr> {
        let i = self.ws(i)?;
        i.strip_prefix(c).ok_or_else(|| self.expected(i, what))
    }

    fn string(&self, i: &'a str) -> Res<'a, String> {
        let start = self.off(i);
        let Some(mut rest) = i.strip_prefix('"') else {
            return Err(self.expected(i, "a string"));
        };
        let mut out = String::new();
        loop {
            let mut chars = rest.chars();
            match chars.next() {
                Some('"') => return Ok((chars.as_str(), out)),
                Some('\\') => {
                    match chars.next() {
                        Some('n') => out.push('\n'),
                        Some(c @ ('"' | '\\')) => out.push(c),
                        _ => {
                            let at = self.off(rest);
                            return Err(PErr {
                                code: codes::SYNTAX,
                                start: at,
                                end: at + 1,
                                message: "unknown escape in a string".into(),
                                label: "only `\\\"`, `\\\\` and `\\n` are allowed".into(),
                                hint: None,
                            });
                        }
                    }
                    rest = chars.as_str();
                }
                None | Some('\n') => {
                    return Err(PErr {
                        code: codes::UNTERMINATED,
                        start,
                        end: start + 1,
                        message: "this string is never closed".into(),
                        label: "string starts here".into(),
                        hint: Some("strings end with `\"` on the same line".into()),
                    })
                }
                Some(c) => {
                    out.push(c);
                    rest = chars.as_str();
                }
            }
        }
    }

    fn opt_doc(&self, i: &'a str) -> Res<'a, Option<String>> {
        let j = self.ws(i)?;
        if j.starts_with('"') {
            let (rest, s) = self.string(j)?;
            Ok((rest, Some(s)))
        } else {
            Ok((i, None))
        }
    }

    // ------------------------------------------------------------ statements

    /// Items until `}` (in a block) or the end of the file, with error recovery.
    fn items(&mut self, mut i: &'a str, top: bool) -> (&'a str, Vec<Item>) {
        let mut items = Vec::new();
        loop {
            i = match self.ws(i) {
                Ok(r) => r,
                Err(e) => {
                    let d = self.to_diag(e);
                    self.diags.push(d);
                    return ("", items);
                }
            };
            if self.aborted || i.is_empty() || (!top && i.starts_with('}')) {
                return (i, items);
            }
            match self.item(i) {
                Ok((rest, item)) => {
                    items.push(item);
                    i = rest;
                }
                Err(e) => {
                    let fatal = e.code == codes::TOO_DEEP;
                    let at = e.start;
                    let d = self.to_diag(e);
                    self.diags.push(d);
                    if fatal {
                        self.aborted = true;
                        return ("", items);
                    }
                    let item_start = self.off(i);
                    i = self.resync(&self.src[at.max(item_start)..], at > item_start);
                }
            }
        }
    }

    /// Skips to the next line that starts with a keyword or `}`.
    fn resync(&self, i: &'a str, may_stay: bool) -> &'a str {
        // An error right at a keyword that starts a line: resume there.
        let at = self.off(i);
        let line_start = self.src[..at].rfind('\n').map_or(0, |k| k + 1);
        if may_stay
            && self.src[line_start..at].trim().is_empty()
            && KEYWORDS.contains(&Self::peek_word(i))
        {
            return i;
        }
        let mut i = match i.find('\n') {
            Some(k) => &i[k + 1..],
            None => return "",
        };
        loop {
            let t = Self::hs(i);
            let w = Self::peek_word(t);
            if t.is_empty()
                || t.starts_with('}')
                || KEYWORDS.contains(&w)
                || ELEMENT_WORDS.contains(&w)
            {
                return t;
            }
            i = match t.find('\n') {
                Some(k) => &t[k + 1..],
                None => return "",
            };
        }
    }

    fn enter(&mut self, i: &str) -> Result<(), PErr> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            let start = self.off(i);
            return Err(PErr {
                code: codes::TOO_DEEP,
                start,
                end: start + 1,
                message: format!("nesting deeper than {MAX_DEPTH} levels"),
                label: "too deep".into(),
                hint: Some("split the expression using `param` declarations".into()),
            });
        }
        Ok(())
    }

    /// Counts one more operator on the current path (see [`MAX_CHAIN`]).
    fn link(&mut self, i: &str) -> Result<(), PErr> {
        self.chain += 1;
        if self.chain > MAX_CHAIN {
            let start = self.off(i);
            return Err(PErr {
                code: codes::TOO_DEEP,
                start,
                end: start + 1,
                message: format!("an expression chains more than {MAX_CHAIN} operators"),
                label: "too long".into(),
                hint: Some(
                    "split the expression using `param` declarations, or add terms with `sum(i in a:b, ...)`"
                        .into(),
                ),
            });
        }
        Ok(())
    }

    /// Runs `f` and restores the operator count of the current path afterwards.
    fn chained<T>(&mut self, f: impl FnOnce(&mut Self) -> Res<'a, T>) -> Res<'a, T> {
        let saved = self.chain;
        let r = f(self);
        self.chain = saved;
        r
    }

    fn block(&mut self, i: &'a str, open_start: usize) -> Res<'a, Vec<Item>> {
        let i = self.punct(i, '{', "`{`")?;
        self.enter(i)?;
        let (rest, items) = self.items(i, false);
        self.depth -= 1;
        if self.aborted {
            return Ok(("", items));
        }
        match rest.strip_prefix('}') {
            Some(r) => Ok((r, items)),
            None => {
                let line = self.span(open_start, open_start).line;
                let mut e = self.expected(rest, "`}`");
                e.message = format!(
                    "{} (the block opened at line {line} is not closed)",
                    e.message
                );
                Err(e)
            }
        }
    }

    fn decl_name(&mut self, i: &'a str) -> Res<'a, DeclName> {
        let (i, name) = self.ident(self.ws(i)?, "a name")?;
        let j = Self::hs(i);
        if let Some(j) = j.strip_prefix('[') {
            let (j, index) = self.expr(j)?;
            let j = self.punct(j, ']', "`]`")?;
            return Ok((
                j,
                DeclName {
                    name,
                    index: Some(index),
                },
            ));
        }
        Ok((i, DeclName { name, index: None }))
    }

    fn args(&mut self, i: &'a str) -> Res<'a, Vec<Arg>> {
        let mut i = self.punct(i, '(', "`(`")?;
        let mut args = Vec::new();
        loop {
            i = self.ws(i)?;
            if let Some(r) = i.strip_prefix(')') {
                return Ok((r, args));
            }
            let (j, name) = self.ident(i, "an attribute name or `)`")?;
            let j = self.punct(j, '=', "`=` after the attribute name")?;
            let (j, value) = self.expr(j)?;
            args.push(Arg { name, value });
            let j = self.ws(j)?;
            if let Some(r) = j.strip_prefix(',') {
                i = r;
            } else if j.starts_with(')') {
                i = j;
            } else {
                return Err(self.expected(j, "`,` or `)`"));
            }
        }
    }

    fn item(&mut self, i: &'a str) -> Res<'a, Item> {
        let start = self.off(i);
        let word = Self::peek_word(i);
        let after = &i[word.len()..];
        let (rest, kind) = match word {
            "import" => {
                let j = self.ws(after)?;
                let ps = self.off(j);
                let (j, path) = self.string(j).map_err(|e| {
                    if e.code == codes::SYNTAX {
                        self.expected(j, "a file name in quotes")
                    } else {
                        e
                    }
                })?;
                let path_span = self.span_from(ps, j);
                (j, ItemKind::Import { path, path_span })
            }
            "model" => {
                let (j, name) = self.ident(self.ws(after)?, "a model name")?;
                let (j, doc) = self.opt_doc(j)?;
                let (j, body) = self.block(j, start)?;
                (j, ItemKind::Model { name, doc, body })
            }
            "element" => {
                let (j, name) = self.ident(self.ws(after)?, "an element name")?;
                let (j, doc) = self.opt_doc(j)?;
                let (j, body) = self.block(j, start)?;
                (j, ItemKind::Element { name, doc, body })
            }
            "port" => {
                let (j, name) = self.ident(self.ws(after)?, "a port name")?;
                let k = self.ws(j)?;
                let (j, value) = match k.strip_prefix('=') {
                    Some(k) => {
                        let (k, e) = self.expr(k)?;
                        (k, Some(e))
                    }
                    None => (j, None),
                };
                let (j, doc) = self.opt_doc(j)?;
                (j, ItemKind::Port { name, value, doc })
            }
            "potential" | "dissipation" | "force" => self.physics(word, after)?,
            "param" => {
                let (j, name) = self.ident(self.ws(after)?, "a parameter name")?;
                let k = self.ws(j)?;
                let (j, value) = match k.strip_prefix('=') {
                    Some(k) => {
                        let (k, e) = self.expr(k)?;
                        (k, Some(e))
                    }
                    None => (j, None),
                };
                let (j, doc) = self.opt_doc(j)?;
                (j, ItemKind::Param { name, value, doc })
            }
            "frame" | "body" | "bearing" | "mesh" | "load" | "joint" => {
                self.component(word, after)?
            }
            "part" => {
                let (j, name) = self.decl_name(after)?;
                let j = self.punct(j, '=', "`=`")?;
                let (j, model) = self.ident(self.ws(j)?, "a model name")?;
                let (j, args) = self.args(j)?;
                let (j, doc) = self.opt_doc(j)?;
                (
                    j,
                    ItemKind::Part {
                        name,
                        model,
                        args,
                        doc,
                    },
                )
            }
            "output" => {
                let (j, name) = self.decl_name(after)?;
                let j = self.punct(j, '=', "`=`")?;
                let (j, value) = self.expr(j)?;
                let primary = self.keyword(self.ws(j)?, "primary");
                let (j, doc) = self.opt_doc(primary.unwrap_or(j))?;
                let primary = primary.is_some();
                (
                    j,
                    ItemKind::Output {
                        name,
                        value,
                        primary,
                        doc,
                    },
                )
            }
            "for" => self.for_loop(after, start)?,
            "case" | "default" => self.case(word, after)?,
            "simulation" => {
                let (j, args) = self.args(after)?;
                (j, ItemKind::Simulation { args })
            }
            _ => return Err(self.unknown_statement(i)),
        };
        Ok((
            rest,
            Item {
                kind,
                span: self.span_from(start, rest),
            },
        ))
    }

    /// `frame|body|bearing|mesh|load|joint name(args) "doc"`, after the keyword.
    fn component(&mut self, word: &str, after: &'a str) -> Res<'a, ItemKind> {
        let kind = match word {
            "frame" => CompKind::Frame,
            "body" => CompKind::Body,
            "bearing" => CompKind::Bearing,
            "mesh" => CompKind::Mesh,
            "load" => CompKind::Load,
            _ => CompKind::Joint,
        };
        let (j, name) = self.decl_name(after)?;
        let (j, args) = self.args(j)?;
        let (j, doc) = self.opt_doc(j)?;
        Ok((
            j,
            ItemKind::Component {
                kind,
                name,
                args,
                doc,
            },
        ))
    }

    /// `potential = e`, `dissipation = e`, `force x(a) = e` (element bodies), after the
    /// keyword.
    fn physics(&mut self, word: &str, after: &'a str) -> Res<'a, ItemKind> {
        let kind = match word {
            "potential" => PhysicsKind::Potential,
            "dissipation" => PhysicsKind::Dissipation,
            _ => PhysicsKind::Force,
        };
        let (j, target) = if kind == PhysicsKind::Force {
            let (j, t) = self.expr(after)?;
            (j, Some(t))
        } else {
            (after, None)
        };
        let j = self.punct(j, '=', "`=`")?;
        let (j, value) = self.expr(j)?;
        let (j, doc) = self.opt_doc(j)?;
        Ok((
            j,
            ItemKind::Physics {
                kind,
                target,
                value,
                doc,
            },
        ))
    }

    /// `for var in a:b { ... }`, after the keyword.
    fn for_loop(&mut self, after: &'a str, start: usize) -> Res<'a, ItemKind> {
        let (j, var) = self.ident(self.ws(after)?, "a loop variable")?;
        let j = self.ws(j)?;
        let j = self
            .keyword(j, "in")
            .ok_or_else(|| self.expected(j, "`in`"))?;
        let (j, from) = self.expr(j)?;
        let j = self.punct(j, ':', "`:` between the first and last value")?;
        let (j, to) = self.expr(j)?;
        let (j, body) = self.block(j, start)?;
        Ok((
            j,
            ItemKind::For {
                var,
                from,
                to,
                body,
            },
        ))
    }

    /// `default? case name "doc" { ... }`, after the first keyword.
    fn case(&mut self, word: &str, after: &'a str) -> Res<'a, ItemKind> {
        let (j, default) = if word == "default" {
            let j = self.ws(after)?;
            let j = self
                .keyword(j, "case")
                .ok_or_else(|| self.expected(j, "`case` after `default`"))?;
            (j, true)
        } else {
            (after, false)
        };
        let (j, name) = self.case_name(self.ws(j)?)?;
        let (j, doc) = self.opt_doc(j)?;
        let (j, sets) = self.case_body(j)?;
        Ok((
            j,
            ItemKind::Case {
                name,
                default,
                doc,
                sets,
            },
        ))
    }

    /// The error for a line that starts with no statement keyword.
    fn unknown_statement(&self, i: &'a str) -> PErr {
        let mut e = self.expected(i, "a declaration");
        e.hint = Some(format!(
            "declarations start with one of: {}",
            KEYWORDS.join(", ")
        ));
        if Self::peek_word(i).is_empty() {
            return e;
        }
        let w = Self::peek_word(i);
        if let Some(h) = super::diag::did_you_mean(w, KEYWORDS.iter().copied()) {
            e.hint = Some(h);
        }
        e
    }

    fn case_name(&self, i: &'a str) -> Res<'a, Ident> {
        let start = self.off(i);
        if i.starts_with('"') {
            let (j, s) = self.string(i)?;
            return Ok((
                j,
                Ident {
                    name: s,
                    span: self.span_from(start, j),
                },
            ));
        }
        let (j, w) = take_while1::<_, _, ()>(is_ident_char)(i)
            .map_err(|_| self.expected(i, "a case name"))?;
        Ok((
            j,
            Ident {
                name: w.to_string(),
                span: self.span_from(start, j),
            },
        ))
    }

    fn case_body(&mut self, i: &'a str) -> Res<'a, Vec<SetEntry>> {
        let mut i = self.punct(i, '{', "`{`")?;
        let mut sets = Vec::new();
        loop {
            i = self.ws(i)?;
            if let Some(r) = i.strip_prefix('}') {
                return Ok((r, sets));
            }
            let (j, e) = self.set_entry(i)?;
            sets.push(e);
            i = self.ws(j)?;
            if let Some(r) = i.strip_prefix([',', ';']) {
                i = r;
            }
        }
    }

    /// `a.b[2].c = expr`.
    fn set_entry(&mut self, i: &'a str) -> Res<'a, SetEntry> {
        let i = self.ws(i)?;
        let start = self.off(i);
        let mut path = String::new();
        let mut j = i;
        loop {
            let (k, id) = self.ident(j, "a parameter path")?;
            path.push_str(&id.name);
            j = k;
            if let Some(k) = j.strip_prefix('[') {
                let (k, digits) = take_while1::<_, _, ()>(|c: char| c.is_ascii_digit())(k)
                    .map_err(|_| self.expected(k, "an integer index"))?;
                let k = k.strip_prefix(']').ok_or_else(|| self.expected(k, "`]`"))?;
                path.push_str(&format!("[{}]", digits.trim_start_matches('0').max("0")));
                j = k;
            }
            match j.strip_prefix('.') {
                Some(k) => {
                    path.push('.');
                    j = k;
                }
                None => break,
            }
        }
        let path_span = self.span_from(start, j);
        let j = self.punct(j, '=', "`=`")?;
        let (j, value) = self.expr(j)?;
        Ok((
            j,
            SetEntry {
                path,
                path_span,
                value,
            },
        ))
    }

    // ------------------------------------------------------------ expressions

    fn expr(&mut self, i: &'a str) -> Res<'a, Expr> {
        self.chained(|p| p.sum_chain(i))
    }

    fn sum_chain(&mut self, i: &'a str) -> Res<'a, Expr> {
        let i = self.ws(i)?;
        let start = self.off(i);
        let (mut i, mut lhs) = self.unary(i)?;
        loop {
            let j = self.ws(i)?;
            let (op, rest) = match j.chars().next() {
                Some('+') => (BinOp::Add, &j[1..]),
                Some('-') => (BinOp::Sub, &j[1..]),
                Some('*') => (BinOp::Mul, &j[1..]),
                Some('/') if !j.starts_with("//") && !j.starts_with("/*") => (BinOp::Div, &j[1..]),
                _ => return Ok((i, lhs)),
            };
            self.link(j)?;
            // Multiplicative operators bind tighter: gather a product first.
            if matches!(op, BinOp::Add | BinOp::Sub) {
                let (k, rhs) = self.product(rest)?;
                lhs = self.bin(op, lhs, rhs, start, k);
                i = k;
            } else {
                let (k, rhs) = self.unary(self.ws(rest)?)?;
                lhs = self.bin(op, lhs, rhs, start, k);
                i = k;
            }
        }
    }

    fn product(&mut self, i: &'a str) -> Res<'a, Expr> {
        self.chained(|p| p.product_chain(i))
    }

    fn product_chain(&mut self, i: &'a str) -> Res<'a, Expr> {
        let i = self.ws(i)?;
        let start = self.off(i);
        let (mut i, mut lhs) = self.unary(i)?;
        loop {
            let j = self.ws(i)?;
            let (op, rest) = match j.chars().next() {
                Some('*') => (BinOp::Mul, &j[1..]),
                Some('/') if !j.starts_with("//") && !j.starts_with("/*") => (BinOp::Div, &j[1..]),
                _ => return Ok((i, lhs)),
            };
            self.link(j)?;
            let (k, rhs) = self.unary(self.ws(rest)?)?;
            lhs = self.bin(op, lhs, rhs, start, k);
            i = k;
        }
    }

    fn bin(&self, op: BinOp, a: Expr, b: Expr, start: usize, rest: &str) -> Expr {
        Expr {
            kind: ExprKind::Binary(op, Box::new(a), Box::new(b)),
            span: self.span_from(start, rest),
        }
    }

    fn unary(&mut self, i: &'a str) -> Res<'a, Expr> {
        self.enter(i)?;
        let r = self.unary_inner(i);
        self.depth -= 1;
        r
    }

    fn unary_inner(&mut self, i: &'a str) -> Res<'a, Expr> {
        let start = self.off(i);
        if let Some(j) = i.strip_prefix('-') {
            let (j, e) = self.unary(self.ws(j)?)?;
            let span = self.span_from(start, j);
            return Ok((
                j,
                Expr {
                    kind: ExprKind::Neg(Box::new(e)),
                    span,
                },
            ));
        }
        if let Some(j) = i.strip_prefix('+') {
            return self.unary(self.ws(j)?);
        }
        let (i, base) = self.postfix(i)?;
        let j = self.ws(i)?;
        if let Some(j) = j.strip_prefix('^') {
            let (j, exp) = self.unary(self.ws(j)?)?;
            let span = self.span_from(start, j);
            return Ok((
                j,
                Expr {
                    kind: ExprKind::Binary(BinOp::Pow, Box::new(base), Box::new(exp)),
                    span,
                },
            ));
        }
        Ok((i, base))
    }

    fn postfix(&mut self, i: &'a str) -> Res<'a, Expr> {
        self.chained(|p| p.postfix_chain(i))
    }

    fn postfix_chain(&mut self, i: &'a str) -> Res<'a, Expr> {
        let start = self.off(i);
        let (mut i, mut e) = self.primary(i)?;
        loop {
            let j = Self::hs(i);
            if j.starts_with(['[', '.']) {
                self.link(j)?;
            }
            if let Some(k) = j.strip_prefix('[') {
                let (k, idx) = self.expr(k)?;
                let k = self.punct(k, ']', "`]`")?;
                e = Expr {
                    kind: ExprKind::Index(Box::new(e), Box::new(idx)),
                    span: self.span_from(start, k),
                };
                i = k;
            } else if let Some(k) = j.strip_prefix('.') {
                let (k, f) = self.ident(k, "a name after `.`")?;
                e = Expr {
                    kind: ExprKind::Field(Box::new(e), f),
                    span: self.span_from(start, k),
                };
                i = k;
            } else {
                return Ok((i, e));
            }
        }
    }

    fn primary(&mut self, i: &'a str) -> Res<'a, Expr> {
        let start = self.off(i);
        let c = i.chars().next();
        let digit_start = c.is_some_and(|c| c.is_ascii_digit())
            || (c == Some('.') && i[1..].starts_with(|c: char| c.is_ascii_digit()));
        if digit_start {
            let (j, text) =
                recognize_float::<_, ()>(i).map_err(|_| self.expected(i, "a number"))?;
            let v: f64 = text.parse().map_err(|_| self.expected(i, "a number"))?;
            let (j, unit) = self.opt_unit(j)?;
            let span = self.span_from(start, j);
            return Ok((
                j,
                Expr {
                    kind: ExprKind::Number(v, unit),
                    span,
                },
            ));
        }
        if c == Some('"') {
            let (j, s) = self.string(i)?;
            return Ok((
                j,
                Expr {
                    kind: ExprKind::Str(s),
                    span: self.span_from(start, j),
                },
            ));
        }
        if let Some(j) = i.strip_prefix('(') {
            let (j, mut e) = self.expr(j)?;
            let j = self.punct(j, ')', "`)`")?;
            e.span = self.span_from(start, j);
            return Ok((j, e));
        }
        if let Some(mut j) = i.strip_prefix('[') {
            let mut items = Vec::new();
            loop {
                j = self.ws(j)?;
                if let Some(r) = j.strip_prefix(']') {
                    j = r;
                    break;
                }
                let (k, e) = self.expr(j)?;
                items.push(e);
                let k = self.ws(k)?;
                if let Some(r) = k.strip_prefix(',') {
                    j = r;
                } else if k.starts_with(']') {
                    j = k;
                } else {
                    return Err(self.expected(k, "`,` or `]`"));
                }
            }
            let (j, unit) = self.opt_unit(j)?;
            return Ok((
                j,
                Expr {
                    kind: ExprKind::List(items, unit),
                    span: self.span_from(start, j),
                },
            ));
        }
        if c.is_some_and(is_ident_start) {
            if KEYWORDS.contains(&Self::peek_word(i)) {
                return Err(self.expected(i, "a value"));
            }
            let (j, id) = self.ident(i, "a name")?;
            let k = Self::hs(j);
            if let Some(k) = k.strip_prefix('(') {
                let (k, args) = self.call_args(k)?;
                return Ok((
                    k,
                    Expr {
                        kind: ExprKind::Call(id, args),
                        span: self.span_from(start, k),
                    },
                ));
            }
            return Ok((
                j,
                Expr {
                    kind: ExprKind::Name(id.name),
                    span: id.span,
                },
            ));
        }
        Err(self.expected(i, "a value"))
    }

    fn call_args(&mut self, mut i: &'a str) -> Res<'a, Vec<CallArg>> {
        let mut args = Vec::new();
        loop {
            i = self.ws(i)?;
            if let Some(r) = i.strip_prefix(')') {
                return Ok((r, args));
            }
            let (j, arg) = self.call_arg(i)?;
            args.push(arg);
            let j = self.ws(j)?;
            if let Some(r) = j.strip_prefix(',') {
                i = r;
            } else if j.starts_with(')') {
                i = j;
            } else {
                return Err(self.expected(j, "`,` or `)`"));
            }
        }
    }

    fn call_arg(&mut self, i: &'a str) -> Res<'a, CallArg> {
        if let Ok((j, id)) = self.ident(i, "") {
            let k = self.ws(j)?;
            if let Some(k) = k.strip_prefix('=') {
                let (k, value) = self.expr(k)?;
                return Ok((k, CallArg::Named(Arg { name: id, value })));
            }
            if let Some(k) = self.keyword(k, "in") {
                let (k, from) = self.expr(k)?;
                let k = self.punct(k, ':', "`:` between the first and last value")?;
                let (k, to) = self.expr(k)?;
                return Ok((k, CallArg::Range(id, from, to)));
            }
        }
        let (j, e) = self.expr(i)?;
        Ok((j, CallArg::Pos(e)))
    }

    /// A unit right after a number or list, on the same line: `mm`, `N/m`, `N*s/m`,
    /// `kg*m^2`. Unit operators take no spaces around them.
    fn opt_unit(&mut self, i: &'a str) -> Res<'a, Option<UnitSpec>> {
        let j = Self::hs(i);
        let w = Self::peek_word(j);
        if w.is_empty() || !j.starts_with(is_ident_start) || KEYWORDS.contains(&w) {
            return Ok((i, None));
        }
        let start = self.off(j);
        let mut factor = 1.0;
        let mut dim = units::Dim::NONE;
        let mut k = j;
        let mut divide = false;
        loop {
            let (r, id) = self.ident(k, "a unit")?;
            let (f, d) = match units::lookup(&id.name) {
                Some(u) => u,
                None => {
                    let mut e = PErr {
                        code: codes::UNKNOWN_UNIT,
                        start: self.off(k),
                        end: self.off(r),
                        message: format!("unknown unit `{}`", id.name),
                        label: "not a unit".into(),
                        hint: None,
                    };
                    let number = self.src[..start].trim_end();
                    let number = &number[number
                        .rfind(|c: char| c.is_whitespace() || c == '=' || c == '(')
                        .map_or(0, |k| k + 1)..];
                    let multiply = format!(
                        "a unit follows a number; to multiply by a parameter write `{number} * {}`",
                        id.name
                    );
                    e.hint = Some(match super::diag::did_you_mean(&id.name, units::names()) {
                        Some(d) if id.name.len() >= 3 => d,
                        _ => multiply,
                    });
                    return Err(e);
                }
            };
            let (r, pow) = match r.strip_prefix('^') {
                Some(r) => {
                    let neg = r.starts_with('-');
                    let r2 = r.trim_start_matches('-');
                    let (r3, digits) = take_while1::<_, _, ()>(|c: char| c.is_ascii_digit())(r2)
                        .map_err(|_| self.expected(r2, "an integer power"))?;
                    let n: i32 = digits.parse().unwrap_or(1).min(16);
                    (r3, if neg { -n } else { n })
                }
                None => (r, 1),
            };
            let pow = if divide { -pow } else { pow };
            factor *= f.powi(pow);
            dim = dim.times(d.powi(pow).unwrap_or(units::Dim::NONE));
            k = r;
            match k.chars().next() {
                Some('*') if k[1..].starts_with(is_ident_start) => {
                    divide = false;
                    k = &k[1..];
                }
                Some('/') if k[1..].starts_with(is_ident_start) => {
                    divide = true;
                    k = &k[1..];
                }
                _ => break,
            }
        }
        let text = self.src[start..self.off(k)].to_string();
        Ok((k, Some(UnitSpec { text, factor, dim })))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> (File, Vec<Diagnostic>) {
        parse_file(&SourceFile::new("t.gear", text.to_string()), 0)
    }

    #[test]
    fn parses_units_precedence_and_spans() {
        let (f, errs) = parse("param k = 1e8 N/m * 2 mm + 3 N \"doc\"\n");
        assert!(errs.is_empty(), "{errs:?}");
        let ItemKind::Param {
            value: Some(e),
            doc,
            ..
        } = &f.items[0].kind
        else {
            panic!()
        };
        assert_eq!(doc.as_deref(), Some("doc"));
        let ExprKind::Binary(BinOp::Add, lhs, _) = &e.kind else {
            panic!("{e:?}")
        };
        let ExprKind::Binary(BinOp::Mul, a, _) = &lhs.kind else {
            panic!()
        };
        let ExprKind::Number(v, Some(u)) = &a.kind else {
            panic!()
        };
        assert_eq!(
            (*v, u.text.as_str(), u.dim),
            (1e8, "N/m", units::Dim::STIFFNESS)
        );
        assert_eq!((e.span.line, e.span.col, e.span.start), (1, 11, 10));
    }

    #[test]
    fn recovers_and_reports_several_errors() {
        let (f, errs) = parse("param a = \nbody b(mass = 1 kg\nparam c = 2\nwhat\nparam d = 3\n");
        assert_eq!(errs.len(), 3, "{errs:?}");
        let names: Vec<_> = f
            .items
            .iter()
            .filter_map(|i| match &i.kind {
                ItemKind::Param { name, .. } => Some(name.name.as_str()),
                _ => None,
            })
            .collect();
        assert_eq!(names, ["c", "d"]);
    }

    #[test]
    fn power_is_right_associative_and_binds_tighter_than_minus() {
        let (f, errs) = parse("param a = -2^3^2\n");
        assert!(errs.is_empty());
        let ItemKind::Param { value: Some(e), .. } = &f.items[0].kind else {
            panic!()
        };
        let ExprKind::Neg(inner) = &e.kind else {
            panic!("{e:?}")
        };
        let ExprKind::Binary(BinOp::Pow, _, rhs) = &inner.kind else {
            panic!()
        };
        assert!(matches!(rhs.kind, ExprKind::Binary(BinOp::Pow, ..)));
    }
}
