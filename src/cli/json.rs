//! `--json` on the command line: one `gearc/1` document on stdout (docs/json.md), and
//! with it every failure as an error document on stdout too (the human message still
//! goes to stderr), the exit code unchanged.

use super::{emit, emit_then, Outcome};
use crate::lang::Located;
use crate::output::json::{document, error_document};
use serde_json::Value;

/// A failure with no place in a model file: `code` names its kind (`arguments`,
/// `settings`, `output`, `simulation`, ...).
pub fn plain(code: &str, message: impl Into<String>) -> Located {
    Located {
        code: code.to_string(),
        message: message.into(),
        file: None,
        line: None,
        column: None,
    }
}

/// How a command reports: text for people, or `--json` documents for tools.
#[derive(Clone, Copy, Debug)]
pub struct Reporter {
    /// Whether `--json` was given.
    pub json: bool,
}

impl Reporter {
    /// Reports a failure: `text` (the message for people, printed as is) on stderr and,
    /// with `--json`, `error` as an error document on stdout; returns `outcome`.
    pub fn fail(&self, error: &Located, text: &str, outcome: Outcome) -> Outcome {
        eprint!("{text}");
        if !text.ends_with('\n') {
            eprintln!();
        }
        if self.json {
            let doc = error_document(
                &error.code,
                &error.message,
                error.file.as_deref(),
                error.line,
                error.column,
            );
            if let Err(o) = emit(&format!("{doc}\n")) {
                return o;
            }
        }
        outcome
    }

    /// [`Reporter::fail`] for a message without a place: printed as `error: message`.
    pub fn fail_plain(&self, code: &str, message: &str, outcome: Outcome) -> Outcome {
        self.fail(
            &plain(code, message),
            &format!("error: {message}\n"),
            outcome,
        )
    }

    /// A pipeline error (rendered diagnostics on stderr): exit 1, or 3 when the samples
    /// of a streamed run could not be written.
    pub fn fail_pipeline(&self, e: &crate::pipeline::PipelineError) -> Outcome {
        let outcome = match e {
            crate::pipeline::PipelineError::Spool(_) => Outcome::OutputFailed,
            _ => Outcome::UserError,
        };
        self.fail(&e.located(), &e.to_string(), outcome)
    }

    /// Prints `command`'s document made of `fields` and returns `then`.
    pub fn success(command: &str, fields: Value, then: Outcome) -> Outcome {
        emit_then(&format!("{}\n", document(command, fields)), then)
    }
}
