//! Source files, spans and the front end's one error type.
//!
//! Every error the front end (and the plan reader) reports is an [`Error`]: a typed
//! [`ErrorKind`] that tests match on, the source file it was found in and the byte span of the
//! offending text. [`Error`] implements [`miette::Diagnostic`], so the binary renders it like
//! rustc does (file:line:col, the source line, a caret under the text, what was expected).
//!
//! Rationale: the library never formats diagnostics itself; it keeps spans from the parser
//! onward and leaves rendering to the edge.

use std::fmt::{self, Write as _};
use std::sync::Arc;

/// A named source text (a PDDL or plan file).
///
/// A lone CR (a classic Mac line end) is read as a line feed: byte offsets stay those of the
/// file, and the parser, [`Source::location`] and the rendered snippet count the same lines.
#[derive(Debug)]
pub struct Source {
    name: String,
    text: String,
    /// The text as snippets show it ([`printable`]), made on the first error.
    shown: std::sync::OnceLock<String>,
}

/// The UTF-8 byte order mark, skipped at the start of a file.
const BOM: &[u8] = b"\xEF\xBB\xBF";

impl Source {
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> Arc<Source> {
        Arc::new(Source {
            name: name.into(),
            text: lone_cr_to_lf(text.into()),
            shown: std::sync::OnceLock::new(),
        })
    }

    /// Decodes raw bytes, skipping a leading byte order mark; invalid UTF-8 is an error
    /// pointing at the first bad byte (its offset counted in the file, with the mark). A file
    /// longer than [`MAX_SOURCE_BYTES`] is an error too ([`Source::check_size`]).
    pub fn from_bytes(name: impl Into<String>, mut bytes: Vec<u8>) -> Result<Arc<Source>, Error> {
        let name = name.into();
        Source::check_size(&name, bytes.len() as u64)?;
        let bom = if bytes.starts_with(BOM) { BOM.len() } else { 0 };
        bytes.drain(..bom);
        match String::from_utf8(bytes) {
            Ok(text) => Ok(Source::new(name, text)),
            Err(err) => {
                let offset = err.utf8_error().valid_up_to();
                let text = String::from_utf8_lossy(err.as_bytes()).into_owned();
                let source = Source::new(name, text);
                Err(Error::new(
                    ErrorKind::NotUtf8 {
                        offset: offset + bom,
                    },
                    source,
                    Span::new(offset, offset + 1),
                    "this byte is not UTF-8",
                ))
            }
        }
    }

    /// Whether a file of `bytes` bytes can be read (before reading it): at most
    /// [`MAX_SOURCE_BYTES`], the reach of a [`Span`].
    pub fn check_size(name: &str, bytes: u64) -> Result<(), Error> {
        if bytes <= MAX_SOURCE_BYTES as u64 {
            return Ok(());
        }
        Err(Error::new(
            ErrorKind::TooLong {
                bytes,
                limit: MAX_SOURCE_BYTES as u64,
            },
            Source::new(name, ""),
            Span::default(),
            "the file is not read",
        ))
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
        let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
        let col = 1 + String::from_utf8_lossy(&before[self.line_start(offset)..])
            .chars()
            .count();
        Location { line, col }
    }

