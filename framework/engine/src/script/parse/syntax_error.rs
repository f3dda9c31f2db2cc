//! pest's errors → diagnostics: what was expected in words, what was found, where, and a hint.

use super::Rule;
use super::lexical::Lexical;
use crate::diag::{Diagnostic, FileId, Span, did_you_mean};

/// What a syntax error's message calls the end of the parsed text.
#[derive(Clone, Copy)]
pub(super) enum TextKind {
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
pub(super) fn syntax_error(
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

#[cfg(test)]
mod tests {
    use crate::diag::FileId;
    use crate::script::parse::parse_file;
    use crate::script::parse::tests::error;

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
