//! Text → syntax tree, with pest. Syntax errors become diagnostics in plain words.

use super::ast::*;
use crate::diag::{Diagnostic, FileId, Span, did_you_mean};
use pest::Parser;
use pest::iterators::Pair;

#[derive(pest_derive::Parser)]
#[grammar = "script/agent.pest"]
struct AgentParser;

/// How deeply `{ }` and `( )` may nest (blocks, lists and composite bodies together). The
/// parser and every pass after it recurse once per level, so an unbounded depth would overflow
/// the stack; real agents nest a handful of levels.
pub const MAX_NESTING: usize = 64;

/// Parses a whole agent file.
pub fn parse_file(file: FileId, text: &str) -> Result<Vec<Stmt>, Diagnostic> {
    let lex = Lexical::scan(text);
    check_nesting(file, &lex)?;
    let mut pairs = AgentParser::parse(Rule::file, text)
        .map_err(|e| syntax_error(file, text, e, TextKind::File, &lex))?;
    let file_pair = pairs.next().expect("the file rule always yields one pair");
    let conv = Converter { file };
    file_pair
        .into_inner()
        .filter(|p| p.as_rule() != Rule::EOI)
        .map(|p| conv.statement(p))
        .collect()
}

/// A parsed `--set path=value`: the dotted path's segments and the value.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub module: Ident,
    pub key_path: Vec<Ident>,
    pub value: SValue,
}

/// Parses `module.key[.subkey...]=value`.
pub fn parse_override(file: FileId, text: &str) -> Result<Override, Diagnostic> {
    let lex = Lexical::scan(text);
    check_nesting(file, &lex)?;
    let mut pairs = AgentParser::parse(Rule::override_expr, text)
        .map_err(|e| syntax_error(file, text, e, TextKind::Override, &lex))?;
    let conv = Converter { file };
    let mut inner = children(pairs.next().expect("override_expr"));
    let path = inner.next().expect("override_path");
    let mut parts = children(path);
    let module = conv.ident(parts.next().expect("name"));
    let key_path: Vec<Ident> = parts.map(|p| conv.ident(p)).collect();
    // Each key of the path becomes one level of block around the value.
    if key_path.len() > MAX_NESTING {
        return Err(Diagnostic::at(
            key_path[MAX_NESTING].span,
            format!(
                "the key path has {} keys, more than the {MAX_NESTING} allowed",
                key_path.len()
            ),
        )
        .hint("--set MODULE.KEY=VALUE names a config key and, for blocks, a few sub-keys"));
    }
    let value = conv.value(inner.next().expect("value"))?;
    Ok(Override {
        module,
        key_path,
        value,
    })
}

struct Converter {
    file: FileId,
}

impl Converter {
    fn span(&self, pair: &Pair<Rule>) -> Span {
        let s = pair.as_span();
        Span {
            file: self.file,
            start: s.start(),
            end: s.end(),
        }
    }

    fn ident(&self, pair: Pair<Rule>) -> Ident {
        Ident {
            text: pair.as_str().to_string(),
            span: self.span(&pair),
        }
    }
}

