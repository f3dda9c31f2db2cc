//! The lexical scan that runs before pest, and the nesting limit it enforces.

use crate::diag::{Diagnostic, FileId, Span};

/// How deeply `{ }` and `( )` may nest (blocks, lists and composite bodies together). The
/// parser and every pass after it recurse once per level, so an unbounded depth would overflow
/// the stack; real agents nest a handful of levels.
pub const MAX_NESTING: usize = 64;

/// What a lexical scan of the whole text finds, independent of where pest stopped: brackets
/// never closed and strings never terminated (byte offsets of the opener / opening quote), a
/// block comment never ended, and the first opener nested deeper than [`MAX_NESTING`]. The
/// scan is linear in the text and uses no recursion, so it runs before pest (whose descent
/// is recursive) to refuse text nested too deeply for it.
#[derive(Debug, Default)]
pub(super) struct Lexical {
    pub(super) unclosed: Vec<(usize, char)>,
    pub(super) open_strings: Vec<usize>,
    pub(super) open_comment: Option<usize>,
    too_deep: Option<(usize, char)>,
}

impl Lexical {
    pub(super) fn scan(text: &str) -> Self {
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
pub(super) fn check_nesting(file: FileId, lex: &Lexical) -> Result<(), Diagnostic> {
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
    use crate::script::parse::parse_override;
    use crate::script::parse::tests::{error, parse};

    #[test]
    fn brackets_in_strings_and_comments_do_not_count() {
        let lex = Lexical::scan("a = \"{(\" // {\n/* ( */ # {\nb = { c = \"\\\"}\" }\n");
        assert!(lex.unclosed.is_empty(), "{lex:?}");
        assert!(lex.open_strings.is_empty(), "{lex:?}");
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
}
