//! pest's pairs → the syntax tree, one method per construct: statements, port references,
//! config blocks, values, strings and numbers.

use super::Rule;
use crate::diag::{Diagnostic, FileId, Span};
use crate::script::ast::*;
use pest::iterators::Pair;

pub(super) struct Converter {
    pub(super) file: FileId,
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

    pub(super) fn ident(&self, pair: Pair<Rule>) -> Ident {
        Ident {
            text: pair.as_str().to_string(),
            span: self.span(&pair),
        }
    }
}

/// The children of `pair` without keyword and punctuation tokens (rules only so that syntax
/// errors can name them).
pub(super) fn children(pair: Pair<'_, Rule>) -> impl Iterator<Item = Pair<'_, Rule>> {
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
    pub(super) fn statement(&self, pair: Pair<Rule>) -> Result<Stmt, Diagnostic> {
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

    pub(super) fn value(&self, pair: Pair<Rule>) -> Result<SValue, Diagnostic> {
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

#[cfg(test)]
mod tests {
    use crate::script::ast::*;
    use crate::script::parse::tests::{error, parse};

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
}
