//! Parsing: the pest grammar (`pddl.pest`), a nesting guard, and the translation of pest's
//! parse tree into the [`ast`].
//!
//! Invariant: every construct the grammar accepts but GASP does not support becomes an
//! [`ErrorKind::Unsupported`] naming the feature, never a generic syntax error and never a
//! silently skipped section.
//!
//! Rationale: the nesting guard runs before pest because pest's parser is recursive descent;
//! a file of ten million `(` would otherwise overflow the stack instead of being reported.
//!
//! Rationale: a problem is first parsed with `problem_file_fast`, whose `:objects` and `:init`
//! are atomic rules that pest runs as memchr searches for the next parenthesis, one token per
//! section; the builder splits their text by hand and checks that its words are names
//! ([`parse_fast`]). The first `:init` pest does not see at all: the nesting guard has found
//! its end, and pest reads the file with it cut to `(:init)` ([`Cut`]). Only if that fails,
//! or building the tree finds an error, is the file parsed with `problem_file`, whose errors
//! say precisely where and what was expected: a well-formed file pays for the fast path
//! only, a bad one is parsed twice. pest alone on
//! droneworld_simple 100x100 (1 MB), least of 15 in a standalone harness at load average 5 on
//! 2 cores: 79 ms with `problem_file`, 5.5 ms with fast rules of one token per atom. Parsing
//! that file in a fresh process took 156 million instructions with a token per atom and a
//! separate pass to check the words, 115 million with a token per section and one pass
//! (callgrind).

pub mod ast;
mod build;

use std::sync::Arc;

use pest::Parser as _;

use crate::diagnostics::{excerpt, Error, ErrorKind, Source, Span};
pub use ast::*;

#[derive(pest_derive::Parser)]
#[grammar = "syntax/pddl.pest"]
struct PddlParser;

/// Deepest parenthesis nesting accepted. Real PDDL stays below 20.
pub const MAX_NESTING: usize = 256;

pub fn parse_domain(source: &Arc<Source>) -> Result<DomainAst, Error> {
    let pair = parse_rule(source, Rule::domain_file)?;
    build::Builder::new(source).domain(pair)
}

pub fn parse_problem(source: &Arc<Source>) -> Result<ProblemAst, Error> {
    parse_problem_with(source, Path::Fast)
}

/// Which grammar [`parse_problem_with`] starts with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Path {
    /// `problem_file_fast`, then `problem_file` if it fails.
    Fast,
    /// `problem_file` only.
    Precise,
}

/// [`parse_problem`], choosing the grammar: the precise one alone gives the same syntax tree
/// and errors, more slowly (for tests and benchmarks).
pub fn parse_problem_with(source: &Arc<Source>, path: Path) -> Result<ProblemAst, Error> {
    let nesting = check_nesting(source)?;
    if path == Path::Fast {
        if let Some(ast) = parse_fast(source, &nesting.sections) {
            return Ok(ast);
        }
    }
    let pair = parse_checked(source, Rule::problem_file, &nesting.unclosed)?;
    build::Builder::new(source).problem(pair)
}

/// The syntax tree of `source` by `problem_file_fast`, if that grammar accepts it, the words
/// of its lists are ones `problem_file` reads the same way, and building the tree finds no
/// error: every error is left to the precise grammar, whose messages are the precise ones.
///
/// pest reads the file with its first `:init` section (among the lists `sections`) cut to
/// `(:init)`, and the builder reads the section's atoms from the file itself ([`Cut`]).
///
/// Rationale: the atoms of `:init` are split and checked by hand anyway; pest would only
/// search through them for the section's end, which the nesting guard has already found,
/// and then index the lines of the whole file. Reading and parsing droneworld_simple
/// 100x100 (1 MB) in a standalone harness: 94 million instructions with pest seeing
/// `:init`, 59 million with the cut (callgrind).
fn parse_fast(source: &Arc<Source>, sections: &[(usize, usize)]) -> Option<ProblemAst> {
    let text = source.text();
    let cut = sections
        .iter()
        .find_map(|&(open, close)| Cut::init(text, open, close));
    let shortened;
    let pest_text = match &cut {
        Some(cut) => {
            shortened = cut.apply(text);
            shortened.as_str()
        }
        None => text,
    };
    let pair = PddlParser::parse(Rule::problem_file_fast, pest_text)
        .ok()?
        .next()?;
    let builder = build::Builder::new(source).with_cut(cut);
    let ast = builder.problem(pair).ok()?;
    (!builder.rejected()).then_some(ast)
}