    /// The offset where the line holding `offset` starts.
    fn line_start(&self, offset: usize) -> usize {
        self.text.as_bytes()[..offset]
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1)
    }

    /// The offset where the line holding `offset` ends, before its `\n` or `\r\n`.
    fn line_end(&self, offset: usize) -> usize {
        let bytes = self.text.as_bytes();
        match bytes[offset..].iter().position(|&b| b == b'\n') {
            None => bytes.len(),
            Some(i) if offset + i > 0 && bytes[offset + i - 1] == b'\r' => offset + i - 1,
            Some(i) => offset + i,
        }
    }

    /// The largest char boundary at or below `offset`.
    fn floor(&self, mut offset: usize) -> usize {
        offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        offset
    }

    /// A miette label for `span`. A span whose lines are longer than an excerpt is cut to
    /// [`MAX_LABEL`] bytes of its first line, so that it fits the excerpt `read_span` shows.
    pub fn label(&self, span: Span, text: impl Into<String>) -> miette::LabeledSpan {
        let end = span.end().min(self.text.len());
        let start = span.start().min(end);
        let end = if self.line_end(end) - self.line_start(start) > MAX_EXCERPT {
            end.min(self.line_end(start))
                .min(self.floor(start + MAX_LABEL))
                .max(start)
        } else {
            end
        };
        miette::LabeledSpan::new_with_span(
            Some(text.into()),
            miette::SourceSpan::new(start.into(), end - start),
        )
    }
}

/// `text` with each CR that is not followed by LF replaced by LF (same length, same offsets).
fn lone_cr_to_lf(text: String) -> String {
    if !text.contains('\r') {
        return text;
    }
    let mut out = String::with_capacity(text.len());
    let mut rest = text.as_str();
    while let Some(i) = rest.find('\r') {
        out.push_str(&rest[..i]);
        rest = &rest[i + 1..];
        out.push(if rest.starts_with('\n') { '\r' } else { '\n' });
    }
    out.push_str(rest);
    out
}

/// Most characters of a quoted name or text that a message shows.
pub const MAX_QUOTE: usize = 60;

/// `text` as a message quotes it: in full up to [`MAX_QUOTE`] characters, else its first
/// [`MAX_QUOTE`] characters and its length (`abc… (1048576 bytes)`); control characters are
/// escaped.
pub fn excerpt(text: &str) -> Excerpt<'_> {
    Excerpt(text)
}

/// See [`excerpt`].
pub struct Excerpt<'a>(&'a str);

impl fmt::Display for Excerpt<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let cut = self.0.char_indices().nth(MAX_QUOTE).map(|(i, _)| i);
        for c in self.0[..cut.unwrap_or(self.0.len())].chars() {
            if c.is_control() {
                write!(f, "{}", c.escape_debug())?;
            } else {
                f.write_char(c)?;
            }
        }
        match cut {
            Some(_) => write!(f, "… ({} bytes)", self.0.len()),
            None => Ok(()),
        }
    }
}

/// A byte range in a [`Source`].
///
/// Rationale: offsets of 32 bits, because every name of a syntax tree has a span: a `Name`
/// is 12 bytes instead of 24 and the tree of a 10 MB problem half as large. A source is at
/// most [`MAX_SOURCE_BYTES`] long ([`Source::from_bytes`] refuses a longer file).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Span {
    start: u32,
    end: u32,
}

/// The longest source a [`Span`] can point into (4 GiB less a byte).
pub const MAX_SOURCE_BYTES: usize = u32::MAX as usize;

impl Span {
    /// The span of `start..end`; an end before the start is the start, and offsets beyond
    /// [`MAX_SOURCE_BYTES`] are read as that.
    pub fn new(start: usize, end: usize) -> Span {
        let offset = |at: usize| u32::try_from(at).unwrap_or(u32::MAX);
        Span {
            start: offset(start),
            end: offset(end.max(start)),
        }
    }

    pub fn start(self) -> usize {
        self.start as usize
    }

