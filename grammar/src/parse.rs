//! Parsing: pest pairs → the typed tree of [`crate::ast`], with error recovery at top-level items.
//!
//! The file is parsed one top-level item at a time. When an item has a syntax error, the error is
//! recorded and parsing resumes at the next line that starts (in column 0) with a top-level keyword, so
//! one run reports the syntax errors of every item and the checker still sees the items that parsed.

use pest::Parser;
use pest::iterators::Pair;

use crate::ast::*;
use crate::trivia;

#[derive(pest_derive::Parser)]
#[grammar = "mission.pest"]
struct MissionParser;

/// The result of parsing one file: the items that parsed, every comment, and every syntax error.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Parsed {
    pub module: Module,
    pub errors: Vec<SyntaxError>,
}

/// What kind of syntax error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SyntaxErrorKind {
    /// The parser expected something else here.
    Unexpected,
    /// Brackets nest deeper than [`trivia::MAX_NESTING`].
    TooDeep,
    /// A string literal is not closed on its line.
    UnterminatedString,
    /// A number or exponent that cannot be represented.
    BadNumber,
    /// A `{`, `[` or `(` that is never closed.
    Unclosed,
    /// A string escape other than `\"`, `\\`, `\n`, `\t`.
    BadEscape,
}

/// One syntax error, with what a fix needs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SyntaxError {
    pub kind: SyntaxErrorKind,
    /// Where the problem is (often one token).
    pub range: TextRange,
    /// The headline, e.g. "expected `:` after the field name, found `=`".
    pub message: String,
    /// The label on `range`.
    pub label: String,
    /// Further places worth showing (e.g. the unclosed `{`).
    pub secondary: Vec<(TextRange, String)>,
    pub help: Option<String>,
    /// The fix `help` proposes as one edit: `(range, replacement)`, an empty range inserting.
    pub fix: Option<(TextRange, String)>,
}

/// Parses a whole file. Never panics; every problem is a [`SyntaxError`].
pub fn parse(text: &str) -> Parsed {
    parse_with(text, CHUNK)
}

/// [`parse`], with sections of more than `chunk` bytes parsed entry by entry.
fn parse_with(text: &str, chunk: usize) -> Parsed {
    let mut scan = trivia::scan(text);
    let mut out = Parsed::default();
    out.module.comments = std::mem::take(&mut scan.comments);
    if let Some(at) = scan.too_deep {
        out.errors.push(SyntaxError {
            kind: SyntaxErrorKind::TooDeep,
            range: at,
            message: format!("brackets nest more than {} levels deep", trivia::MAX_NESTING),
            label: "this bracket is too deep".to_string(),
            secondary: Vec::new(),
            help: Some("no mission needs this much nesting: split the expression with `const`".to_string()),
            fix: None,
        });
        return out;
    }
    // Where parsing may resume after a broken item, found in one pass; each item is parsed from a
    // slice that ends at one of them (see `parse_item`), so the cost of a file grows linearly.
    let starts = trivia::item_starts(text);
    let mut pos = 0;
    while pos < text.len() {
        let rest = &text[pos..];
        if trivia::only_trivia(rest) {
            break;
        }
        let item_start = pos + trivia::leading_trivia(rest);
        let large = trivia::section_head(text, item_start)
            .and_then(|open| scan.closing_brace(open).map(|close| close - open))
            .is_some_and(|size| size > chunk);
        if large {
            let mut recovered = Vec::new();
            let chunked = section_in_chunks(text, &scan, chunk, pos, item_start, &mut recovered);
            if let Some((section, end)) = chunked {
                out.errors.append(&mut recovered);
                out.module.items.push(Item::Section(section));
                pos = end;
                continue;
            }
        }
        // The first recovery point after the item's start (`starts` is sorted).
        let next = starts.partition_point(|&s| s <= item_start);
        match parse_item(text, pos, &starts, next) {
            Ok(mut pairs) => {
                let Some(one) = pairs.next() else { break };
                let end = pos + one.as_span().end();
                let mut b = Builder { text, offset: pos, errors: Vec::new(), recovered: Vec::new() };
                let built = one.into_inner().next().map(|p| b.item(p));
                out.errors.append(&mut b.recovered);
                match built {
                    Some(Ok(item)) if b.errors.is_empty() => out.module.items.push(item),
                    Some(Ok(_)) => {
                        out.errors.append(&mut b.errors);
                        out.module.broken.push(BrokenItem::read(text, TextRange::new(item_start, end)));
                    }
                    Some(Err(e)) => out.errors.push(e_internal(TextRange::new(item_start, end), e)),
                    None => {}
                }
                if end <= pos {
                    break;
                }
                pos = end;
            }
            Err(e) => {
                let resume = starts.get(next).copied();
                let item_end = resume.unwrap_or(text.len());
                out.module.broken.push(BrokenItem::read(text, TextRange::new(item_start, item_end)));
                let item = ItemAt { offset: pos, start: item_start, end: item_end, resume };
                out.errors.push(syntax_error(text, item, &e, &scan.unterminated_strings, &scan.unclosed));
                match resume {
                    Some(r) if r > pos => pos = r,
                    _ => break,
                }
            }
        }
    }
    out
}

/// Parses the item that follows `pos` with pest, giving the same result as parsing all of
/// `text[pos..]` at a cost that grows with the item, not with the rest of the file (pest's error
/// builds its line by scanning from the end of its input, so a failing parse of the whole rest costs
/// the whole rest).
///
/// The slice first ends at `starts[next]`, the next line that starts an item in column 0. Only a
/// parse that reaches the end of the slice could have gone differently on the whole rest: a failure
/// before it is final (pest reports the furthest position it tried, and no token crosses the line
/// break before a recovery point), and so is a success (an item ends where it ends; a `const`'s value
/// that would run on into an item keyword's line is cut there, which only ever turns a broken next item
/// into a syntax error of its own). When the parse fails at the end of the slice, the slice takes
/// twice as many recovery points more, until it is the whole rest.
fn parse_item<'i>(
    text: &'i str,
    pos: usize,
    starts: &[usize],
    next: usize,
) -> Result<pest::iterators::Pairs<'i, Rule>, pest::error::Error<Rule>> {
    let mut k = next;
    let mut step = 1;
    loop {
        let end = starts.get(k).copied().unwrap_or(text.len());
        let slice = &text[pos..end];
        match MissionParser::parse(Rule::one_item, slice) {
            Ok(pairs) => return Ok(pairs),
            Err(e) => {
                let at = match e.location {
                    pest::error::InputLocation::Pos(p) => p,
                    pest::error::InputLocation::Span((s, _)) => s,
                };
                if end >= text.len() || at < slice.len() {
                    return Err(e);
                }
                k = k.saturating_add(step);
                step = step.saturating_mul(2);
            }
        }
    }
}

/// Sections whose block holds more than this many bytes are parsed entry by entry.
const CHUNK: usize = 64 * 1024;