/// An `:init` section the fast path's pest parse does not see: the file's bytes
/// `open..=close` are replaced by [`Cut::TEXT`].
#[derive(Clone, Debug, PartialEq, Eq)]
struct Cut {
    /// Where the section's `(` is, in the file and in the shortened text.
    open: usize,
    /// How many bytes shorter the shortened text is.
    removed: usize,
    /// The section's atoms in the file: from after `:init` to before its `)`.
    atoms: std::ops::Range<usize>,
}

impl Cut {
    const TEXT: &'static str = "(:init)";

    /// The cut of the list `open..=close` of `text`, if it is an `:init` section: `(`,
    /// blanks, `:init` in any case, then a byte that is not a `name_char` (`kw_init`).
    fn init(text: &str, open: usize, close: usize) -> Option<Cut> {
        let kw = skip_blank(text, open + 1);
        let after = kw + ":init".len();
        let word = text.as_bytes().get(kw..after)?;
        let name_char = |&b: &u8| CLASSES[b as usize] & NAME_CHAR != 0;
        (word.eq_ignore_ascii_case(b":init") && !text.as_bytes().get(after).is_some_and(name_char))
            .then(|| Cut {
                open,
                removed: close + 1 - open - Cut::TEXT.len(),
                atoms: after..close,
            })
    }

    fn apply(&self, text: &str) -> String {
        let rest = self.open + Cut::TEXT.len() + self.removed;
        let mut out = String::with_capacity(text.len() - self.removed);
        out.push_str(&text[..self.open]);
        out.push_str(Cut::TEXT);
        out.push_str(&text[rest..]);
        out
    }

    /// The offset in the file of offset `at` of the shortened text.
    fn in_file(&self, at: usize) -> usize {
        if at >= self.open + Cut::TEXT.len() {
            at + self.removed
        } else {
            at
        }
    }
}

pub fn parse_plan(source: &Arc<Source>) -> Result<Plan, Error> {
    let pair = parse_rule(source, Rule::plan_file)?;
    Ok(build::Builder::new(source).plan(pair))
}

fn parse_rule<'s>(
    source: &'s Arc<Source>,
    rule: Rule,
) -> Result<pest::iterators::Pair<'s, Rule>, Error> {
    let nesting = check_nesting(source)?;
    parse_checked(source, rule, &nesting.unclosed)
}

/// Parses `source` (whose nesting is checked: `unclosed` are the `(` left open) as `rule`.
fn parse_checked<'s>(
    source: &'s Arc<Source>,
    rule: Rule,
    unclosed: &[usize],
) -> Result<pest::iterators::Pair<'s, Rule>, Error> {
    let mut pairs = PddlParser::parse(rule, source.text())
        .map_err(|e| syntax_error(source, e, rule, unclosed))?;
    Ok(pairs
        .next()
        .expect("a successful parse yields its top rule"))
}