/// The children of `pair` without keyword and punctuation tokens (rules only so that syntax
/// errors can name them).
fn children(pair: Pair<'_, Rule>) -> impl Iterator<Item = Pair<'_, Rule>> {
    pair.into_inner().filter(|p| {
        !matches!(
            p.as_rule(),
            Rule::kw_module
                | Rule::kw_connect
                | Rule::kw_load
                | Rule::kw_composite
                | Rule::kw_export
                | Rule::kw_as
                | Rule::kw_config
                | Rule::comma
                | Rule::semicolon
                | Rule::equals
                | Rule::dot
                | Rule::lbrace
                | Rule::rbrace
                | Rule::lparen
                | Rule::rparen
                | Rule::string_end
                | Rule::EOI
        )
    })
}

impl Converter {
    fn statement(&self, pair: Pair<Rule>) -> Result<Stmt, Diagnostic> {
        let span = self.span(&pair);
        let rule = pair.as_rule();
        let mut it = children(pair);
        let mut next = || it.next().expect("grammar guarantees the child");
        Ok(match rule {
            Rule::module_stmt => {
                let ty = self.ident(next());
                let name = self.ident(next());
                Stmt::Module { ty, name }
            }
            Rule::connect_stmt => {
                let from = self.port_ref(next());
                let to = self.port_ref(next());
                Stmt::Connect { from, to, span }
            }
            Rule::config_stmt => {
                let target = self.ident(next());
                let block = self.block(next())?;
                Stmt::Config { target, block }
            }
            Rule::include_stmt => {
                let kw = next();
                let once = kw.as_rule() == Rule::kw_include_once;
                let path = self.string(next())?;
                Stmt::Include { path, once, span }
            }
            Rule::load_stmt => Stmt::Load {
                name: self.string(next())?,
                span,
            },
            Rule::composite_stmt => {
                let name = self.ident(next());
                let body = it.map(|p| self.statement(p)).collect::<Result<_, _>>()?;
                Stmt::Composite { name, body }
            }
            Rule::export_stmt => {
                let target_pair = next();
                let alias = self.ident(next());
                let target = match target_pair.as_rule() {
                    Rule::export_config => {
                        let mut parts = children(target_pair);
                        let module = self.ident(parts.next().expect("name"));
                        let key = self.ident(parts.next().expect("key"));
                        ExportTarget::Config { module, key }
                    }
                    _ => ExportTarget::Port(self.port_ref(target_pair)),
                };
                Stmt::Export {
                    target,
                    alias,
                    span,
                }
            }
            other => unreachable!("not a statement rule: {other:?}"),
        })
    }

    fn port_ref(&self, pair: Pair<Rule>) -> PortRef {
        let span = self.span(&pair);
        let mut it = children(pair);
        let module = self.ident(it.next().expect("name"));
        let port = self.ident(it.next().expect("ident"));
        PortRef { module, port, span }
    }

    fn block(&self, pair: Pair<Rule>) -> Result<Block, Diagnostic> {
        let span = self.span(&pair);
        let entries: Vec<Entry> = children(pair)
            .map(|entry| {
                let mut it = children(entry);
                let key = self.ident(it.next().expect("key"));
                let value = self.value(it.next().expect("value"))?;
                Ok(Entry { key, value })
            })
            .collect::<Result<_, Diagnostic>>()?;
        // Within one block a repeated key is a typo (merging would silently keep the last);
        // repeating a key across config statements is the way to override, and stays legal.
        let mut seen: std::collections::HashMap<&str, &Ident> =
            std::collections::HashMap::with_capacity(entries.len());
        for e in &entries {
            if let Some(first) = seen.insert(&e.key.text, &e.key) {
                return Err(Diagnostic::at(
                    e.key.span,
                    format!("config key `{}` is given twice in one block", e.key.text),
                )
                .note(first.span, "first given here")
                .hint("remove one of them; to override a value, use a later config statement or --set"));
            }
        }
        Ok(Block { entries, span })
    }

    fn value(&self, pair: Pair<Rule>) -> Result<SValue, Diagnostic> {
        let span = self.span(&pair);
        let kind = match pair.as_rule() {
            Rule::block => ValueKind::Block(self.block(pair)?),
            Rule::list => ValueKind::List(
                children(pair)
                    .map(|p| self.value(p))
                    .collect::<Result<_, _>>()?,
            ),
            Rule::string => ValueKind::Str(self.string(pair)?),
            Rule::boolean => ValueKind::Bool(pair.as_str() == "true"),
            Rule::number => number(pair.as_str()).ok_or_else(|| {
                Diagnostic::at(span, format!("`{}` is not a valid number", pair.as_str())).hint(
                    "integers are decimal and fit in 64 bits (e.g. 3, -1); reals are written \
                     like 0.5, 2. or 1e-3; text needs quotes: \"text\"",
                )
            })?,
            other => unreachable!("not a value rule: {other:?}"),
        };
        Ok(SValue { kind, span })
    }

    fn string(&self, pair: Pair<Rule>) -> Result<String, Diagnostic> {
        let span = self.span(&pair);
        let raw = pair
            .into_inner()
            .find(|p| p.as_rule() == Rule::string_inner)
            .map_or("", |p| p.as_str());
        unescape(raw).ok_or_else(|| {
            Diagnostic::at(span, "unknown escape sequence in string")
                .hint("the escapes are \\\\, \\\", \\n and \\t")
        })
    }
}

/// The grammar's number token is loose (any run of digits, letters and dots after a digit), so
/// the exact syntax is checked here: `[+-]digits[.digits*][(e|E)[+-]digits]`.
fn number(text: &str) -> Option<ValueKind> {
    let body = text.strip_prefix(['+', '-']).unwrap_or(text);
    let (mantissa, exponent) = match body.find(['e', 'E']) {
        Some(i) => (&body[..i], Some(&body[i + 1..])),
        None => (body, None),
    };
    let (int_part, frac) = match mantissa.split_once('.') {
        Some((i, f)) => (i, Some(f)),
        None => (mantissa, None),
    };
    let digits = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
    let exp_ok = exponent.is_none_or(|e| {
        let e = e.strip_prefix(['+', '-']).unwrap_or(e);
        !e.is_empty() && digits(e)
    });
    if int_part.is_empty() || !digits(int_part) || !frac.is_none_or(digits) || !exp_ok {
        return None;
    }
    if frac.is_none() && exponent.is_none() {
        text.parse().ok().map(ValueKind::Int)
    } else {
        text.parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .map(ValueKind::Real)
    }
}

fn unescape(raw: &str) -> Option<String> {
    let mut out = String::with_capacity(raw.len());
    let mut chars = raw.chars();
    while let Some(c) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        out.push(match chars.next()? {
            '\\' => '\\',
            '"' => '"',
            'n' => '\n',
            't' => '\t',
            _ => return None,
        });
    }
    Some(out)
}