/// The section whose head starts at `head` (its pest input at `from`, with the trivia before it),
/// parsed head first and then one entry at a time, nested sections as large alike: pest then holds
/// one entry's tokens at a time, not the whole block's (for a block of megabytes, hundreds of
/// megabytes of tokens). The tree is the one `section` gives: each entry is parsed on the text up to
/// its block's `}` (found by the lexical scan), where nothing of an entry can continue. `None` when
/// anything does not parse: the caller then parses the item whole, which reports its errors.
/// Returns the section and the offset after its `}`.
fn section_in_chunks(
    text: &str,
    scan: &trivia::Scan,
    chunk: usize,
    from: usize,
    head: usize,
    recovered: &mut Vec<SyntaxError>,
) -> Option<(Section, usize)> {
    let open = trivia::section_head(text, head)?;
    let close = scan.closing_brace(open)?;
    let opening = MissionParser::parse(Rule::section_open, text.get(from..open + 1)?).ok()?;
    let mut b = Builder { text, offset: from, errors: Vec::new(), recovered: Vec::new() };
    let mut parts = opening.into_iter().next()?.into_inner();
    let keyword = b.ident(&parts.next()?);
    let label = match parts.next() {
        Some(l) => Some(b.label(l).ok()?),
        None => None,
    };
    let mut entries: Vec<Entry> = Vec::new();
    let mut at = open + 1;
    loop {
        let next = trivia::skip_trivia(text, at);
        if next >= close {
            break;
        }
        let is_item_kw = ["uav", "arm", "robot", "world", "mission"].iter().any(|kw| {
            text[next..]
                .strip_prefix(kw)
                .is_some_and(|r| !r.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_'))
        });
        let nested = trivia::section_head(text, next)
            .and_then(|o| scan.closing_brace(o).map(|c| c - o))
            .is_some_and(|size| size > chunk);
        if nested && !is_item_kw {
            let (section, end) = section_in_chunks(text, scan, chunk, next, next, recovered)?;
            if let Some(end) = entries.last().map(|e| e.range().end) {
                b.check_separated(end, next);
            }
            entries.push(Entry::Section(section));
            let after = trivia::skip_trivia(text, end);
            at = if text[after..].starts_with(',') { after + 1 } else { end };
            continue;
        }
        let pairs = MissionParser::parse(Rule::block_entry, text.get(at..close)?).ok()?;
        let pair = pairs.into_iter().next()?;
        let end = at + pair.as_span().end();
        let mut eb = Builder { text, offset: at, errors: Vec::new(), recovered: Vec::new() };
        eb.push_entry(&mut entries, pair.into_inner().next()?).ok()?;
        if !eb.errors.is_empty() || end <= at {
            return None;
        }
        recovered.append(&mut eb.recovered);
        at = end;
    }
    recovered.append(&mut b.recovered);
    let body = Block { range: TextRange::new(open, close + 1), entries };
    Some((Section { range: TextRange::new(head, close + 1), keyword, label, body }, close + 1))
}

/// Where a broken item is: the offset its pest input starts at, its first character, where it ends
/// (the next recovery point, or the end of the file), and that recovery point.
#[derive(Debug, Clone, Copy)]
struct ItemAt {
    offset: usize,
    start: usize,
    end: usize,
    resume: Option<usize>,
}

fn e_internal(range: TextRange, what: &str) -> SyntaxError {
    SyntaxError {
        kind: SyntaxErrorKind::Unexpected,
        range,
        message: format!("the parser could not build this item ({what})"),
        label: "here".to_string(),
        secondary: Vec::new(),
        help: Some("this is a bug in amc; please report it with the file".to_string()),
        fix: None,
    }
}

/// Turns a pest error in the item starting at `item_start` into a [`SyntaxError`].
fn syntax_error(
    text: &str,
    item: ItemAt,
    e: &pest::error::Error<Rule>,
    unterminated: &[TextRange],
    unclosed: &[TextRange],
) -> SyntaxError {
    let ItemAt { offset, start: item_start, end: item_end, resume } = item;
    // Both lists are sorted by start: the first unterminated string in the item.
    let first = unterminated.partition_point(|r| r.start < item_start);
    if let Some(open) = unterminated.get(first).filter(|r| r.start < item_end) {
        let line_end = text[open.start..].find('\n').map_or(text.len(), |n| open.start + n);
        return SyntaxError {
            kind: SyntaxErrorKind::UnterminatedString,
            range: TextRange::new(open.start, line_end),
            message: "this string is never closed".to_string(),
            label: "the string starts here and runs to the end of the line".to_string(),
            secondary: Vec::new(),
            help: Some("close it with `\"` on the same line; write `\\\"` for a quote inside".to_string()),
            fix: None,
        };
    }
    let at = match e.location {
        pest::error::InputLocation::Pos(p) => offset + p,
        pest::error::InputLocation::Span((s, _)) => offset + s,
    };
    let at = at.min(text.len());
    let found = token_at(text, at);
    let expected = match &e.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => describe_expected(positives),
        pest::error::ErrorVariant::CustomError { message } => message.clone(),
    };
    // The innermost bracket left open before the error, in the item.
    let before = unclosed.partition_point(|r| r.start < at.max(item_start + 1));
    let open = before.checked_sub(1).and_then(|i| unclosed.get(i)).filter(|r| r.start >= item_start);
    let at_boundary = at >= item_end || found.is_none() || resume == Some(at);
    if let (Some(open), true) = (open, at_boundary) {
        let ch = text.get(open.start..open.end).unwrap_or("{");
        let close = match ch {
            "(" => ")",
            "[" => "]",
            _ => "}",
        };
        return SyntaxError {
            kind: SyntaxErrorKind::Unclosed,
            range: *open,
            message: format!("this `{ch}` is never closed"),
            label: format!("opened here; expected `{close}` before the next item"),
            secondary: match resume {
                Some(next) if next <= at => {
                    vec![(TextRange::new(next, next), "the next item starts here".to_string())]
                }
                _ => vec![(TextRange::new(at, at), format!("expected {expected} here"))],
            },
            help: Some(format!("add the missing `{close}`")),
            fix: None,
        };
    }
    if let Some(err) = defect_before(text, at, item_start, found.as_ref().map(|f| f.1.as_str())) {
        return err;
    }
    let expected =
        if entry_head_before(text, at) && !matches!(found.as_ref().map(|f| f.1.as_str()), Some(":" | "{")) {
            "`:` (a field) or `{` (a section)".to_string()
        } else {
            expected
        };
    // A closer that does not match the innermost open bracket: that bracket is the problem.
    if let (Some(open), Some((frange, ftext))) = (open, &found) {
        let opener = text.get(open.start..open.end).unwrap_or("");
        let wanted = match opener {
            "(" => ")",
            "[" => "]",
            _ => "}",
        };
        if matches!(ftext.as_str(), ")" | "]" | "}") && ftext != wanted {
            return SyntaxError {
                kind: SyntaxErrorKind::Unclosed,
                range: *open,
                message: format!("this `{opener}` is never closed"),
                label: format!("opened here; expected `{wanted}`"),
                secondary: vec![(*frange, format!("`{ftext}` found first"))],
                help: Some(format!("add the missing `{wanted}`")),
                fix: None,
            };
        }
    }
    let positives: &[Rule] = match &e.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => positives,
        pest::error::ErrorVariant::CustomError { .. } => &[],
    };
    if let Some(err) = misplaced(text, at, found.as_ref(), positives) {
        return err;
    }
    let (range, found_text) = match &found {
        Some((r, t)) => (*r, describe_token(t)),
        None => (TextRange::new(at, at), "the end of the file".to_string()),
    };
    let help = hint(text, at, found.as_ref().map(|f| f.1.as_str()), positives);
    let mut err = SyntaxError {
        kind: SyntaxErrorKind::Unexpected,
        range,
        message: format!("expected {expected}, found {found_text}"),
        label: format!("expected {expected}"),
        secondary: Vec::new(),
        help,
        fix: None,
    };
    if let Some(open) = open {
        err.secondary.push((*open, "in the block opened here".to_string()));
    }
    err
}

/// The code of the line holding the last token before `at` (comments and surrounding blanks cut), with
/// its absolute start, and whether `at` lies on a later line.
fn code_line_before(text: &str, at: usize) -> Option<(usize, &str, bool)> {
    let mut end = at.min(text.len());
    let mut later = false;
    loop {
        let line_start = text.get(..end)?.rfind('\n').map_or(0, |n| n + 1);
        let line_end = text.get(line_start..)?.find('\n').map_or(text.len(), |n| line_start + n);
        let before_at = text.get(line_start..end)?;
        let code = comment_start(before_at).map_or(before_at, |c| &before_at[..c]);
        if !code.trim().is_empty() {
            // The whole line's code, not only what precedes `at`.
            let full = text.get(line_start..line_end)?;
            let full = comment_start(full).map_or(full, |c| &full[..c]);
            let lead = full.len() - full.trim_start().len();
            return Some((line_start + lead, full.trim(), later));
        }
        if line_start == 0 {
            return None;
        }
        end = line_start - 1;
        later = true;
    }
}