/// How many atoms and words the text of an `init_atoms_fast` token has at most: its `(`,
/// and its runs of bytes that are not white space or parentheses (a comment's words count
/// too), so that `:init` is allocated once.
///
/// Rationale: the starts of words are counted into a `u8` over chunks of 255 bytes, which
/// the compiler vectorizes: 3.4 ms on the 10 MB droneworld_simple 300x300, against 20 ms
/// counted into a `usize` by `windows(2)` and a filter.
fn fast_size(text: &str) -> (usize, usize) {
    let bytes = text.as_bytes();
    let atoms = memchr::memchr_iter(b'(', bytes).count();
    let delimiter = |b: u8| is_white_space(b) | (b == b'(') | (b == b')');
    let mut words = usize::from(bytes.first().is_some_and(|&b| !delimiter(b)));
    if let Some(last) = bytes.len().checked_sub(1) {
        for (before, at) in bytes[..last].chunks(255).zip(bytes[1..].chunks(255)) {
            let starts: u8 = before
                .iter()
                .zip(at)
                .map(|(&a, &b)| u8::from(delimiter(a) & !delimiter(b)))
                .sum();
            words += usize::from(starts);
        }
    }
    (atoms, words)
}

/// The atoms of an `init_atoms_fast` token: the offset of each one's `(` in `text` and the
/// text between its parentheses. `None`, and nothing after it, where the text between two
/// atoms is not white space and comments.
fn fast_atoms(text: &str) -> impl Iterator<Item = Option<(usize, &str)>> + '_ {
    let mut pos = 0;
    std::iter::from_fn(move || {
        pos = skip_blank(text, pos);
        let rest = &text.as_bytes()[pos..];
        if rest.first()? != &b'(' {
            pos = text.len();
            return Some(None);
        }
        let close = pos + memchr::memchr(b')', rest)?;
        let atom = (pos, &text[pos + 1..close]);
        pos = close + 1;
        Some(Some(atom))
    })
}

/// `b` is white space of the grammar (`WHITESPACE`).
const fn is_white_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\n' | 0x0c)
}

/// A byte's classes for [`fast_words`]: white space of the grammar (`WHITESPACE`), a letter
/// (a `name`'s first character), a `name_char`.
const WHITE: u8 = 1;
const LETTER: u8 = 2;
const NAME_CHAR: u8 = 4;

static CLASSES: [u8; 256] = {
    let mut classes = [0; 256];
    let mut b = 0;
    while b < 256 {
        let c = b as u8;
        classes[b] = if is_white_space(c) {
            WHITE
        } else if c.is_ascii_alphabetic() {
            LETTER | NAME_CHAR
        } else if c.is_ascii_digit() || c == b'-' || c == b'_' {
            NAME_CHAR
        } else {
            0
        };
        b += 1;
    }
    classes
};

/// The words of a list of the fast path (`text`, at offset `base` in the file): its runs of
/// bytes between white space, each with its offset and whether it is a `name`.
///
/// Rationale: one table lookup a byte both splits the words and checks them.
fn fast_words(text: &str, base: usize) -> impl Iterator<Item = (usize, &str, bool)> {
    let bytes = text.as_bytes();
    let mut pos = 0;
    std::iter::from_fn(move || {
        while CLASSES[*bytes.get(pos)? as usize] == WHITE {
            pos += 1;
        }
        let start = pos;
        let mut name = CLASSES[bytes[pos] as usize] & LETTER != 0;
        pos += 1;
        while let Some(&b) = bytes.get(pos) {
            let class = CLASSES[b as usize];
            if class == WHITE {
                break;
            }
            name &= class & NAME_CHAR != 0;
            pos += 1;
        }
        Some((base + start, &text[start..pos], name))
    })
}

/// What [`check_nesting`] finds besides an error.
struct Nesting {
    /// The offsets of the `(` left unclosed, outermost first.
    unclosed: Vec<usize>,
    /// The lists at the second level (a file's sections): the offsets of their `(` and `)`.
    sections: Vec<(usize, usize)>,
}