/// What a syntax error's message calls the end of the parsed text.
#[derive(Clone, Copy)]
enum TextKind {
    File,
    Override,
}

/// Turns pest's error into a diagnostic: what was expected in words, found what, where.
///
/// pest reports the farthest position it reached. Three cases get a better position or
/// message than that: an unterminated string (underlined from its opening quote), an error at
/// the end of the text caused by an unclosed `{` or `(` (reported at the opener, since the end
/// of the file shows nothing useful), and any other error at the end (reported right after the
/// last token, on the line that is incomplete).
fn syntax_error(
    file: FileId,
    text: &str,
    e: pest::error::Error<Rule>,
    kind: TextKind,
    lex: &Lexical,
) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let start = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let positives = match &e.variant {
        ErrorVariant::ParsingError { positives, .. } => positives.clone(),
        ErrorVariant::CustomError { .. } => Vec::new(),
    };
    let span = |start, end| Span { file, start, end };
    // pest stops at the `/` of a comment that never ends (it is not a comment to it), which
    // says nothing about the real mistake.
    if let Some(open) = lex.open_comment
        && open <= start
    {
        return Diagnostic::at(
            span(open, open + 2),
            "unterminated comment: this `/*` has no closing `*/`",
        )
        .hint("end the comment with `*/`, or use `//` for a comment to the end of the line");
    }
    if positives.contains(&Rule::string_end)
        && let Some(&quote) = lex.open_strings.iter().rev().find(|&&q| q < start)
    {
        return Diagnostic::at(
            span(quote, start),
            "unterminated string: missing closing `\"`",
        )
        .hint("a string ends on the line it starts; write `\\\"` for a quote inside it");
    }
    let end_word = match kind {
        TextKind::File => "end of file",
        TextKind::Override => "end of the --set text",
    };
    let at_end = text[start..].trim().is_empty();
    if at_end && let Some(&(open, ch)) = lex.unclosed.last() {
        let close = if ch == '{' { '}' } else { ')' };
        return Diagnostic::at(
            span(open, open + 1),
            format!("unclosed `{ch}`: the {end_word} came before its `{close}`"),
        )
        .hint(format!(
            "add the `{close}` that ends what this `{ch}` opens"
        ));
    }
    let (span, found) = if at_end {
        // Just after the last token, so the incomplete line is the one shown.
        let p = text.trim_end().len();
        (span(p, p), end_word.to_string())
    } else {
        let end = token_end(text, start);
        let tok = &text[start..end];
        if is_keyword(tok) {
            // A keyword where a name belongs usually means the name is missing at the end of
            // the previous line: point there rather than at the next statement.
            let prev = text[..start].trim_end().len();
            let on_earlier_line = text[prev..start].contains('\n');
            let at = if on_earlier_line {
                span(prev, prev)
            } else {
                span(start, end)
            };
            (at, format!("keyword `{tok}`"))
        } else {
            (span(start, end), format!("`{tok}`"))
        }
    };
    let expected = expected_words(&positives);
    // A misspelt keyword (`conect a.x, b.y`) reads as the start of `NAME.config = ...`, so pest
    // expects a `.` after it: name the word instead.
    if expected == "`.`" {
        let before = text[..start].trim_end();
        // Step over the whole non-word character: it may be several bytes (a BOM, `é`).
        let word_start = before
            .rfind(|c: char| !(c.is_alphanumeric() || c == '_'))
            .map_or(0, |i| {
                i + before[i..].chars().next().map_or(1, char::len_utf8)
            });
        let word = &before[word_start..];
        let starts_statement = text[..word_start].trim_end().is_empty()
            || text[..word_start].ends_with(['\n', ' ', '\t']);
        if starts_statement
            && let Some(k) = did_you_mean(
                word,
                [
                    "module",
                    "connect",
                    "include",
                    "include_once",
                    "load",
                    "composite",
                    "export",
                ],
            )
        {
            return Diagnostic::at(
                Span {
                    file,
                    start: word_start,
                    end: before.len(),
                },
                format!("syntax error: unknown statement `{word}`"),
            )
            .hint(format!("did you mean `{k}`?"));
        }
    }
    let message = if expected.is_empty() {
        format!("syntax error at {found}")
    } else {
        format!("syntax error: expected {expected}, found {found}")
    };
    let mut d = Diagnostic::at(span, message);
    // A `{` left open earlier usually explains an error further down (the next statement is
    // read as a config entry): show it.
    if let Some(&(open, ch)) = lex.unclosed.iter().rev().find(|(o, _)| *o < span.start) {
        d = d.note(
            Span {
                file,
                start: open,
                end: open + 1,
            },
            format!("this `{ch}` is never closed"),
        );
    }
    let hint = match kind {
        _ if found.starts_with("keyword") && expected.contains("a name") => {
            "statement keywords (`module`, `connect`, `include`, `load`, `composite`, `export`) \
             cannot be names; is a name missing before it?"
        }
        TextKind::File => {
            "statements are `module TYPE NAME`, `connect A.port, B.port`, \
             `NAME.config = { key = value }`, `include \"file\"`, `composite NAME { ... }`, \
             `export m.port as p`, `load \"plugin\"`"
        }
        TextKind::Override if expected.contains("a value") => {
            "the value uses script syntax: a number, true/false, a quoted string \
             (--set 'maze.file=\"x.txt\"') or a list (--set 'maze.start=(1, 3)')"
        }
        TextKind::Override => "write --set MODULE.KEY=VALUE, e.g. --set learner.gamma=0.9",
    };
    d.hint(hint)
}