/// Syntax errors the parser finds only at the next token, often on the next line, reported where
/// the defect is, with the fix: a table row without its closing `|`, and a field without its `:`
/// (`robot neo_arm3`, which reads as the start of a section `robot neo_arm3 { ... }`).
fn defect_before(text: &str, at: usize, item_start: usize, found: Option<&str>) -> Option<SyntaxError> {
    let (code_start, code, later) = code_line_before(text, at)?;
    let code_end = code_start + code.len();
    if code.starts_with('|') && !code.ends_with('|') && (later || found == Some("}")) {
        return Some(SyntaxError {
            kind: SyntaxErrorKind::Unexpected,
            range: TextRange::new(code_end, code_end),
            message: "this table row is missing its closing `|`".to_string(),
            label: "expected `|` here, at the end of the row".to_string(),
            secondary: Vec::new(),
            help: Some(format!("end the row with `|`: `{code} |`")),
            fix: Some((TextRange::new(code_end, code_end), " |".to_string())),
        });
    }
    if let Some(after) = code.strip_prefix("constraint")
        && after.trim_start().starts_with(':')
    {
        let colon = code_start + code.len() - after.trim_start().len();
        let sentence = after.trim_start()[1..].trim();
        return Some(SyntaxError {
            kind: SyntaxErrorKind::Unexpected,
            range: TextRange::new(colon, colon + 1),
            message: "a constraint needs a name".to_string(),
            label: "expected the constraint's name before `:`".to_string(),
            secondary: Vec::new(),
            help: Some(format!("write `constraint NAME: {sentence}`; the name appears in messages about it")),
            fix: None,
        });
    }
    // `name value` on a line of its own inside a block, with no `:`, `{` or `=` after the name: a
    // field that lost its colon. Labelled sections (`joint q1 {`) and named entries are not fields.
    let is_ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let word_len = code.find(|c: char| !is_ident(c)).unwrap_or(code.len());
    let (word, rest) = code.split_at(word_len);
    let rest = rest.trim_start();
    let labelled = ["joint", "link", "dh", "obstacle", "region", "constraint", "use", "const"];
    let field_like = word.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && word_len < code.len()
        && code[word_len..].starts_with([' ', '\t'])
        && !rest.is_empty()
        && !rest.contains([':', '{', '='])
        && !labelled.contains(&word)
        && code_start > item_start
        && at > code_start + word_len;
    if field_like {
        let after = code_start + word_len;
        return Some(SyntaxError {
            kind: SyntaxErrorKind::Unexpected,
            range: TextRange::new(after, after),
            message: format!("expected `:` after the field name `{word}`"),
            label: "expected `:` here".to_string(),
            secondary: Vec::new(),
            help: Some(format!("a field is written `name: value`: `{word}: {rest}`")),
            fix: None,
        });
    }
    None
}

/// True when the token just before `at` is an identifier that starts an entry (it follows `{`, `,`
/// or a line break), i.e. the parser stopped between an entry's name and its `:` or `{`.
fn entry_head_before(text: &str, at: usize) -> bool {
    let before = text.get(..at).unwrap_or("").trim_end_matches([' ', '\t']);
    let is_ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let word_start =
        before.char_indices().rev().find(|(_, c)| !is_ident(*c)).map_or(0, |(i, c)| i + c.len_utf8());
    let word = before.get(word_start..).unwrap_or("");
    if !word.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
        return false;
    }
    let prev = before.get(..word_start).unwrap_or("").trim_end_matches([' ', '\t']);
    prev.is_empty() || prev.ends_with(['{', ',', '\n'])
}

/// A token for a message: `tok` in backticks, or a control character by its code point (a raw one
/// would be invisible, or garble the terminal).
fn describe_token(token: &str) -> String {
    match token.chars().next() {
        Some(c) if c.is_control() && c != '\n' => {
            format!("the control character U+{:04X}", u32::from(c))
        }
        _ => format!("`{token}`"),
    }
}

/// Errors whose cause is a token the parser did not expect at all, said in its own words: a power of a
/// power or of an expression (`s^2^1`, `2^(1+1)`), a span without one of its ends, a constraint
/// without a name.
fn misplaced(
    text: &str,
    at: usize,
    found: Option<&(TextRange, String)>,
    positives: &[Rule],
) -> Option<SyntaxError> {
    let (range, token) = found?;
    let error = |message: String, label: &str, help: &str| SyntaxError {
        kind: SyntaxErrorKind::Unexpected,
        range: *range,
        message,
        label: label.to_string(),
        secondary: Vec::new(),
        help: Some(help.to_string()),
        fix: None,
    };
    let before = text.get(..at).unwrap_or("").trim_end();
    if token == "^" {
        return Some(if exponent_before(before, before.len()) {
            error(
                "a power cannot be raised to a power again".to_string(),
                "a second `^`",
                "write one exponent, e.g. `s^2` (multiply the exponents out)",
            )
        } else {
            error(
                "expected a whole-number exponent after `^`".to_string(),
                "the exponent must follow `^` as digits",
                "exponents are whole numbers written as digits, e.g. `m^2` or `s^-1`; name other powers with `const` and multiply",
            )
        });
    }
    if before.ends_with("..") && positives.contains(&Rule::ident) {
        let end = before.len();
        return Some(SyntaxError {
            range: TextRange::new(end, end),
            ..error(
                "the span is missing the waypoint it ends at".to_string(),
                "expected a waypoint name after `..`",
                "a span is `during FROM..TO`, e.g. `during entry..inserted`",
            )
        });
    }
    if token == ".." && before.ends_with("during") {
        return Some(error(
            "the span is missing the waypoint it starts at".to_string(),
            "expected a waypoint name before `..`",
            "a span is `during FROM..TO`, e.g. `during entry..inserted`",
        ));
    }
    None
}

/// Keywords that can stand where `rule` is expected, for "did you mean" on a misspelt one.
fn keywords_of(rule: Rule) -> &'static [&'static str] {
    match rule {
        Rule::kw_height => &["height"],
        Rule::kw_clearance => &["clearance"],
        Rule::kw_body | Rule::subject => &["body", "end_effector"],
        Rule::relation => &["inside", "outside"],
        Rule::kw_during => &["during"],
        Rule::kw_in => &["in"],
        Rule::kw_constraint => &["constraint"],
        Rule::region_rule | Rule::height_rule | Rule::clearance_rule => {
            &["end_effector", "body", "clearance"]
        }
        _ => &[],
    }
}

/// Optimal-string-alignment distance (edits, with adjacent transpositions) between short words.
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    // d[i][j]: the distance between the first i characters of `a` and the first j of `b`.
    let mut d: Vec<Vec<usize>> = (0..=a.len()).map(|i| (0..=b.len()).map(|j| i.max(j)).collect()).collect();
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[i - 1][j] + 1).min(d[i][j - 1] + 1).min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
        }
    }
    d[a.len()][b.len()]
}