/// Checks the nesting limit, and finds the lists left unclosed and the sections.
///
/// Rationale: it jumps from one `(`, `)` or `;` to the next with memchr, not byte by byte:
/// 10.8 million instructions on droneworld_simple 100x100 (1 MB) byte by byte, 5.9 million
/// with the jumps.
fn check_nesting(source: &Arc<Source>) -> Result<Nesting, Error> {
    let bytes = source.text().as_bytes();
    let mut open: Vec<usize> = Vec::new();
    let mut sections = Vec::new();
    let mut i = 0;
    while let Some(at) = memchr::memchr3(b'(', b')', b';', &bytes[i..]) {
        i += at;
        match bytes[i] {
            b';' => match memchr::memchr(b'\n', &bytes[i..]) {
                Some(end) => i += end,
                None => break,
            },
            b'(' => {
                open.push(i);
                let depth = open.len();
                if depth > MAX_NESTING {
                    return Err(Error::new(
                        ErrorKind::TooDeep { limit: MAX_NESTING },
                        source.clone(),
                        Span::new(i, i + 1),
                        format!("this `(` opens level {depth}"),
                    ));
                }
            }
            _ => {
                let depth = open.len();
                if let (Some(start), 2) = (open.pop(), depth) {
                    sections.push((start, i));
                }
            }
        }
        i += 1;
    }
    Ok(Nesting {
        unclosed: open,
        sections,
    })
}

fn syntax_error(
    source: &Arc<Source>,
    err: pest::error::Error<Rule>,
    rule: Rule,
    unclosed: &[usize],
) -> Error {
    let pos = match err.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    let expected = match &err.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => {
            let mut names: Vec<&str> = positives.iter().map(|r| describe(*r)).collect();
            names.sort_unstable();
            names.dedup();
            join_alternatives(&names)
        }
        pest::error::ErrorVariant::CustomError { message } => message.clone(),
    };
    let text = source.text();
    let pos = skip_blank(text, pos);
    if let (Rule::plan_file, Some(&open)) = (rule, unclosed.first()) {
        if open < pos {
            return Error::new(
                ErrorKind::Syntax {
                    expected: "`)`: this plan step is never closed".into(),
                },
                source.clone(),
                Span::new(open, open + 1),
                "the step opens here",
            );
        }
    }
    if let Some((at, c)) = stray_space(text, pos) {
        return Error::new(
            ErrorKind::Syntax {
                expected: "white space of PDDL (a space, a tab or a line end)".into(),
            },
            source.clone(),
            Span::new(at, at + c.len_utf8()),
            format!("found {}", space_name(c)),
        );
    }
    if let Some(error) = invalid_name(source, pos) {
        return error;
    }
    if let (true, Some(&open)) = (pos == text.len(), unclosed.last()) {
        return Error::new(
            ErrorKind::Syntax {
                expected: format!(
                    "`)`: the file ends inside this list ({expected} or `)` was expected next)"
                ),
            },
            source.clone(),
            Span::new(open, open + 1),
            "this `(` is never closed",
        );
    }
    let (found, end) = token_at(text, pos);
    Error::new(
        ErrorKind::Syntax {
            expected: expected.clone(),
        },
        source.clone(),
        Span::new(pos, end),
        format!("found {found}"),
    )
}

/// The error for a character at `pos` that no PDDL name may contain (`a.b`, `bä`), if it is
/// one: a non-ASCII character (but a byte order mark, which `token_at` names), or ASCII
/// punctuation next to letters or digits.
fn invalid_name(source: &Arc<Source>, pos: usize) -> Option<Error> {
    let text = source.text();
    let c = text[pos..].chars().next()?;
    let delimiter = |c: char| c.is_whitespace() || c.is_control() || "();".contains(c);
    let start = text[..pos].rfind(delimiter).map_or(0, |i| {
        i + text[i..].chars().next().map_or(1, char::len_utf8)
    });
    let end = text[pos..].find(delimiter).map_or(text.len(), |i| pos + i);
    let word = &text[start..end];
    let allowed = c.is_ascii_alphanumeric() || c == '-' || c == '_';
    let sigil = pos == start && (c == '?' || c == ':');
    let near_name = word.chars().any(|c| c.is_ascii_alphanumeric());
    let bom = c == '\u{feff}';
    if allowed || sigil || bom || delimiter(c) || (c.is_ascii() && !near_name) {
        return None;
    }
    Some(Error::new(
        ErrorKind::InvalidName { name: word.into() },
        source.clone(),
        Span::new(pos, pos + c.len_utf8()),
        format!("`{c}` is not allowed in a name"),
    ))
}

