//! The syntax tree of an agent script, with source spans for diagnostics.

use crate::diag::Span;
use skyrs_api::ConfigValue;

#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PortRef {
    pub module: Ident,
    pub port: Ident,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExportTarget {
    /// `export inner.port as alias`
    Port(PortRef),
    /// `export inner.config.key as alias`
    Config { module: Ident, key: Ident },
}

#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    Module {
        ty: Ident,
        name: Ident,
    },
    Connect {
        from: PortRef,
        to: PortRef,
        span: Span,
    },
    Config {
        target: Ident,
        block: Block,
    },
    Include {
        path: String,
        once: bool,
        span: Span,
    },
    Load {
        name: String,
        span: Span,
    },
    Composite {
        name: Ident,
        body: Vec<Stmt>,
    },
    Export {
        target: ExportTarget,
        alias: Ident,
        span: Span,
    },
}

/// `{ key = value ... }`
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub entries: Vec<Entry>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub key: Ident,
    pub value: SValue,
}

/// A config value with its position.
#[derive(Clone, Debug, PartialEq)]
pub struct SValue {
    pub kind: ValueKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ValueKind {
    Bool(bool),
    Int(i64),
    Real(f64),
    Str(String),
    List(Vec<SValue>),
    Block(Block),
}

impl SValue {
    /// The value without positions.
    pub fn to_config(&self) -> ConfigValue {
        match &self.kind {
            ValueKind::Bool(b) => ConfigValue::Bool(*b),
            ValueKind::Int(i) => ConfigValue::Int(*i),
            ValueKind::Real(x) => ConfigValue::Real(*x),
            ValueKind::Str(s) => ConfigValue::Str(s.clone()),
            ValueKind::List(items) => {
                ConfigValue::List(items.iter().map(Self::to_config).collect())
            }
            ValueKind::Block(b) => b.to_config(),
        }
    }
}

impl Block {
    pub fn to_config(&self) -> ConfigValue {
        ConfigValue::Block(
            self.entries
                .iter()
                .map(|e| (e.key.text.clone(), e.value.to_config()))
                .collect(),
        )
    }

    /// Merges `other` into `self`: later keys replace earlier ones, nested blocks merge.
    pub fn merge(&mut self, other: &Block) {
        // Keys of `self` by position, hashed so that merging a block of many keys is linear.
        let mut at: std::collections::HashMap<String, usize> = self
            .entries
            .iter()
            .enumerate()
            .map(|(i, e)| (e.key.text.clone(), i))
            .collect();
        for entry in &other.entries {
            match at.get(&entry.key.text) {
                Some(&i) => {
                    let existing = &mut self.entries[i];
                    match (&mut existing.value.kind, &entry.value.kind) {
                        (ValueKind::Block(mine), ValueKind::Block(theirs)) => mine.merge(theirs),
                        _ => existing.value = entry.value.clone(),
                    }
                }
                None => {
                    at.insert(entry.key.text.clone(), self.entries.len());
                    self.entries.push(entry.clone());
                }
            }
        }
    }
}
