//! Text → syntax tree, with pest. Syntax errors become diagnostics in plain words.
//!
//! One file per job: `lexical` scans the text before pest (unclosed brackets and strings,
//! the nesting limit), `tree` walks pest's pairs into the syntax tree construct by construct,
//! `syntax_error` turns pest's errors into diagnostics with hints.

mod lexical;
mod syntax_error;
mod tree;

pub use lexical::MAX_NESTING;

use super::ast::*;
use crate::diag::{Diagnostic, FileId};
use lexical::{Lexical, check_nesting};
use pest::Parser;
use syntax_error::{TextKind, syntax_error};
use tree::{Converter, children};

#[derive(pest_derive::Parser)]
#[grammar = "script/agent.pest"]
struct AgentParser;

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

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn parse(text: &str) -> Vec<Stmt> {
        parse_file(FileId(0), text).unwrap_or_else(|d| panic!("{d:?}"))
    }

    /// The diagnostic for `text`, with its span as (line, col) of start and the text under it.
    pub(super) fn error(text: &str) -> (Diagnostic, (usize, usize), String) {
        let d = parse_file(FileId(0), text).unwrap_err();
        let span = d.span.unwrap();
        let mut map = crate::diag::SourceMap::default();
        map.add("t".into(), None, text.into());
        let at = map.file(FileId(0)).line_col(span.start);
        (d, at, text[span.start..span.end].to_string())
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
}