/// The first offset from `pos` that is not white space or inside a comment.
fn skip_blank(text: &str, mut pos: usize) -> usize {
    let bytes = text.as_bytes();
    while pos < bytes.len() {
        match bytes[pos] {
            b if is_white_space(b) => pos += 1,
            b';' => {
                while pos < bytes.len() && bytes[pos] != b'\n' {
                    pos += 1;
                }
            }
            _ => break,
        }
    }
    pos
}

/// The first character outside comments that Unicode counts as white space and PDDL does
/// not (a no-break space), at `pos` or inside the list that opens there.
///
/// Rationale: pest reports the failure of the construct the character broke, often at its
/// start (`(define\u{a0}(domain` at the `(` of `define`), where the text looks right; the
/// character itself is the error to show.
fn stray_space(text: &str, pos: usize) -> Option<(usize, char)> {
    let mut depth = 0usize;
    let mut comment = false;
    for (i, c) in text[pos.min(text.len())..].char_indices() {
        match c {
            '\n' => comment = false,
            _ if comment => {}
            ';' => comment = true,
            '(' => depth += 1,
            ')' if depth <= 1 => return None,
            ')' => depth -= 1,
            c if c.is_whitespace() && !c.is_ascii() => return Some((pos + i, c)),
            _ if depth == 0 && i > 0 => return None,
            _ => {}
        }
    }
    None
}

/// A white-space character in words: `white space`, or the name of a Unicode one.
fn space_name(c: char) -> String {
    match c {
        _ if c.is_ascii() => "white space".into(),
        '\u{a0}' => "a no-break space (U+00A0)".into(),
        '\u{202f}' => "a narrow no-break space (U+202F)".into(),
        '\u{3000}' => "an ideographic space (U+3000)".into(),
        _ => format!("a Unicode space (U+{:04X})", c as u32),
    }
}

/// The token starting at `pos` (for "found ..."), and where it ends.
fn token_at(text: &str, pos: usize) -> (String, usize) {
    let rest = &text[pos.min(text.len())..];
    match rest.chars().next() {
        None => ("the end of the file".to_string(), pos),
        Some(c @ ('(' | ')')) => (format!("`{c}`"), pos + 1),
        Some(c @ '\u{feff}') => ("a byte order mark (U+FEFF)".into(), pos + c.len_utf8()),
        Some(c) if c.is_whitespace() => (space_name(c), pos + c.len_utf8()),
        Some(_) => {
            let len = rest
                .find(|c: char| c.is_whitespace() || c == '(' || c == ')' || c == ';')
                .unwrap_or(rest.len());
            (format!("`{}`", excerpt(&rest[..len])), pos + len)
        }
    }
}