/// The words that start a statement (see `keyword` in the grammar).
fn is_keyword(word: &str) -> bool {
    matches!(
        word,
        "module" | "connect" | "include" | "include_once" | "load" | "composite" | "export"
    )
}

/// The end of the token starting at `start`: a word (with `.` and `/`), a string up to its
/// closing quote or the end of the line, or a single character.
fn token_end(text: &str, start: usize) -> usize {
    let rest = &text[start..];
    let is_word = |c: char| c.is_alphanumeric() || matches!(c, '_' | '.' | '/' | '+' | '-');
    let len = match rest.chars().next() {
        None => 0,
        Some('"') => rest[1..].find(['"', '\n']).map_or(rest.len(), |i| {
            i + 1 + usize::from(rest[i + 1..].starts_with('"'))
        }),
        Some(c) if is_word(c) => rest.find(|c: char| !is_word(c)).unwrap_or(rest.len()),
        Some(c) => c.len_utf8(),
    };
    start + len
}

/// "a, b or c" from the rules pest expected, in words; the alternatives of one construct
/// (every statement keyword, every kind of value) are named once.
fn expected_words(positives: &[Rule]) -> String {
    let statement_start = positives
        .iter()
        .any(|r| matches!(r, Rule::kw_module | Rule::module_stmt));
    let value_start = positives.contains(&Rule::number);
    let mut words: Vec<&str> = positives
        .iter()
        .filter(|r| {
            let part_of_statement = matches!(
                r,
                Rule::kw_module
                    | Rule::module_stmt
                    | Rule::kw_connect
                    | Rule::connect_stmt
                    | Rule::config_stmt
                    | Rule::kw_include
                    | Rule::kw_include_once
                    | Rule::include_stmt
                    | Rule::kw_load
                    | Rule::load_stmt
                    | Rule::kw_composite
                    | Rule::composite_stmt
                    | Rule::kw_export
                    | Rule::export_stmt
                    | Rule::name
            );
            // `(` and `{` are reported as the first token of a list and a block.
            let part_of_value = matches!(
                r,
                Rule::block
                    | Rule::list
                    | Rule::string
                    | Rule::number
                    | Rule::boolean
                    | Rule::lparen
                    | Rule::lbrace
            );
            !(statement_start && part_of_statement || value_start && part_of_value)
        })
        .filter_map(|r| rule_word(*r))
        .collect();
    words.sort();
    words.dedup();
    if statement_start {
        words.insert(0, "a statement");
    }
    if value_start {
        words.insert(0, "a value");
    }
    // "end of file" reads best last.
    if let Some(i) = words.iter().position(|w| *w == "end of file") {
        let w = words.remove(i);
        words.push(w);
    }
    match words.split_last() {
        None => String::new(),
        Some((last, [])) => last.to_string(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

fn rule_word(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::module_stmt | Rule::kw_module => "`module`",
        Rule::connect_stmt | Rule::kw_connect => "`connect`",
        Rule::config_stmt => "`NAME.config = { ... }`",
        Rule::include_stmt | Rule::kw_include | Rule::kw_include_once => "`include`",
        Rule::load_stmt | Rule::kw_load => "`load`",
        Rule::composite_stmt | Rule::kw_composite => "`composite`",
        Rule::export_stmt | Rule::kw_export => "`export`",
        Rule::kw_as => "`as`",
        Rule::kw_config => "`config`",
        Rule::ident | Rule::name | Rule::decl_name => "a name",
        Rule::port_ref | Rule::export_port => "a port `module.port`",
        Rule::export_config => "`module.config.key`",
        Rule::block => "a block `{ ... }`",
        Rule::entry => "`key = value`",
        Rule::list => "a list `( ... )`",
        Rule::string => "a string `\"...\"`",
        Rule::boolean | Rule::number => "a value",
        Rule::comma => "`,`",
        Rule::semicolon => "`;`",
        Rule::equals => "`=`",
        Rule::dot => "`.`",
        Rule::lbrace => "`{`",
        Rule::rbrace => "`}`",
        Rule::lparen => "`(`",
        Rule::rparen => "`)`",
        Rule::string_end => "`\"`",
        Rule::override_path => "`MODULE.KEY`",
        Rule::EOI => "end of file",
        _ => return None,
    })
}

/// What a lexical scan of the whole text finds, independent of where pest stopped: brackets
/// never closed and strings never terminated (byte offsets of the opener / opening quote), a
/// block comment never ended, and the first opener nested deeper than [`MAX_NESTING`]. The
/// scan is linear in the text and uses no recursion, so it runs before pest (whose descent
/// is recursive) to refuse text nested too deeply for it.
#[derive(Debug, Default)]
struct Lexical {
    unclosed: Vec<(usize, char)>,
    open_strings: Vec<usize>,
    open_comment: Option<usize>,
    too_deep: Option<(usize, char)>,
}

impl Lexical {
    fn scan(text: &str) -> Self {
        let mut out = Lexical::default();
        let mut stack: Vec<(usize, char)> = Vec::new();
        // Openers of each kind on the stack: a closer with none of its kind open is skipped
        // without searching the stack (which would make a run of them quadratic).
        let (mut braces, mut parens) = (0usize, 0usize);
        let mut chars = text.char_indices().peekable();
        while let Some((i, c)) = chars.next() {
            match c {
                '/' if chars.peek().is_some_and(|&(_, n)| n == '/') => {
                    skip_line(&mut chars);
                }
                '#' => skip_line(&mut chars),
                '/' if chars.peek().is_some_and(|&(_, n)| n == '*') => {
                    chars.next();
                    let mut prev = ' ';
                    let mut closed = false;
                    for (_, c) in chars.by_ref() {
                        if prev == '*' && c == '/' {
                            closed = true;
                            break;
                        }
                        prev = c;
                    }
                    if !closed {
                        out.open_comment = Some(i);
                    }
                }
                '"' => loop {
                    match chars.peek().map(|&(_, c)| c) {
                        None | Some('\n') => {
                            out.open_strings.push(i);
                            break;
                        }
                        Some('"') => {
                            chars.next();
                            break;
                        }
                        Some('\\') => {
                            chars.next();
                            if chars.peek().is_some_and(|&(_, c)| c != '\n') {
                                chars.next();
                            }
                        }
                        Some(_) => {
                            chars.next();
                        }
                    }
                },
                '{' | '(' => {
                    stack.push((i, c));
                    if c == '{' {
                        braces += 1;
                    } else {
                        parens += 1;
                    }
                    if stack.len() > MAX_NESTING && out.too_deep.is_none() {
                        out.too_deep = Some((i, c));
                    }
                }
                '}' | ')' => {
                    let open = if c == '}' { '{' } else { '(' };
                    let open_of_kind = if c == '}' { braces } else { parens };
                    // Close the nearest matching opener; openers skipped over stay unclosed.
                    if open_of_kind > 0
                        && let Some(k) = stack.iter().rposition(|&(_, o)| o == open)
                    {
                        for &(_, o) in &stack[k..] {
                            if o == '{' {
                                braces -= 1;
                            } else {
                                parens -= 1;
                            }
                        }
                        out.unclosed.extend(stack.drain(k..).skip(1));
                    }
                }
                _ => {}
            }
        }
        out.unclosed.extend(stack);
        out.unclosed.sort_unstable();
        out
    }
}

/// Refuses text nested deeper than [`MAX_NESTING`], at the first opener too deep.
fn check_nesting(file: FileId, lex: &Lexical) -> Result<(), Diagnostic> {
    let Some((at, ch)) = lex.too_deep else {
        return Ok(());
    };
    let what = if ch == '{' {
        "blocks and composites"
    } else {
        "lists"
    };
    Err(Diagnostic::at(
        Span {
            file,
            start: at,
            end: at + 1,
        },
        format!("this `{ch}` is nested more than {MAX_NESTING} levels deep"),
    )
    .hint(format!(
        "{what} may nest at most {MAX_NESTING} levels (counting `{{ }}` and `( )` together); flatten the structure"
    )))
}

fn skip_line(chars: &mut std::iter::Peekable<std::str::CharIndices<'_>>) {
    while chars.next_if(|&(_, c)| c != '\n').is_some() {}
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Vec<Stmt> {
        parse_file(FileId(0), text).unwrap_or_else(|d| panic!("{d:?}"))
    }

    #[test]
    fn parses_every_statement_kind() {
        let stmts = parse(
            r#"
            // a comment
            include_once "common.agent"
            load "tiles"
            module MazeTask maze   /* block comment */
            connect maze.state, lrn.state
            lrn.config = { alpha = 0.3, gamma = 9e-1; n = 3 list = (1, 2.5, "x") nested = { on = true } }
            composite Pair {
                module A a
                export a.out as out
                export a.config.k as k
            }
            "#,
        );
        assert_eq!(stmts.len(), 6);
        assert!(
            matches!(&stmts[0], Stmt::Include { once: true, path, .. } if path == "common.agent")
        );
        let Stmt::Config { block, .. } = &stmts[4] else {
            panic!()
        };
        assert_eq!(
            block.to_config().to_string(),
            "{ alpha = 0.3 gamma = 0.9 n = 3 list = (1, 2.5, \"x\") nested = { on = true } }"
        );
        let Stmt::Composite { body, .. } = &stmts[5] else {
            panic!()
        };
        assert!(matches!(
            &body[2],
            Stmt::Export {
                target: ExportTarget::Config { .. },
                ..
            }
        ));
    }

    #[test]
    fn keywords_are_not_name_prefixes() {
        let stmts = parse("module T modulex\nconnector.config = {}");
        assert!(matches!(&stmts[1], Stmt::Config { target, .. } if target.text == "connector"));
    }

    #[test]
    fn syntax_errors_point_at_the_token() {
        let d = parse_file(FileId(0), "module T a\nconect a.x, b.y\n").unwrap_err();
        let span = d.span.unwrap();
        assert_eq!((span.start, span.end), (11, 17));
        assert!(
            d.message.contains("unknown statement `conect`"),
            "{}",
            d.message
        );
        assert_eq!(d.hint.as_deref(), Some("did you mean `connect`?"));
    }

    /// The diagnostic for `text`, with its span as (line, col) of start and the text under it.
    fn error(text: &str) -> (Diagnostic, (usize, usize), String) {
        let d = parse_file(FileId(0), text).unwrap_err();
        let span = d.span.unwrap();
        let mut map = crate::diag::SourceMap::default();
        map.add("t".into(), None, text.into());
        let at = map.file(FileId(0)).line_col(span.start);
        (d, at, text[span.start..span.end].to_string())
    }

    #[test]
    fn punctuation_is_named_where_it_is_missing() {
        let (d, at, _) = error("module T a\nconnect a.x b.y\n");
        assert_eq!(d.message, "syntax error: expected `,`, found `b.y`");
        assert_eq!(at, (2, 13));
        let (d, at, _) = error("a.config { k = 1 }\n");
        assert_eq!(d.message, "syntax error: expected `=`, found `{`");
        assert_eq!(at, (1, 10));
    }

    #[test]
    fn unclosed_brackets_are_reported_at_the_opener() {
        let (d, at, _) = error("a.config = {\n  k = (1, 2)\n\n");
        assert_eq!(
            d.message,
            "unclosed `{`: the end of file came before its `}`"
        );
        assert_eq!(at, (1, 12));
        // Not at the end: the error is where parsing stopped, with a note at the opener.
        let (d, _, _) = error("a.config = {\n  k = 1\nmodule T b\n");
        assert!(d.message.contains("found `T`"), "{}", d.message);
        assert_eq!(d.notes.len(), 1);
        assert_eq!(d.notes[0].1, "this `{` is never closed");
    }

    #[test]
    fn brackets_in_strings_and_comments_do_not_count() {
        let lex = Lexical::scan("a = \"{(\" // {\n/* ( */ # {\nb = { c = \"\\\"}\" }\n");
        assert!(lex.unclosed.is_empty(), "{lex:?}");
        assert!(lex.open_strings.is_empty(), "{lex:?}");
    }

    #[test]
    fn unterminated_strings_are_underlined_from_the_quote() {
        let (d, at, under) = error("include \"x.agent\nmodule T a\n");
        assert_eq!(d.message, "unterminated string: missing closing `\"`");
        assert_eq!(at, (1, 9));
        assert_eq!(under, "\"x.agent");
    }

    #[test]
    fn a_missing_name_is_reported_where_it_belongs() {
        // The next statement's keyword is not taken as the name.
        let (d, at, _) = error("module T\nmodule U u\n");
        assert_eq!(
            d.message,
            "syntax error: expected a name, found keyword `module`"
        );
        assert_eq!(at, (1, 9));
        let (d, at, _) = error("module T");
        assert_eq!(
            d.message,
            "syntax error: expected a name, found end of file"
        );
        assert_eq!(at, (1, 9));
        assert!(parse_file(FileId(0), "composite export { }").is_err());
    }

    #[test]
    fn numbers_are_checked_as_one_token() {
        for bad in ["1.2.3", "0x10", "1e", "1e+", "3a", "1_000", "1e999"] {
            let (d, _, under) = error(&format!("a.config = {{ k = {bad} }}"));
            assert_eq!(d.message, format!("`{bad}` is not a valid number"));
            assert_eq!(under, bad);
        }
        let stmts = parse("a.config = { a = 2. b = -1 c = 1e-3 d = +4 e = 1.5E2 }");
        let Stmt::Config { block, .. } = &stmts[0] else {
            panic!()
        };
        assert_eq!(
            block.to_config().to_string(),
            "{ a = 2.0 b = -1 c = 0.001 d = 4 e = 150.0 }"
        );
    }

    #[test]
    fn a_key_given_twice_in_one_block_is_an_error() {
        let (d, at, _) = error("a.config = { k = 1, j = 2, k = 3 }");
        assert_eq!(d.message, "config key `k` is given twice in one block");
        assert_eq!(at, (1, 28));
        assert_eq!(d.notes[0].1, "first given here");
        // Across statements, later keys override.
        parse("a.config = { k = 1 }\na.config = { k = 2 }");
    }

    #[test]
    fn a_byte_order_mark_is_skipped() {
        let stmts = parse("\u{feff}module T a\r\n");
        assert!(matches!(&stmts[0], Stmt::Module { name, .. } if name.text == "a"));
    }

    #[test]
    fn overrides_parse_paths_and_values() {
        let o = parse_override(FileId(0), "lrn.alpha.init=0.5").unwrap();
        assert_eq!(o.module.text, "lrn");
        assert_eq!(o.key_path.len(), 2);
        assert_eq!(o.value.kind, ValueKind::Real(0.5));
        assert!(parse_override(FileId(0), "lrn=1").is_err());
    }

    #[test]
    fn nesting_deeper_than_the_limit_is_refused_at_the_opener() {
        // At the limit: parsed (in a test thread's small stack, so there is room to spare).
        let ok = format!(
            "a.config = {{ k = {}1{} }}",
            "(".repeat(MAX_NESTING - 1),
            ")".repeat(MAX_NESTING - 1)
        );
        parse(&ok);
        for depth in [MAX_NESTING, 100_000] {
            let lists = format!(
                "a.config = {{ k = {}1{} }}",
                "(".repeat(depth),
                ")".repeat(depth)
            );
            let (d, at, under) = error(&lists);
            assert_eq!(
                d.message,
                format!("this `(` is nested more than {MAX_NESTING} levels deep")
            );
            // The block's `{` is level 1, so the (MAX_NESTING)th `(` is the first too deep.
            assert_eq!(at, (1, 17 + MAX_NESTING));
            assert_eq!(under, "(");
        }
        let blocks = format!(
            "a.config = {}{}",
            "{ k = ".repeat(100_000),
            "}".repeat(100_000)
        );
        let (d, _, _) = error(&blocks);
        assert!(
            d.message.contains("`{` is nested more than"),
            "{}",
            d.message
        );
        let composites = format!(
            "{}{}",
            "composite C { ".repeat(100_000),
            "}".repeat(100_000)
        );
        let (d, _, _) = error(&composites);
        assert!(
            d.message.contains("`{` is nested more than"),
            "{}",
            d.message
        );
        // Unclosed or mismatched, as deep: the same, and in linear time.
        let (d, _, _) = error(&"{)".repeat(100_000));
        assert!(d.message.contains("nested more than"), "{}", d.message);
    }

    #[test]
    fn overrides_are_limited_like_scripts() {
        let deep = format!("m.k={}1{}", "(".repeat(100_000), ")".repeat(100_000));
        let d = parse_override(FileId(0), &deep).unwrap_err();
        assert!(d.message.contains("nested more than"), "{}", d.message);
        let long = format!("m{}=1", ".k".repeat(100_000));
        let d = parse_override(FileId(0), &long).unwrap_err();
        assert!(
            d.message.contains("key path has 100000 keys"),
            "{}",
            d.message
        );
        assert_eq!(d.span.unwrap().start, 1 + 2 * MAX_NESTING + 1);
    }

    #[test]
    fn an_unterminated_block_comment_is_named() {
        let (d, at, under) = error("module T a\n/* note\nmodule U b\n");
        assert_eq!(
            d.message,
            "unterminated comment: this `/*` has no closing `*/`"
        );
        assert_eq!(at, (2, 1));
        assert_eq!(under, "/*");
    }

    /// Found by fuzzing: a multi-byte character before a word where `.` is expected.
    #[test]
    fn multi_byte_character_before_a_misspelt_keyword_is_a_diagnostic() {
        for text in [
            "\u{feff}e that w",
            "é conect a.x, b.y",
            "module A a\n\u{00e9}x y",
        ] {
            assert!(parse_file(FileId(0), text).is_err(), "{text:?}");
        }
    }
}
