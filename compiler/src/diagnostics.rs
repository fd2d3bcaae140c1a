//! Source files, spans and the front end's one error type.
//!
//! Every error the front end (and the plan reader) reports is an [`Error`]: a typed
//! [`ErrorKind`] that tests match on, the source file it was found in and the byte span of the
//! offending text. [`Error`] implements [`miette::Diagnostic`], so the binary renders it like
//! rustc does (file:line:col, the source line, a caret under the text, what was expected).
//!
//! Rationale: the library never formats diagnostics itself; it keeps spans from the parser
//! onward and leaves rendering to the edge.

use std::fmt;
use std::sync::Arc;

/// A named source text (a PDDL or plan file).
#[derive(Debug)]
pub struct Source {
    name: String,
    text: String,
}

impl Source {
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> Arc<Source> {
        Arc::new(Source {
            name: name.into(),
            text: text.into(),
        })
    }

    /// Decodes raw bytes; invalid UTF-8 is an error pointing at the first bad byte.
    pub fn from_bytes(name: impl Into<String>, bytes: Vec<u8>) -> Result<Arc<Source>, Error> {
        let name = name.into();
        match String::from_utf8(bytes) {
            Ok(text) => Ok(Source::new(name, text)),
            Err(err) => {
                let offset = err.utf8_error().valid_up_to();
                let text = String::from_utf8_lossy(err.as_bytes()).into_owned();
                let lossy_offset = String::from_utf8_lossy(&err.as_bytes()[..offset]).len();
                let source = Source::new(name, text);
                Err(Error::new(
                    ErrorKind::NotUtf8 { offset },
                    source,
                    Span::new(lossy_offset, lossy_offset + 1),
                    "this byte is not UTF-8",
                ))
            }
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn text(&self) -> &str {
        &self.text
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn location(&self, offset: usize) -> Location {
        let offset = offset.min(self.text.len());
        let before = &self.text.as_bytes()[..offset];
        let line_start = before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1);
        let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
        let col = 1 + String::from_utf8_lossy(&before[line_start..])
            .chars()
            .count();
        Location { line, col }
    }
}

/// A byte range in a [`Source`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(start: usize, end: usize) -> Span {
        Span {
            start,
            end: end.max(start),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
    pub col: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}

/// What went wrong. The `Display` text is the headline of the diagnostic.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ErrorKind {
    #[error("the file is not valid UTF-8 (first bad byte at offset {offset})")]
    NotUtf8 { offset: usize },
    #[error("parentheses nest deeper than {limit} levels")]
    TooDeep { limit: usize },
    #[error("syntax error: expected {expected}")]
    Syntax { expected: String },
    #[error("unsupported PDDL feature: {feature}")]
    Unsupported { feature: String },
    #[error("unknown requirement `{name}`")]
    UnknownRequirement { name: String },
    #[error("unknown section `{name}`")]
    UnknownSection { name: String },
    #[error("unknown type `{name}`")]
    UnknownType { name: String },
    #[error("the type hierarchy has a cycle through `{name}`")]
    CyclicType { name: String },
    #[error("unknown predicate `{name}`")]
    UnknownPredicate { name: String },
    #[error("unknown object or constant `{name}`")]
    UnknownObject { name: String },
    #[error("undeclared variable `?{name}`")]
    UndeclaredVariable { name: String },
    #[error("unknown action `{name}`")]
    UnknownAction { name: String },
    #[error("`{name}` takes {expected} argument{} but is given {found}", if *.expected == 1 { "" } else { "s" })]
    WrongArity {
        name: String,
        expected: usize,
        found: usize,
    },
    #[error("{what} has type {found}, but {expected} is expected here")]
    WrongType {
        what: String,
        found: String,
        expected: String,
    },
    #[error("duplicate {what} `{name}`")]
    Duplicate { what: &'static str, name: String },
    #[error("the problem is for domain `{found}`, but the domain file defines `{expected}`")]
    DomainMismatch { expected: String, found: String },
    #[error("{message}")]
    Malformed { message: String },
}

impl ErrorKind {
    /// A stable machine-readable code, shown by the renderer (e.g. `gasp::unknown_predicate`).
    pub fn code(&self) -> &'static str {
        match self {
            ErrorKind::NotUtf8 { .. } => "gasp::not_utf8",
            ErrorKind::TooDeep { .. } => "gasp::too_deep",
            ErrorKind::Syntax { .. } => "gasp::syntax",
            ErrorKind::Unsupported { .. } => "gasp::unsupported",
            ErrorKind::UnknownRequirement { .. } => "gasp::unknown_requirement",
            ErrorKind::UnknownSection { .. } => "gasp::unknown_section",
            ErrorKind::UnknownType { .. } => "gasp::unknown_type",
            ErrorKind::CyclicType { .. } => "gasp::cyclic_type",
            ErrorKind::UnknownPredicate { .. } => "gasp::unknown_predicate",
            ErrorKind::UnknownObject { .. } => "gasp::unknown_object",
            ErrorKind::UndeclaredVariable { .. } => "gasp::undeclared_variable",
            ErrorKind::UnknownAction { .. } => "gasp::unknown_action",
            ErrorKind::WrongArity { .. } => "gasp::wrong_arity",
            ErrorKind::WrongType { .. } => "gasp::wrong_type",
            ErrorKind::Duplicate { .. } => "gasp::duplicate",
            ErrorKind::DomainMismatch { .. } => "gasp::domain_mismatch",
            ErrorKind::Malformed { .. } => "gasp::malformed",
        }
    }
}

/// A front-end error: what, where, and a label for the offending text.
#[derive(Debug, Clone)]
pub struct Error {
    pub kind: ErrorKind,
    pub source: Arc<Source>,
    pub span: Span,
    pub label: String,
    pub help: Option<String>,
}

impl Error {
    pub fn new(
        kind: ErrorKind,
        source: Arc<Source>,
        span: Span,
        label: impl Into<String>,
    ) -> Error {
        Error {
            kind,
            source,
            span,
            label: label.into(),
            help: None,
        }
    }