/// A targeted hint for common mistakes.
fn hint(text: &str, at: usize, found: Option<&str>, positives: &[Rule]) -> Option<String> {
    if let Some(word) = found.filter(|t| t.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')) {
        let limit = (word.chars().count() / 3).max(1);
        let best = positives
            .iter()
            .flat_map(|r| keywords_of(*r).iter())
            .map(|k| (edit_distance(word, k), *k))
            .filter(|(d, _)| *d <= limit)
            .min();
        if let Some((_, k)) = best {
            return Some(format!("did you mean `{k}`?"));
        }
    }
    match found {
        Some("=") if positives.iter().any(|r| matches!(r, Rule::comparison | Rule::kw_in)) => Some(
            "a height bound is `body height <= H`, `body height >= H` or a band `body height in [low, high] m`"
                .into(),
        ),
        Some("=") => {
            Some("fields are written `name: value`; `=` only appears in `const name = value`".into())
        }
        Some(t) if t.starts_with(|c: char| c.is_control()) => {
            Some("remove it: control characters are invisible in most editors and mean nothing here".into())
        }
        Some(";") => Some("entries are separated by line breaks or commas, not `;`".into()),
        Some("#") => Some("comments start with `//`".into()),
        Some("'") => Some("strings use double quotes: \"...\"".into()),
        Some(t) if t.chars().next().is_some_and(|c| !c.is_ascii()) => {
            Some("names and units are written in ASCII: letters, digits and `_`".into())
        }
        Some(t) if t.starts_with('.') && exponent_before(text, at) => {
            Some("exponents are whole numbers, e.g. `s^2` or `m^-1`".into())
        }
        Some(t) if t.starts_with('.') && text[..at].ends_with(char::is_numeric) => {
            Some("write decimals with digits on both sides of the point, e.g. `0.5`".into())
        }
        _ => None,
    }
}

/// True when the text before `at` ends in `^` and digits (with an optional `-`): an exponent.
fn exponent_before(text: &str, at: usize) -> bool {
    let digits = text.get(..at).unwrap_or("").trim_end_matches(|c: char| c.is_ascii_digit());
    digits.len() < at && digits.trim_end_matches('-').ends_with('^')
}

/// The token starting at `at` (skipping nothing): an identifier, a number, or one character.
fn token_at(text: &str, at: usize) -> Option<(TextRange, String)> {
    let rest = text.get(at..)?;
    let first = rest.chars().next()?;
    let len = if first.is_ascii_alphanumeric() || first == '_' {
        rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '.')).unwrap_or(rest.len())
    } else if first == '\n' || first == '\r' {
        return Some((TextRange::new(at, at), "a line break".to_string()));
    } else {
        first.len_utf8()
    };
    let token = &rest[..len];
    Some((TextRange::new(at, at + len), token.to_string()))
}

/// Human names of the rules pest expected, most useful first.
fn describe_expected(rules: &[Rule]) -> String {
    let mut names: Vec<&'static str> = Vec::new();
    for r in rules {
        if let Some(n) = rule_name(*r)
            && !names.contains(&n)
        {
            names.push(n);
        }
    }
    // An entry starts with a name, and so may a label: "a name" adds nothing next to either.
    if names.contains(&"an entry") || names.contains(&"a name or number") {
        names.retain(|n| *n != "a name");
    }
    match names.len() {
        0 => "something else".to_string(),
        1 => names[0].to_string(),
        _ => {
            let (last, init) = names.split_last().map(|(l, i)| (*l, i.to_vec())).unwrap_or(("", Vec::new()));
            format!("{} or {}", init.join(", "), last)
        }
    }
}

fn rule_name(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::one_item | Rule::use_item | Rule::const_item => {
            "an item (`use`, `const`, `uav`, `arm`, `robot`, `world`, `mission`)"
        }
        Rule::kw_use => "`use`",
        Rule::kw_const => "`const`",
        Rule::kw_stdlib | Rule::stdlib_path => "`stdlib::name` or a \"path\"",
        Rule::section
        | Rule::field
        | Rule::named_field
        | Rule::table_row
        | Rule::constraint
        | Rule::named_kw => "an entry",
        Rule::block => "`{`",
        Rule::label => "a name or number",
        Rule::ident | Rule::path => "a name",
        Rule::value | Rule::object => "a value",
        Rule::expr | Rule::term | Rule::factor | Rule::power | Rule::vector | Rule::paren | Rule::sign => {
            "a value"
        }
        Rule::number | Rule::integer => "a number",
        Rule::exponent => "an integer exponent",
        Rule::string | Rule::string_text => "a string",
        Rule::add_op | Rule::mul_op => "an operator",
        Rule::unit
        | Rule::unit_first
        | Rule::unit_known
        | Rule::known_unit
        | Rule::unit_one
        | Rule::unit_op
        | Rule::percent => "a unit",
        Rule::cell | Rule::joint_cell | Rule::joint_kind => "a table cell",
        Rule::kw_constraint => "an entry",
        Rule::region_rule | Rule::height_rule | Rule::clearance_rule | Rule::subject | Rule::kw_body => {
            "a constraint (`end_effector inside R`, `body height <= H`, `clearance >= D`)"
        }
        Rule::relation => "`inside` or `outside`",
        Rule::kw_height => "`height`",
        Rule::kw_clearance => "`clearance`",
        Rule::comparison | Rule::kw_in => "`<=`, `>=` or `in`",
        Rule::during | Rule::kw_during => "`during`",
        _ => return None,
    })
}

/// The offset of the `|` in the trivia `gap` between two table cells when a line break comes before
/// it (outside comments): then the `|` opens the next line's row, and the row before lacks its own.
fn bar_after_line_break(gap: &str) -> Option<usize> {
    let bytes = gap.as_bytes();
    let mut broke = false;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                i += bytes[i..].iter().position(|b| *b == b'\n').unwrap_or(bytes.len() - i);
                continue;
            }
            b'\n' => broke = true,
            b'|' => return broke.then_some(i),
            _ => {}
        }
        i += 1;
    }
    None
}

/// Where a `//` comment starts in one line of code (outside string literals), if it has one.
fn comment_start(line: &str) -> Option<usize> {
    let bytes = line.as_bytes();
    let mut in_string = false;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'\\' if in_string => i += 1,
            b'"' => in_string = !in_string,
            b'/' if !in_string && bytes.get(i + 1) == Some(&b'/') => return Some(i),
            _ => {}
        }
        i += 1;
    }
    None
}

/// Builds tree nodes from pairs, shifting ranges by the offset of the pest input in the file.
struct Builder<'t> {
    /// The whole file.
    text: &'t str,
    offset: usize,
    /// Errors that leave the item out of the tree.
    errors: Vec<SyntaxError>,
    /// Errors after which the tree is still what was meant (a missing `,` between two entries, a
    /// table row's missing closing `|`): reported, and the item kept, so it is checked too.
    recovered: Vec<SyntaxError>,
}

type Built<T> = Result<T, &'static str>;

fn next<'i>(it: &mut pest::iterators::Pairs<'i, Rule>, what: &'static str) -> Built<Pair<'i, Rule>> {
    it.next().ok_or(what)
}