fn join_alternatives(names: &[&str]) -> String {
    match names {
        [] => "valid PDDL".to_string(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {}", init.join(", "), last),
    }
}

fn describe(rule: Rule) -> &'static str {
    match rule {
        Rule::EOI => "the end of the file",
        Rule::name => "a name",
        Rule::variable => "a variable such as `?x`",
        Rule::number => "a number",
        Rule::requirement => "a requirement such as `:typing`",
        Rule::kw_define => "`define`",
        Rule::kw_domain => "`domain`",
        Rule::kw_problem => "`problem`",
        Rule::kw_and => "`and`",
        Rule::kw_not => "`not`",
        Rule::kw_either => "`either`",
        Rule::kw_requirements => "`:requirements`",
        Rule::kw_types => "`:types`",
        Rule::kw_constants => "`:constants`",
        Rule::kw_predicates => "`:predicates`",
        Rule::kw_action => "`:action`",
        Rule::kw_parameters => "`:parameters`",
        Rule::kw_precondition => "`:precondition`",
        Rule::kw_effect => "`:effect`",
        Rule::kw_domain_ref => "`:domain`",
        Rule::kw_objects => "`:objects`",
        Rule::kw_init => "`:init`",
        Rule::kw_goal => "`:goal`",
        Rule::domain_file => "a domain `(define (domain NAME) ...)`",
        Rule::problem_file => "a problem `(define (problem NAME) ...)`",
        Rule::plan_file | Rule::plan_step => "a plan step `(action arg ...)`",
        Rule::requirements
        | Rule::types
        | Rule::constants
        | Rule::predicates
        | Rule::action
        | Rule::objects
        | Rule::init
        | Rule::goal
        | Rule::unsupported_section
        | Rule::unknown_section
        | Rule::section_kw
        | Rule::unsupported_section_kw => "a section such as `(:action ...)`",
        Rule::typed_names
        | Rule::typed_group
        | Rule::untyped_names
        | Rule::typed_variables
        | Rule::typed_var_group
        | Rule::untyped_variables => "a typed list",
        Rule::type_spec | Rule::either_type => "a type",
        Rule::predicate_decl => "a predicate declaration `(name ?x ...)`",
        Rule::empty
        | Rule::and_condition
        | Rule::not_condition
        | Rule::equality
        | Rule::unsupported_condition
        | Rule::unsupported_condition_kw => "a condition",
        Rule::atom => "an atom `(predicate arg ...)`",
        Rule::and_effect
        | Rule::not_effect
        | Rule::unsupported_effect
        | Rule::unsupported_effect_kw => "an effect",
        Rule::unsupported_init | Rule::unsupported_init_kw => "an atom `(predicate arg ...)`",
        Rule::term => "a variable or a name",
        Rule::condition => "a condition",
        Rule::effect => "an effect",
        Rule::init_element | Rule::init_not => "an atom `(predicate arg ...)`",
        Rule::domain_section | Rule::problem_section => "a section such as `(:action ...)`",
        Rule::sexpr | Rule::sexpr_atom => "an s-expression",
        Rule::WHITESPACE | Rule::COMMENT | Rule::name_char | Rule::blank => "white space",
        Rule::problem_file_fast => "a problem `(define (problem NAME) ...)`",
        Rule::problem_section_fast | Rule::objects_fast | Rule::init_fast => {
            "a section such as `(:action ...)`"
        }
        Rule::typed_names_fast => "a typed list",
        Rule::init_atoms_fast => "an atom `(predicate arg ...)`",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fast path and the precise grammar agree on `problem`: the same syntax tree
    /// (names interned in the same order) or the same error; `fast` says whether the fast path
    /// itself accepts it.
    fn agree(problem: &str, fast: bool) {
        let source = Source::new("p.pddl", problem);
        let precise = parse_problem_with(&source, Path::Precise);
        let quick = parse_problem_with(&source, Path::Fast);
        match (&precise, &quick) {
            (Ok(a), Ok(b)) => assert_eq!(a, b, "{problem}"),
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{problem}"),
            _ => panic!("{problem}: precise {precise:?}, fast {quick:?}"),
        }
        assert_eq!(
            takes_fast_path(problem),
            fast,
            "whether the fast path takes {problem}"
        );
    }

    fn takes_fast_path(problem: &str) -> bool {
        let source = Source::new("p.pddl", problem);
        check_nesting(&source).is_ok_and(|n| parse_fast(&source, &n.sections).is_some())
    }

    fn problem(objects: &str, init: &str) -> String {
        format!(
            "(define (problem p) (:domain d)\n  (:objects {objects})\n  (:init {init})\n  \
             (:goal (and)))"
        )
    }

    #[test]
    fn the_fast_path_gives_the_precise_grammars_tree_or_steps_aside() {
        let cases = [
            // Taken by the fast path.
            ("a b - cell r - unit", "(at r a) (adj a b)", true),
            ("A B - Cell", "(AT r A)\t(adj\u{0C}a\r\nb)", true),
            ("a-b c_d - t-1 e", "(p a-b) (q)", true),
            ("", "", true),
            ("a", "(p a);; a comment between atoms\n(p a)", true),
            ("a - t", "(nothing a)(p a)", true),
            // Left to the precise grammar: a variable, `not`, numbers, comments inside
            // lists, `-` next to a name, a dash without names, `either`, bad characters.
            ("a", "(p ?x)", false),
            ("a", "(not (p a))", false),
            ("a", "(NOT a)", false),
            ("a", "(= (f a) 1)", false),
            ("a", "(at 5 (p a))", false),
            ("a", "(p a ; comment\n)", false),
            ("a ; comment\n b", "(p a)", false),
            ("a -t", "(p a)", false),
            ("- t", "(p a)", false),
            ("a - t - u", "(p a)", false),
            ("a - (either t u)", "(p a)", false),
            ("a.b", "(p a)", false),
            ("a", "(p a.b)", false),
            ("a", "(p a\u{0B}b)", false),
            ("a", "(p bä)", false),
            ("a", "()", false),
            ("a", "(p a", false),
        ];
        for (objects, init, fast) in cases {
            agree(&problem(objects, init), fast);
        }
    }

    /// The first `:init` pest reads as `(:init)`, its atoms read from the file: the tree and
    /// the spans after it are those of the precise grammar.
    #[test]
    fn the_init_section_pest_does_not_see_is_read_from_the_file() {
        let file = |sections: &str| {
            format!("(define (problem p) (:domain d) (:objects a) {sections} (:goal (p a)))")
        };
        // The sections; the cut's section and atoms; whether the fast path takes the file.
        for (sections, cut, fast) in [
            (
                "(:init (p a) (q a))",
                Some(("(:init (p a) (q a))", " (p a) (q a)")),
                true,
            ),
            (
                "( ; c\n :INIT (p a))",
                Some(("( ; c\n :INIT (p a))", " (p a)")),
                true,
            ),
            (
                "(:init(p a))(:init (q a))",
                Some(("(:init(p a))", "(p a)")),
                true,
            ),
            ("(:init)", Some(("(:init)", "")), true),
            ("(:init;)\n)", Some(("(:init;)\n)", ";)\n")), true),
            ("(:initial (p a))", None, false),
            ("(:init-x (p a))", None, false),
            (
                "(:init (p (a)))",
                Some(("(:init (p (a)))", " (p (a))")),
                false,
            ),
            ("(:init (p ?a))", Some(("(:init (p ?a))", " (p ?a)")), false),
            (
                "(:init (p a)",
                Some(("(:init (p a) (:goal (p a)))", " (p a) (:goal (p a))")),
                false,
            ),
        ] {
            let text = file(sections);
            agree(&text, fast);
            let source = Source::new("p.pddl", text.as_str());
            let sections = check_nesting(&source).unwrap().sections;
            let found = sections
                .iter()
                .find_map(|&(open, close)| Cut::init(&text, open, close))
                .map(|c| {
                    let section = &text[c.open..c.open + Cut::TEXT.len() + c.removed];
                    (section, &text[c.atoms])
                });
            assert_eq!(found, cut, "{text:?}");
        }
    }

    /// Both paths agree on every mutation of two problems (the second with comments, an
    /// upper-case keyword and two `:init` sections, so that mutations move the cut): one to
    /// three characters, drawn from those that make or break PDDL tokens, inserted at
    /// pseudo-random offsets.
    #[test]
    fn the_paths_agree_on_mutated_problems() {
        let bases = [
            problem("a b - cell r - unit", "(at r a) (adj a b) (adj b a)"),
            "(define (problem p) (:domain d) ; two :init\n (:objects a b)\n ( :INIT (p a)\n              ; (q b)\n (p b))\n (:init (q a)) (:goal (and (p a) (not (q b)))))"
                .to_string(),
        ];
        let alphabet = [
            '(', ')', ' ', '\n', ';', '-', '?', 'x', 'A', '5', '=', '.', '\u{0B}',
        ];
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as usize
        };
        for base in &bases {
            agree(base, true);
        }
        let mut taken = 0;
        for i in 0..3000 {
            let mut text = bases[i % bases.len()].clone();
            for _ in 0..1 + next(3) {
                let at = next(text.len() + 1);
                if text.is_char_boundary(at) {
                    text.insert(at, alphabet[next(alphabet.len())]);
                }
            }
            let source = Source::new("p.pddl", text.as_str());
            let fast = parse_problem_with(&source, Path::Fast);
            match (&fast, &parse_problem_with(&source, Path::Precise)) {
                (Ok(a), Ok(b)) => assert_eq!(a, b, "{text}"),
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{text}"),
                (a, b) => panic!("{text}: fast {a:?}, precise {b:?}"),
            }
            taken += usize::from(takes_fast_path(&text));
        }
        assert!(taken > 100, "the fast path took only {taken} mutations");
    }

    #[test]
    fn errors_and_sections_outside_the_fast_path_are_left_to_the_precise_grammar() {
        let goal = "(define (problem p) (:domain d) (:objects a) (:init (p a)) (:goal (p a)))";
        agree(goal, true);
        for other in [
            "(define (problem p) (:domain d) (:init (p a)) (:metric minimize (total-cost)))",
            "(define (problem p) (:domain d) (:init (p a)) (:weird))",
            "(define (problem p) (:domain d) (:init (p a)) (:goal (p a)) (:goal (p a)))",
            "(define (problem p) (:domain d) (:init (p a)))",
            "(define (problem p) (:domain d) (:goal (p a)) (:goal (p a)) (:init (p a.b)))",
        ] {
            agree(other, false);
        }
    }

    #[test]
    fn the_size_of_init_is_counted_at_most_once_per_atom_and_word() {
        for (text, expected) in [
            ("", (0, 0)),
            ("(p a b) (q)", (2, 4)),
            ("\n  (at r a)\t(adj a\u{0C}b)\r\n", (2, 6)),
            ("(p a) ; (q b c)\n", (2, 6)),
            ("p", (0, 1)),
        ] {
            assert_eq!(fast_size(text), expected, "{text:?}");
        }
        // Words across the chunks of 255 bytes that are counted at a time.
        for atoms in [1, 63, 64, 65, 1000] {
            let text = "(adj ab cd)".repeat(atoms);
            assert_eq!(fast_size(&text), (atoms, 3 * atoms), "{atoms} atoms");
        }
    }

    #[test]
    fn interned_names_are_lower_case_and_numbered_once() {
        let source = Source::new("p.pddl", problem("a B - t", "(P A b) (p b a)"));
        let ast = parse_problem(&source).unwrap();
        let sym = |t: &Term| match t {
            Term::Constant(n) | Term::Variable(n) => n.sym,
        };
        let (a, b) = (ast.objects[0].name.sym, ast.objects[1].name.sym);
        let init: Vec<_> = ast
            .init
            .iter()
            .map(|atom| {
                (
                    atom.predicate.sym,
                    atom.args.iter().map(sym).collect::<Vec<_>>(),
                )
            })
            .collect();
        let second = source.text().find("(p b a)").unwrap();
        assert_eq!(ast.init.get(1).span, Span::new(second, second + 7));
        assert_eq!(
            init,
            [(ast.name.sym, vec![a, b]), (ast.name.sym, vec![b, a])]
        );
        let texts: Vec<_> = (0..ast.symbols.len() as u32)
            .map(|i| ast.symbols.text(Sym(i)))
            .collect();
        assert_eq!(texts, ["p", "d", "a", "b", "t"]);
        assert_eq!(ast.symbols.get("b"), Some(b));
        assert_eq!(
            ast.symbols.get("B"),
            None,
            "lookups are by the lower-cased name"
        );
    }
}