    pub fn with_help(mut self, help: impl Into<String>) -> Error {
        self.help = Some(help.into());
        self
    }

    pub fn location(&self) -> Location {
        self.source.location(self.span.start)
    }

    /// The offending text (may be empty at end of file).
    pub fn snippet(&self) -> &str {
        let text = self.source.text();
        let end = self.span.end.min(text.len());
        let start = self.span.start.min(end);
        text.get(start..end).unwrap_or("")
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.kind.fmt(f)
    }
}

impl std::error::Error for Error {}

/// Longest excerpt a diagnostic shows; longer lines are cut around the labelled text.
const MAX_EXCERPT: usize = 240;

impl Source {
    /// At most [`MAX_EXCERPT`] bytes of the line holding `span`, around its start.
    fn excerpt(&self, span: &miette::SourceSpan) -> Box<dyn miette::SpanContents<'_> + '_> {
        let text = self.text.as_str();
        let floor = |mut i: usize| {
            while !text.is_char_boundary(i) {
                i -= 1;
            }
            i
        };
        let offset = span.offset().min(text.len());
        let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
        let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
        let start = floor(offset.saturating_sub(MAX_EXCERPT / 2).max(line_start));
        let end = floor((start + MAX_EXCERPT).min(line_end).max(offset));
        let location = self.location(start);
        Box::new(miette::MietteSpanContents::new_named(
            self.name.clone(),
            &text.as_bytes()[start..end],
            miette::SourceSpan::new(start.into(), end - start),
            location.line - 1,
            location.col - 1,
            1,
        ))
    }
}

impl miette::SourceCode for Source {
    fn read_span<'a>(
        &'a self,
        span: &miette::SourceSpan,
        context_lines_before: usize,
        context_lines_after: usize,
    ) -> Result<Box<dyn miette::SpanContents<'a> + 'a>, miette::MietteError> {
        let contents = self
            .text
            .read_span(span, context_lines_before, context_lines_after)?;
        if contents.data().len() > MAX_EXCERPT {
            return Ok(self.excerpt(span));
        }
        Ok(Box::new(miette::MietteSpanContents::new_named(
            self.name.clone(),
            contents.data(),
            *contents.span(),
            contents.line(),
            contents.column(),
            contents.line_count(),
        )))
    }
}

impl miette::Diagnostic for Error {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(self.kind.code()))
    }

    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.help
            .as_ref()
            .map(|h| Box::new(h) as Box<dyn fmt::Display>)
    }

    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        Some(&*self.source)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        let len = self.span.end.saturating_sub(self.span.start);
        let label = miette::LabeledSpan::new_with_span(
            Some(self.label.clone()),
            miette::SourceSpan::new(self.span.start.into(), len),
        );
        Some(Box::new(std::iter::once(label)))
    }
}