impl Builder<'_> {
    /// The range of a pair without trailing whitespace and comments (pest includes the implicit
    /// whitespace before an absent optional at the end of a rule).
    fn range(&self, p: &Pair<'_, Rule>) -> TextRange {
        let s = p.as_span();
        let text = s.as_str();
        // Fast path: a span ending in a token (not in whitespace, and not at the end of the input,
        // where a trailing comment would have no line break) has no trailing trivia.
        let ends_in_token =
            text.as_bytes().last().is_some_and(|b| !matches!(b, b' ' | b'\t' | b'\r' | b'\n'));
        if ends_in_token && s.end() < s.get_input().len() {
            return TextRange::new(self.offset + s.start(), self.offset + s.end());
        }
        let mut end = text.len();
        loop {
            let trimmed = text[..end].trim_end_matches([' ', '\t', '\r', '\n', '\u{FEFF}']).len();
            let line_start = text[..trimmed].rfind('\n').map_or(0, |n| n + 1);
            match comment_start(&text[line_start..trimmed]) {
                Some(c) if line_start + c < trimmed => end = line_start + c,
                _ => {
                    end = trimmed;
                    break;
                }
            }
        }
        TextRange::new(self.offset + s.start(), self.offset + s.start() + end)
    }

    fn ident(&self, p: &Pair<'_, Rule>) -> Ident {
        Ident { text: p.as_str().to_string(), range: self.range(p) }
    }

    fn item(&mut self, p: Pair<'_, Rule>) -> Built<Item> {
        match p.as_rule() {
            Rule::use_item => {
                let range = self.range(&p);
                let mut inner = p.into_inner();
                let _kw = next(&mut inner, "use keyword")?;
                let target = next(&mut inner, "use target")?;
                let target = match target.as_rule() {
                    Rule::stdlib_path => {
                        let trange = self.range(&target);
                        let segments = target
                            .into_inner()
                            .filter(|q| q.as_rule() == Rule::ident)
                            .map(|q| self.ident(&q))
                            .collect();
                        UseTarget::Stdlib { segments, range: trange }
                    }
                    _ => UseTarget::File(self.string(target)),
                };
                Ok(Item::Use(UseItem { range, target }))
            }
            Rule::const_item => {
                let range = self.range(&p);
                let mut inner = p.into_inner();
                let _kw = next(&mut inner, "const keyword")?;
                let name = self.ident(&next(&mut inner, "const name")?);
                let value = self.expr(next(&mut inner, "const value")?)?;
                Ok(Item::Const(ConstItem { range, name, value }))
            }
            Rule::section => Ok(Item::Section(self.section(p)?)),
            _ => Err("unexpected item"),
        }
    }

    fn section(&mut self, p: Pair<'_, Rule>) -> Built<Section> {
        let range = self.range(&p);
        let mut inner = p.into_inner();
        let keyword = self.ident(&next(&mut inner, "section keyword")?);
        let mut label = None;
        let mut body = None;
        for q in inner {
            match q.as_rule() {
                Rule::label => label = Some(self.label(q)?),
                Rule::block => body = Some(self.block(q)?),
                _ => return Err("unexpected section part"),
            }
        }
        Ok(Section { range, keyword, label, body: body.ok_or("section body")? })
    }

    fn label(&mut self, p: Pair<'_, Rule>) -> Built<Label> {
        let q = p.into_inner().next().ok_or("label")?;
        Ok(match q.as_rule() {
            Rule::integer => Label::Index { value: q.as_str().parse().ok(), range: self.range(&q) },
            _ => Label::Name(self.ident(&q)),
        })
    }

    fn block(&mut self, p: Pair<'_, Rule>) -> Built<Block> {
        let range = self.range(&p);
        let mut entries: Vec<Entry> = Vec::new();
        for q in p.into_inner() {
            self.push_entry(&mut entries, q)?;
        }
        Ok(Block { range, entries })
    }

    /// Adds the entry (or the rows) of pair `q` to `entries`, checking that it is separated from the
    /// entry before.
    fn push_entry(&mut self, entries: &mut Vec<Entry>, q: Pair<'_, Rule>) -> Built<()> {
        let start = self.offset + q.as_span().start();
        if let Some(end) = entries.last().map(|e| e.range().end) {
            self.check_separated(end, start);
        }
        if q.as_rule() == Rule::table_row {
            entries.extend(self.table_rows(q)?.into_iter().map(Entry::Row));
        } else {
            entries.push(self.entry(q)?);
        }
        Ok(())
    }

    /// The file's text at absolute offsets `a..b`.
    fn slice(&self, a: usize, b: usize) -> &str {
        self.text.get(a..b).unwrap_or("")
    }

    /// Two entries of a block are separated by a line break or a comma: the grammar reads
    /// `a: 1 m b: 2 m` too, which is reported (the entries are kept).
    fn check_separated(&mut self, end: usize, next: usize) {
        let gap = self.slice(end, next);
        if gap.contains([',', '\n']) {
            return;
        }
        let line_start = self.slice(0, end).rfind('\n').map_or(0, |n| n + 1);
        let rest = self.slice(end, self.text.len());
        let line_end = end + rest.find('\n').unwrap_or(rest.len());
        let head = self.slice(line_start, end).trim_start();
        let tail = self.slice(end, line_end);
        let tail = comment_start(tail).map_or(tail, |c| &tail[..c]).trim();
        let fixed = format!("{head}, {tail}");
        let help = if fixed.chars().count() <= 100 {
            format!("entries on one line are separated by commas: `{fixed}`")
        } else {
            "entries on one line are separated by commas: add `,` here, or start a new line".to_string()
        };
        self.recovered.push(SyntaxError {
            kind: SyntaxErrorKind::Unexpected,
            range: TextRange::new(end, end),
            message: "expected `,` or a line break between two entries".to_string(),
            label: "add `,` here".to_string(),
            secondary: Vec::new(),
            help: Some(help),
            fix: Some((TextRange::new(end, end), ",".to_string())),
        });
    }

    /// The rows of one `table_row` pair: one row, or several when rows lack their closing `|` and
    /// the grammar read the next line's row into them (`| a | b\n| c | d |` is two rows; the missing
    /// `|` is reported).
    fn table_rows(&mut self, p: Pair<'_, Rule>) -> Built<Vec<TableRow>> {
        let range = self.range(&p);
        let pairs: Vec<Pair<'_, Rule>> = p.into_inner().collect();
        let mut rows = Vec::new();
        let mut cells = Vec::new();
        let mut start = range.start;
        for (i, q) in pairs.iter().enumerate() {
            let cell = self.cell(q.clone())?;
            let cell_end = cell.range().end;
            cells.push(cell);
            let Some(next) = pairs.get(i + 1) else { continue };
            let gap = self.slice(cell_end, self.offset + next.as_span().start());
            let Some(bar) = bar_after_line_break(gap) else { continue };
            let row = self.slice(start, cell_end).trim();
            self.recovered.push(SyntaxError {
                kind: SyntaxErrorKind::Unexpected,
                range: TextRange::new(cell_end, cell_end),
                message: "this table row is missing its closing `|`".to_string(),
                label: "expected `|` here, at the end of the row".to_string(),
                secondary: Vec::new(),
                help: Some(format!("end the row with `|`: `{row} |`")),
                fix: Some((TextRange::new(cell_end, cell_end), " |".to_string())),
            });
            rows.push(TableRow { range: TextRange::new(start, cell_end), cells: std::mem::take(&mut cells) });
            start = cell_end + bar;
        }
        rows.push(TableRow { range: TextRange::new(start, range.end), cells });
        Ok(rows)
    }

    fn cell(&mut self, q: Pair<'_, Rule>) -> Built<Cell> {
        Ok(match q.as_rule() {
            Rule::joint_cell => {
                let jrange = self.range(&q);
                let mut inner = q.into_inner();
                let kind = self.ident(&next(&mut inner, "joint kind")?);
                let name = inner.next().map(|n| self.ident(&n));
                Cell::Joint(JointCell { range: jrange, kind, name })
            }
            _ => Cell::Expr(self.expr(q)?),
        })
    }

    fn entry(&mut self, p: Pair<'_, Rule>) -> Built<Entry> {
        let range = self.range(&p);
        Ok(match p.as_rule() {
            Rule::field => {
                let mut inner = p.into_inner();
                let key = self.ident(&next(&mut inner, "field key")?);
                let value = self.value(next(&mut inner, "field value")?)?;
                Entry::Field(Field { range, key, value })
            }
            Rule::named_field => {
                let mut inner = p.into_inner();
                let keyword = self.ident(&next(&mut inner, "named keyword")?);
                let name = self.ident(&next(&mut inner, "named name")?);
                let value = self.value(next(&mut inner, "named value")?)?;
                Entry::Named(NamedField { range, keyword, name, value })
            }
            Rule::section => Entry::Section(self.section(p)?),
            Rule::table_row => {
                let mut cells = Vec::new();
                for q in p.into_inner() {
                    cells.push(self.cell(q)?);
                }
                Entry::Row(TableRow { range, cells })
            }
            Rule::constraint => Entry::Constraint(self.constraint(p)?),
            _ => return Err("unexpected entry"),
        })
    }

    fn constraint(&mut self, p: Pair<'_, Rule>) -> Built<ConstraintDecl> {
        let range = self.range(&p);
        let mut inner = p.into_inner();
        let _kw = next(&mut inner, "constraint keyword")?;
        let name = self.ident(&next(&mut inner, "constraint name")?);
        let body_pair = next(&mut inner, "constraint body")?;
        let brange = self.range(&body_pair);
        let rule = body_pair.as_rule();
        let mut parts = body_pair.into_inner();
        let body = match rule {
            Rule::region_rule => {
                let subject = self.ident(&next(&mut parts, "subject")?);
                let relation = self.ident(&next(&mut parts, "relation")?);
                let region = self.path(next(&mut parts, "region")?);
                ConstraintBody::Region { range: brange, subject, relation, region }
            }
            Rule::height_rule => {
                let _body = next(&mut parts, "body")?;
                let _height = next(&mut parts, "height")?;
                let cmp = next(&mut parts, "comparison")?;
                let comparison = match cmp.as_str() {
                    "<=" => Comparison::AtMost,
                    ">=" => Comparison::AtLeast,
                    _ => Comparison::Within,
                };
                let comparison_range = self.range(&cmp);
                let bound = self.expr(next(&mut parts, "height bound")?)?;
                ConstraintBody::Height { range: brange, comparison, comparison_range, bound }
            }
            Rule::clearance_rule => {
                let _kw = next(&mut parts, "clearance")?;
                let min = self.expr(next(&mut parts, "clearance bound")?)?;
                ConstraintBody::Clearance { range: brange, min }
            }
            _ => return Err("unexpected constraint body"),
        };
        let during = match inner.next() {
            Some(d) => {
                let drange = self.range(&d);
                let mut di = d.into_inner();
                let _kw = next(&mut di, "during")?;
                let from = self.ident(&next(&mut di, "span start")?);
                let to = self.ident(&next(&mut di, "span end")?);
                Some(During { range: drange, from, to })
            }
            None => None,
        };
        Ok(ConstraintDecl { range, name, body, during })
    }

    fn value(&mut self, p: Pair<'_, Rule>) -> Built<Value> {
        Ok(match p.as_rule() {
            Rule::object => {
                let range = self.range(&p);
                let mut tag = None;
                let mut body = None;
                for q in p.into_inner() {
                    match q.as_rule() {
                        Rule::ident => tag = Some(self.ident(&q)),
                        Rule::block => body = Some(self.block(q)?),
                        _ => return Err("unexpected object part"),
                    }
                }
                Value::Object(Object { range, tag, body: body.ok_or("object body")? })
            }
            _ => Value::Expr(self.expr(p)?),
        })
    }

    fn path(&self, p: Pair<'_, Rule>) -> Path {
        let range = self.range(&p);
        let segments = p.into_inner().map(|q| self.ident(&q)).collect();
        Path { range, segments }
    }

    fn string(&mut self, p: Pair<'_, Rule>) -> StringLit {
        let range = self.range(&p);
        let raw = p.into_inner().next().map_or("", |q| q.as_str());
        let mut value = String::with_capacity(raw.len());
        let mut chars = raw.char_indices();
        while let Some((i, c)) = chars.next() {
            if c != '\\' {
                value.push(c);
                continue;
            }
            match chars.next() {
                Some((_, '"')) => value.push('"'),
                Some((_, '\\')) => value.push('\\'),
                Some((_, 'n')) => value.push('\n'),
                Some((_, 't')) => value.push('\t'),
                Some((j, other)) => {
                    let start = range.start + 1 + i;
                    self.errors.push(SyntaxError {
                        kind: SyntaxErrorKind::BadEscape,
                        range: TextRange::new(start, range.start + 1 + j + other.len_utf8()),
                        message: format!("unknown escape `\\{other}` in a string"),
                        label: "not an escape".to_string(),
                        secondary: Vec::new(),
                        help: Some("strings know `\\\"`, `\\\\`, `\\n` and `\\t`".to_string()),
                        fix: None,
                    });
                }
                None => {}
            }
        }
        StringLit { range, value }
    }

    fn expr(&mut self, p: Pair<'_, Rule>) -> Built<Expr> {
        let range = self.range(&p);
        match p.as_rule() {
            Rule::expr => {
                let mut inner = p.into_inner();
                let first = self.expr(next(&mut inner, "term")?)?;
                let mut rest = Vec::new();
                while let Some(op) = inner.next() {
                    let op = if op.as_str() == "-" { AddOp::Sub } else { AddOp::Add };
                    rest.push((op, self.expr(next(&mut inner, "term after operator")?)?));
                }
                if rest.is_empty() {
                    return Ok(first);
                }
                Ok(Expr { range, kind: ExprKind::Sum { first: Box::new(first), rest } })
            }
            Rule::term => {
                let mut inner = p.into_inner();
                let first = self.expr(next(&mut inner, "factor")?)?;
                let mut rest = Vec::new();
                while let Some(q) = inner.next() {
                    match q.as_rule() {
                        Rule::mul_op => {
                            let op = if q.as_str() == "/" { MulOp::Div } else { MulOp::Mul };
                            let op_range = self.range(&q);
                            let operand = self.expr(next(&mut inner, "factor after operator")?)?;
                            rest.push(ProductStep::Op { op, op_range, operand });
                        }
                        Rule::unit => rest.push(ProductStep::Unit(self.unit(q)?)),
                        _ => return Err("unexpected product step"),
                    }
                }
                if rest.is_empty() {
                    return Ok(first);
                }
                Ok(Expr { range, kind: ExprKind::Product { first: Box::new(first), rest } })
            }
            Rule::factor => {
                let mut signs = Vec::new();
                let mut operand = None;
                for q in p.into_inner() {
                    match q.as_rule() {
                        Rule::sign => signs.push((q.as_str() == "-", self.range(&q))),
                        _ => operand = Some(self.expr(q)?),
                    }
                }
                let e = operand.ok_or("factor operand")?;
                // A chain of signs is one node (its parity), so `- - - x` never makes a deep tree.
                let (Some(first), Some(last)) = (signs.first(), signs.last()) else { return Ok(e) };
                let sign_range = first.1.cover(last.1);
                let negative = signs.iter().filter(|(neg, _)| *neg).count() % 2 == 1;
                let range = sign_range.cover(e.range);
                Ok(Expr { range, kind: ExprKind::Signed { negative, sign_range, operand: Box::new(e) } })
            }
            Rule::power => {
                let mut inner = p.into_inner();
                let base = self.expr(next(&mut inner, "power base")?)?;
                match inner.next() {
                    None => Ok(base),
                    Some(exp) => {
                        let exponent_range = self.range(&exp);
                        let exponent = self.exponent(&exp, exponent_range);
                        Ok(Expr {
                            range,
                            kind: ExprKind::Power { base: Box::new(base), exponent, exponent_range },
                        })
                    }
                }
            }
            Rule::paren => {
                let inner = self.expr(p.into_inner().next().ok_or("parenthesised expression")?)?;
                Ok(Expr { range, kind: ExprKind::Paren(Box::new(inner)) })
            }
            Rule::vector => {
                let mut items = Vec::new();
                for q in p.into_inner() {
                    items.push(self.expr(q)?);
                }
                Ok(Expr { range, kind: ExprKind::Vector(items) })
            }
            Rule::number => {
                let text = p.as_str().to_string();
                let cleaned: String = text.chars().filter(|c| *c != '_').collect();
                let value = match cleaned.parse::<f64>() {
                    Ok(v) => v,
                    Err(_) => {
                        self.bad_number(range, &text);
                        f64::NAN
                    }
                };
                Ok(Expr { range, kind: ExprKind::Number { value, text } })
            }
            Rule::string => Ok(Expr { range, kind: ExprKind::String(self.string(p)) }),
            Rule::path => Ok(Expr { range, kind: ExprKind::Path(self.path(p)) }),
            _ => Err("unexpected expression"),
        }
    }

    fn exponent(&mut self, p: &Pair<'_, Rule>, range: TextRange) -> i32 {
        match p.as_str().parse::<i32>() {
            Ok(v) => v,
            Err(_) => {
                self.bad_number(range, p.as_str());
                1
            }
        }
    }

    fn bad_number(&mut self, range: TextRange, text: &str) {
        self.errors.push(SyntaxError {
            kind: SyntaxErrorKind::BadNumber,
            range,
            message: format!("`{text}` is not a representable number"),
            label: "this number".to_string(),
            secondary: Vec::new(),
            help: Some("write a plain decimal such as `12.5` or `2e-5`".to_string()),
            fix: None,
        });
    }

    fn unit(&mut self, p: Pair<'_, Rule>) -> Built<UnitExpr> {
        let range = self.range(&p);
        let mut factors = Vec::new();
        let mut divide = false;
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::unit_op => divide = q.as_str() == "/",
                Rule::unit_one => {
                    factors.push(UnitFactor {
                        range: self.range(&q),
                        name: None,
                        exponent: 1,
                        divide: false,
                    });
                }
                Rule::unit_first | Rule::unit_known => {
                    let frange = self.range(&q);
                    let mut inner = q.into_inner();
                    let name = self.ident(&next(&mut inner, "unit name")?);
                    let exponent = match inner.next() {
                        Some(e) => {
                            let r = self.range(&e);
                            self.exponent(&e, r)
                        }
                        None => 1,
                    };
                    factors.push(UnitFactor { range: frange, name: Some(name), exponent, divide });
                    divide = false;
                }
                _ => return Err("unexpected unit part"),
            }
        }
        Ok(UnitExpr { range, factors })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(text: &str) -> Module {
        let p = parse(text);
        assert!(p.errors.is_empty(), "{text}\n{:#?}", p.errors);
        p.module
    }

    fn only_field(m: &Module) -> &Field {
        let Item::Section(s) = &m.items[0] else { panic!("not a section") };
        let Entry::Field(f) = &s.body.entries[0] else { panic!("not a field") };
        f
    }

    fn unit_names(e: &Expr) -> Vec<String> {
        let ExprKind::Product { rest, .. } = &e.kind else { return vec![] };
        rest.iter()
            .filter_map(|s| match s {
                ProductStep::Unit(u) => Some(
                    u.factors
                        .iter()
                        .map(|f| {
                            let n = f.name.as_ref().map_or("1", |i| i.text.as_str());
                            format!("{}{}^{}", if f.divide { "/" } else { "" }, n, f.exponent)
                        })
                        .collect::<Vec<_>>()
                        .join(""),
                ),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn sections_fields_and_units() {
        let m = ok("uav neo {\n  mass: 3.42 kg\n  inertia: [1, 2, 3] kg*m^2\n  k: 8e-6 N*s^2/rad^2\n}\n");
        let Item::Section(s) = &m.items[0] else { panic!() };
        assert_eq!(s.keyword.text, "uav");
        assert_eq!(s.body.entries.len(), 3);
        let Entry::Field(f) = &s.body.entries[2] else { panic!() };
        let Value::Expr(e) = &f.value else { panic!() };
        assert_eq!(unit_names(e), vec!["N^1s^2/rad^2"]);
    }

    #[test]
    fn a_unit_applies_to_the_product_before_it() {
        let m = ok("x { a: 3*pi/2 rad }");
        let Value::Expr(e) = &only_field(&m).value else { panic!() };
        let ExprKind::Product { rest, .. } = &e.kind else { panic!("{e:?}") };
        assert_eq!(rest.len(), 3); // * pi, / 2, rad
        assert!(matches!(rest[2], ProductStep::Unit(_)));
    }

    #[test]
    fn a_constant_after_a_unit_multiplies() {
        let m = ok("x { a: 0.016 m * k_f }");
        let Value::Expr(e) = &only_field(&m).value else { panic!() };
        let ExprKind::Product { rest, .. } = &e.kind else { panic!() };
        assert!(matches!(&rest[0], ProductStep::Unit(u) if u.factors.len() == 1));
        assert!(matches!(&rest[1], ProductStep::Op { op: MulOp::Mul, .. }));
    }

    #[test]
    fn entries_on_following_lines_are_not_units() {
        let m =
            ok("mission m {\n robot: r\n world: w\n joint q1 { a: 1 }\n link 2 { a: 1 deg }\n x: 2 kgs\n}\n");
        let Item::Section(s) = &m.items[0] else { panic!() };
        assert_eq!(s.body.entries.len(), 5);
        let Entry::Field(f) = &s.body.entries[4] else { panic!() };
        let Value::Expr(e) = &f.value else { panic!() };
        assert_eq!(unit_names(e), vec!["kgs^1"], "an unknown unit still parses as a unit");
    }

    #[test]
    fn objects_tables_constraints() {
        let text = r#"
arm a {
  mount: { position: [0.1, 0, 0.07] m, rpy: [0, 90, 0] deg }
  dh standard {
    | pi/2 rad | 0 | 3*pi/2 rad | 0.1365 m | revolute q1 |
    | 0        | 0.4 m | 0    | 0        | fixed       |
  }
}
world w {
  obstacle tube: tube { center: [2, 0, 1.2] m, axis: +x }
}
mission m {
  constraint c1: end_effector inside tube.bore during a..b
  constraint c2: body height in [0.5, 1.2] m
  constraint c3: clearance >= 3 cm
}
"#;
        let m = ok(text);
        assert_eq!(m.items.len(), 3);
        let Item::Section(arm) = &m.items[0] else { panic!() };
        let Entry::Section(dh) = &arm.body.entries[1] else { panic!() };
        assert!(matches!(&dh.label, Some(Label::Name(n)) if n.text == "standard"));
        let Entry::Row(r) = &dh.body.entries[0] else { panic!() };
        assert_eq!(r.cells.len(), 5);
        assert!(matches!(&r.cells[4], Cell::Joint(j) if j.name.as_ref().unwrap().text == "q1"));
        let Item::Section(mission) = &m.items[2] else { panic!() };
        let Entry::Constraint(c) = &mission.body.entries[0] else { panic!() };
        assert_eq!(c.during.as_ref().unwrap().to.text, "b");
        assert!(matches!(&c.body, ConstraintBody::Region { region, .. } if region.dotted() == "tube.bore"));
    }

    #[test]
    fn ranges_are_exact() {
        let text = "uav neo { mass: 3.42 kg }";
        let m = ok(text);
        let f = only_field(&m);
        assert_eq!(&text[f.key.range.as_range()], "mass");
        assert_eq!(&text[f.value.range().as_range()], "3.42 kg");
    }

    #[test]
    fn recovery_reports_every_broken_item() {
        let text = "uav a {\n  mass = 3 kg\n}\narm b {\n  x: 1\n}\nrobot c {\n  y: [1, 2\n}\n";
        let p = parse(text);
        assert_eq!(p.errors.len(), 2, "{:#?}", p.errors);
        assert_eq!(p.module.items.len(), 1, "the good item in the middle is kept");
        assert_eq!(&text[p.errors[0].range.as_range()], "=");
        assert!(p.errors[0].help.as_deref().unwrap_or("").contains("name: value"));
        // The items left out keep their keyword and name.
        let broken: Vec<(Option<&str>, Option<&str>)> =
            p.module.broken.iter().map(|b| (b.keyword.as_deref(), b.name.as_deref())).collect();
        assert_eq!(broken, vec![(Some("uav"), Some("a")), (Some("robot"), Some("c"))]);
        let stray = parse("const k = (1 m\n");
        let names: Vec<Option<&str>> = stray.module.broken.iter().map(|b| b.name.as_deref()).collect();
        assert_eq!(names.first().copied().flatten(), Some("k"), "{:#?}", stray.module.broken);
    }

    /// Every file of the repository (missions, the stdlib, the broken corpus), and a large generated
    /// one, parses to the same tree and errors entry by entry as whole.
    #[test]
    fn sections_parsed_in_chunks_are_the_sections_parsed_whole() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut texts = Vec::new();
        for dir in ["missions", "missions/bench", "stdlib", "tests/corpus", "tests/corpus/lib"] {
            let Ok(entries) = std::fs::read_dir(root.join(dir)) else { continue };
            for e in entries.flatten() {
                if e.path().extension().is_some_and(|x| x == "mission")
                    && let Ok(t) = std::fs::read_to_string(e.path())
                {
                    texts.push(t);
                }
            }
        }
        assert!(texts.len() > 50, "{} files", texts.len());
        let mut big = String::from("world w {\n  bounds: { min: [-1, -1, 0] m, max: [1, 1, 1] m }\n");
        for i in 0..3000 {
            big.push_str(&format!(
                "  obstacle o{i}: box {{ center: [{i}, 0, 1] m, size: [1, 1, 1] m }} // {i}\n"
            ));
        }
        big.push_str("  region r: sphere { center: [0, 0, 1] m, radius: 1 m } obstacle z: box { size: [1, 1, 1] m },\n}\n");
        big.push_str("mission m {\n  waypoints {\n");
        for i in 0..3000 {
            big.push_str(&format!("    w{i}: config {{ position: [{i}, 0, 1] m }}\n"));
        }
        big.push_str("  }\n  constraint c: clearance >= 1 cm\n}\narm a { dh standard {\n | 0 | 0 | 0 | 1 m | fixed\n | 0 | 0 | 0 | 1 m | fixed |\n } }\n");
        texts.push(big.clone());
        // A large section with a syntax error: parsed whole again, for the same errors.
        texts.push(big.replace("o1500: box", "o1500 = box"));
        for t in &texts {
            assert_eq!(parse_with(t, 0), parse_with(t, usize::MAX), "{}", &t[..t.len().min(200)]);
        }
        let p = parse(&big);
        assert_eq!(p.errors.len(), 2, "{:#?}", p.errors);
        assert_eq!(p.module.items.len(), 3);
    }

    #[test]
    fn an_item_may_hold_lines_that_look_like_recovery_points() {
        // `arm : y` in column 0 is where parsing would resume after an error; inside a block that
        // parses, the item still runs on to its `}`.
        let text = "robot r {\nuav : x\narm : y\n}\nconst k = 2 m\n";
        let m = ok(text);
        assert_eq!(m.items.len(), 2);
        let Item::Section(s) = &m.items[0] else { panic!() };
        assert_eq!(s.body.entries.len(), 2);
        // And an error after such a line is found where it is, not at the slice's end (recovery
        // then resumes at those lines, as ever).
        let p = parse("robot r {\nuav : x\narm : y\n  z = 1\n}\nconst k = 2 m\n");
        assert_eq!(p.errors[0].message, "expected `:` (a field) or `{` (a section), found `=`");
        assert_eq!(p.errors[0].range, TextRange::new(30, 31));
    }

    #[test]
    fn entries_on_one_line_need_a_comma_and_are_kept() {
        let p = parse("uav a { m: 1 kg n: 2 kg, o: 3 kg }\n");
        assert_eq!(p.errors.len(), 1, "{:#?}", p.errors);
        assert_eq!(p.errors[0].range, TextRange::new(15, 15));
        assert!(p.errors[0].help.as_deref().unwrap_or("").contains("`uav a { m: 1 kg, n: 2 kg, o: 3 kg }`"));
        let Item::Section(s) = &p.module.items[0] else { panic!("the item is kept") };
        assert_eq!(s.body.entries.len(), 3);
    }

    #[test]
    fn a_row_without_its_closing_bar_is_split_from_the_next() {
        let text = "arm a {\n dh standard {\n  | 0 | 0 | 0 | 1 m | revolute q1 // c\n  | 0 | 0 | 0 | 1 m | fixed |\n }\n}\n";
        let p = parse(text);
        assert_eq!(p.errors.len(), 1, "{:#?}", p.errors);
        assert_eq!(
            &text[..p.errors[0].range.start],
            "arm a {\n dh standard {\n  | 0 | 0 | 0 | 1 m | revolute q1"
        );
        let Item::Section(arm) = &p.module.items[0] else { panic!("the item is kept") };
        let Entry::Section(dh) = &arm.body.entries[0] else { panic!() };
        let cells: Vec<usize> = dh
            .body
            .entries
            .iter()
            .map(|e| match e {
                Entry::Row(r) => r.cells.len(),
                _ => 0,
            })
            .collect();
        assert_eq!(cells, vec![5, 5]);
        let Entry::Row(second) = &dh.body.entries[1] else { panic!() };
        assert_eq!(&text[second.range.as_range()], "| 0 | 0 | 0 | 1 m | fixed |");
    }

    #[test]
    fn control_characters_are_named_not_echoed() {
        let p = parse("x { a: 1 m\u{1} }");
        assert!(p.errors[0].message.ends_with("found the control character U+0001"), "{:#?}", p.errors);
        assert!(!p.errors[0].message.contains('\u{1}'));
    }

    #[test]
    fn misspelt_keywords_get_a_did_you_mean() {
        let p = parse("mission m {\n constraint c: body heigth <= 2 m\n}\n");
        assert_eq!(p.errors[0].help.as_deref(), Some("did you mean `height`?"), "{:#?}", p.errors);
        assert_eq!(edit_distance("heigth", "height"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
    }

    #[test]
    fn a_non_ascii_name_is_said_to_be_one() {
        let p = parse("uav bøt { mass: 3 kg }");
        let help = p.errors.first().and_then(|e| e.help.clone()).unwrap_or_default();
        assert!(help.contains("ASCII"), "{:#?}", p.errors);
    }

    #[test]
    fn a_fractional_exponent_is_said_to_be_one() {
        let p = parse("x { a: 2 s^2.5 }");
        let help = p.errors.first().and_then(|e| e.help.clone()).unwrap_or_default();
        assert!(help.contains("exponents are whole numbers"), "{:#?}", p.errors);
        let p = parse("x { a: 2 .5 }");
        assert!(!p.errors.iter().any(|e| e.help.as_deref().unwrap_or("").contains("exponent")));
    }

    #[test]
    fn unclosed_brace_points_at_the_opener() {
        let text = "uav a {\n  mass: 3 kg\n\nmission m {\n}\n";
        let p = parse(text);
        assert_eq!(p.errors[0].kind, SyntaxErrorKind::Unclosed, "{:#?}", p.errors);
        assert_eq!(p.errors[0].range.start, 6);
        assert_eq!(p.module.items.len(), 1);
    }

    #[test]
    fn ranges_exclude_trailing_comments() {
        let text = "x {\n  a: 2 m // two \"metres\n  b: [1, 2] // done\n}";
        let m = ok(text);
        let Item::Section(s) = &m.items[0] else { panic!() };
        let got: Vec<&str> = s.body.entries.iter().map(|e| &text[e.range().as_range()]).collect();
        assert_eq!(got, vec!["a: 2 m", "b: [1, 2]"]);
    }

    #[test]
    fn comments_are_kept() {
        let m = ok("// head\nuav a { // tail\n}\n");
        assert_eq!(m.comments.len(), 2);
    }

    #[test]
    fn numbers_and_strings() {
        let p = parse("x { a: 1e400, b: \"a\\qb\", c: 2^99999999999 }");
        let kinds: Vec<_> = p.errors.iter().map(|e| e.kind).collect();
        assert_eq!(kinds, vec![SyntaxErrorKind::BadEscape, SyntaxErrorKind::BadNumber], "{:#?}", p.errors);
        let q = parse("x { a: 1_000.5 }");
        let Value::Expr(e) = &only_field(&q.module).value else { panic!() };
        assert!(matches!(e.kind, ExprKind::Number { value, .. } if value == 1000.5));
    }
}