    pub fn end(self) -> usize {
        self.end as usize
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
///
/// Name fields hold the full text and are cut to an [`excerpt`] in the headline; the
/// descriptions in `WrongType` and `Malformed` are written by the caller, with excerpts.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ErrorKind {
    #[error("the file is not valid UTF-8 (first bad byte at offset {offset})")]
    NotUtf8 { offset: usize },
    #[error("the file is {bytes} bytes long: GASP reads files of at most {limit} bytes")]
    TooLong { bytes: u64, limit: u64 },
    #[error("parentheses nest deeper than {limit} levels")]
    TooDeep { limit: usize },
    #[error("syntax error: expected {expected}")]
    Syntax { expected: String },
    #[error("unsupported PDDL feature: {feature}")]
    Unsupported { feature: String },
    #[error("unknown requirement `{}`", excerpt(.name))]
    UnknownRequirement { name: String },
    #[error("unknown section `{}`", excerpt(.name))]
    UnknownSection { name: String },
    #[error("unknown type `{}`", excerpt(.name))]
    UnknownType { name: String },
    #[error("the type hierarchy has a cycle through `{}`", excerpt(.name))]
    CyclicType { name: String },
    #[error("unknown predicate `{}`", excerpt(.name))]
    UnknownPredicate { name: String },
    #[error("unknown object or constant `{}`", excerpt(.name))]
    UnknownObject { name: String },
    #[error("undeclared variable `?{}`", excerpt(.name))]
    UndeclaredVariable { name: String },
    #[error("unknown action `{}`", excerpt(.name))]
    UnknownAction { name: String },
    #[error("`{}` takes {expected} argument{} but is given {found}", excerpt(.name), if *.expected == 1 { "" } else { "s" })]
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
    #[error("duplicate {what} `{}`", excerpt(.name))]
    Duplicate { what: &'static str, name: String },
    #[error("the problem is for domain `{}`, but the domain file defines `{}`", excerpt(.found), excerpt(.expected))]
    DomainMismatch { expected: String, found: String },
    #[error("the problem has no `{section}` section")]
    MissingSection { section: &'static str },
    #[error("`{}` is not a PDDL name: a name may contain only ASCII letters, digits, `-` and `_`", excerpt(.name))]
    InvalidName { name: String },
    #[error("{message}")]
    Malformed { message: String },
}

impl ErrorKind {
    /// A stable machine-readable code, shown by the renderer (e.g. `gasp::unknown_predicate`).
    pub fn code(&self) -> &'static str {
        match self {
            ErrorKind::NotUtf8 { .. } => "gasp::not_utf8",
            ErrorKind::TooLong { .. } => "gasp::too_long",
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
            ErrorKind::MissingSection { .. } => "gasp::missing_section",
            ErrorKind::InvalidName { .. } => "gasp::invalid_name",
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
        self.source.location(self.span.start())
    }

    /// The offending text (may be empty at end of file).
    pub fn snippet(&self) -> &str {
        let text = self.source.text();
        let end = self.span.end().min(text.len());
        let start = self.span.start().min(end);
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

/// Longest label underline on a line that is cut to an excerpt.
const MAX_LABEL: usize = MAX_EXCERPT / 4;

impl Source {
    /// The bytes from the `before`-th line above the one holding `start` to the end of the
    /// `after`-th line below the one holding `end`; with no lines before (after), from `start`
    /// (to `end`), as miette's own sources do.
    fn lines_around(
        &self,
        start: usize,
        end: usize,
        before: usize,
        after: usize,
    ) -> (usize, usize) {
        let mut from = start;
        if before > 0 {
            from = self.line_start(start);
            for _ in 0..before {
                if from == 0 {
                    break;
                }
                from = self.line_start(from - 1);
            }
        }
        let mut to = end;
        if after > 0 {
            to = self.line_end(end);
            for _ in 0..after {
                match self.text[to..].find('\n') {
                    Some(i) => to = self.line_end(to + i + 1),
                    None => break,
                }
            }
        }
        (from, to)
    }
}

/// Spans are shown with the lines around them, or, when those are longer than
/// [`MAX_EXCERPT`], with their own lines, or, when those are too, with an excerpt of the
/// first line around the span's start. Line and column come from [`Source::location`], so
/// the snippet's header names the place the `error:` line does.
/// `text` with every control character but tab and line ends replaced by one of the same
/// length in UTF-8 (`?` for C0 and DEL, `¿` for C1), so that a snippet cannot drive the
/// terminal (escape sequences) while every byte offset still points where it did.
fn printable(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            '\t' | '\n' | '\r' => c,
            '\u{0}'..='\u{1f}' | '\u{7f}' => '?',
            '\u{80}'..='\u{9f}' => '¿',
            _ => c,
        })
        .collect()
}

impl miette::SourceCode for Source {
    fn read_span<'a>(
        &'a self,
        span: &miette::SourceSpan,
        context_lines_before: usize,
        context_lines_after: usize,
    ) -> Result<Box<dyn miette::SpanContents<'a> + 'a>, miette::MietteError> {
        let start = span.offset();
        let end = start + span.len();
        if end > self.text.len() {
            return Err(miette::MietteError::OutOfBounds);
        }
        let mut window = self.lines_around(start, end, context_lines_before, context_lines_after);
        if window.1 - window.0 > MAX_EXCERPT {
            window = (
                if context_lines_before == 0 {
                    start
                } else {
                    self.line_start(start)
                },
                if context_lines_after == 0 {
                    end
                } else {
                    self.line_end(end)
                },
            );
        }
        if window.1 - window.0 > MAX_EXCERPT {
            let from = if context_lines_before == 0 {
                start
            } else {
                self.floor(
                    start
                        .saturating_sub(MAX_EXCERPT / 2)
                        .max(self.line_start(start)),
                )
            };
            let to = self
                .floor((from + MAX_EXCERPT).min(self.line_end(start)))
                .max(from);
            window = (from, to);
        }
        let (from, to) = window;
        let shown = self.shown.get_or_init(|| printable(&self.text));
        let data = &shown.as_bytes()[from..to];
        let location = self.location(from);
        Ok(Box::new(miette::MietteSpanContents::new_named(
            self.name.clone(),
            data,
            miette::SourceSpan::new(from.into(), to - from),
            location.line - 1,
            location.col - 1,
            data.iter().filter(|&&b| b == b'\n').count(),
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
        let label = self.source.label(self.span, self.label.clone());
        Some(Box::new(std::iter::once(label)))
    }
}

#[cfg(test)]
mod tests {
    use miette::SourceCode;

    use super::*;

    #[test]
    fn spans_hold_32_bit_offsets_and_never_end_before_they_start() {
        let max = MAX_SOURCE_BYTES;
        for ((start, end), expected) in [
            ((0, 5), (0, 5)),
            ((5, 3), (5, 5)),
            ((max, max), (max, max)),
            ((max - 1, max + 7), (max - 1, max)),
            ((max + 1, usize::MAX), (max, max)),
        ] {
            let span = Span::new(start, end);
            assert_eq!((span.start(), span.end()), expected, "{start}..{end}");
        }
        assert!(Source::check_size("f.pddl", max as u64).is_ok());
        let err = Source::check_size("f.pddl", max as u64 + 1).unwrap_err();
        assert_eq!(
            err.kind,
            ErrorKind::TooLong {
                bytes: max as u64 + 1,
                limit: max as u64
            }
        );
        assert_eq!(err.location().to_string(), "1:1");
    }

    #[test]
    fn snippets_show_control_characters_as_printable_ones_of_the_same_length() {
        let text = "(a\u{1b}[2J\u{1b}[31m b)\t\u{9b}x\u{0}\n(c)";
        let shown = printable(text);
        assert_eq!(shown, "(a?[2J?[31m b)\t¿x?\n(c)");
        assert_eq!(shown.len(), text.len());
        let source = Source::new("f.pddl", text);
        let span = source.read_span(&(0..4).into(), 0, 0).unwrap();
        assert_eq!(span.data(), b"(a?[");
    }

    /// `Source::location` of `offset` in `text` and the place miette's snippet header takes
    /// from `read_span` (the span's own contents) are both `expected`.
    fn check(text: &str, offset: usize, expected: (usize, usize)) {
        let source = Source::new("f", text);
        let location = source.location(offset);
        let span = miette::SourceSpan::new(offset.into(), text.len() - offset);
        let contents = source.read_span(&span, 0, 0).unwrap();
        assert_eq!(
            (
                (location.line, location.col),
                (contents.line() + 1, contents.column() + 1)
            ),
            (expected, expected),
            "{text:?} at {offset}"
        );
    }

    #[test]
    fn the_header_and_the_snippet_name_one_place() {
        check("a\nb\nc", 4, (3, 1));
        check("a\rb\rc", 4, (3, 1));
        check("a\r\nb\r\nc", 6, (3, 1));
        check("a\r\rb", 3, (3, 1));
        check("h\u{e9}llo x", 7, (1, 7));
        check("\t\u{1F600}x", 5, (1, 3));
        let long = format!("a\n{}x", "y".repeat(1000));
        check(&long, 1002, (2, 1001));
        check(&long, 2, (2, 1));
    }

    #[test]
    fn a_lone_cr_is_a_line_feed_at_the_same_offset() {
        let source = Source::new("f", "a\rb\r\nc\r");
        assert_eq!(source.text(), "a\nb\r\nc\n");
    }

    #[test]
    fn invalid_utf8_is_located_at_its_first_bad_byte_in_both_places() {
        let err = Source::from_bytes("f", b"ab\n\xc3\xa9\xff\n".to_vec()).unwrap_err();
        assert_eq!(err.kind, ErrorKind::NotUtf8 { offset: 5 });
        let contents = err.source.read_span(&(5, 1).into(), 0, 0).unwrap();
        let location = err.location();
        assert_eq!(
            (
                location.line,
                location.col,
                contents.line(),
                contents.column()
            ),
            (2, 2, 1, 1)
        );
    }

    fn check_excerpt(text: &str, expected: &str) {
        assert_eq!(excerpt(text).to_string(), expected, "{text:?}");
    }

    #[test]
    fn excerpts_cut_long_texts_and_escape_control_characters() {
        check_excerpt("clear", "clear");
        check_excerpt(&"x".repeat(MAX_QUOTE), &"x".repeat(MAX_QUOTE));
        check_excerpt(
            &"x".repeat(1 << 20),
            &format!("{}… (1048576 bytes)", "x".repeat(MAX_QUOTE)),
        );
        check_excerpt(
            &"\u{e4}".repeat(100),
            &format!("{}… (200 bytes)", "\u{e4}".repeat(MAX_QUOTE)),
        );
        check_excerpt("a\0b\n", "a\\0b\\n");
    }

    /// A label on `span` of `text` is `expected` bytes long and lies inside what `read_span`
    /// shows for it with one line of context.
    fn check_label(text: &str, span: Span, expected: usize) {
        let source = Source::new("f", text);
        let label = source.label(span, "here");
        let shown = source.read_span(label.inner(), 1, 1).unwrap();
        let (from, to) = (
            shown.span().offset(),
            shown.span().offset() + shown.span().len(),
        );
        assert_eq!(label.len(), expected, "{span:?}");
        assert!(shown.data().len() <= MAX_EXCERPT, "{span:?}");
        assert!(
            from <= label.offset() && label.offset() + label.len() <= to,
            "{span:?}: label {:?} outside {from}..{to}",
            label.inner()
        );
    }

    #[test]
    fn labels_fit_the_excerpt_shown() {
        let name = format!("(p {})", "x".repeat(1 << 20));
        check_label(&name, Span::new(1, name.len() - 1), MAX_LABEL);
        check_label(&name, Span::new(500_000, 500_010), 10);
        check_label("(a\n b)\n(c)", Span::new(0, 6), 6);
        let long_context = format!("{}\n(a\n b)\n{}", "y".repeat(300), "z".repeat(300));
        check_label(&long_context, Span::new(301, 307), 6);
        let long_first_line = format!("(a {}\n b)", "y".repeat(300));
        check_label(
            &long_first_line,
            Span::new(0, long_first_line.len()),
            MAX_LABEL,
        );
    }
}
