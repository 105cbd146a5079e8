//! Turning a `toml` error into one line with the TOML path of the field.
//!
//! `toml` reports a byte span but not the key path, so the document is parsed once more
//! into its spanned tree and the path is read off the node the span points at: a key
//! (unknown or duplicate keys), a value (wrong types, bad lengths), or a table header
//! (missing keys, whose name the message carries).

use std::ops::Range;
use std::path::Path;
use toml::de::{DeTable, DeValue};

/// A key or array element of the document with where it sits in the text.
struct Node {
    path: String,
    key: Option<Range<usize>>,
    value: Range<usize>,
}

fn walk(table: &DeTable<'_>, prefix: &str, out: &mut Vec<Node>) {
    for (k, v) in table.iter() {
        let path = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        out.push(Node {
            path: path.clone(),
            key: Some(k.span()),
            value: v.span(),
        });
        walk_value(v.get_ref(), &path, out);
    }
}

fn walk_value(v: &DeValue<'_>, path: &str, out: &mut Vec<Node>) {
    match v {
        DeValue::Table(t) => walk(t, path, out),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                let p = format!("{path}[{i}]");
                out.push(Node {
                    path: p.clone(),
                    key: None,
                    value: item.span(),
                });
                walk_value(item.get_ref(), &p, out);
            }
        }
        _ => {}
    }
}

/// The path of the node `span` points at: a key it equals, else the tightest value that
/// contains it (the deeper path on ties, so an array-of-tables element beats its array).
fn path_at(nodes: &[Node], span: &Range<usize>) -> Option<String> {
    if let Some(n) = nodes.iter().find(|n| n.key.as_ref() == Some(span)) {
        return Some(n.path.clone());
    }
    nodes
        .iter()
        .filter(|n| n.value.start <= span.start && span.end <= n.value.end)
        .min_by_key(|n| (n.value.end - n.value.start, usize::MAX - n.path.len()))
        .map(|n| n.path.clone())
}

/// The last key that starts on the line of `offset`, before it: the best guess at the
/// field a syntax error is in.
fn key_on_line(nodes: &[Node], text: &str, offset: usize) -> Option<String> {
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    nodes
        .iter()
        .filter_map(|n| n.key.as_ref().map(|k| (k, n)))
        .filter(|(k, _)| k.start >= line_start && k.start <= offset)
        .max_by_key(|(k, _)| k.start)
        .map(|(_, n)| n.path.clone())
}

/// 1-based line and column (in characters) of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = floor_char_boundary(text, offset.min(text.len()));
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before, |i| &before[i + 1..])
        .chars()
        .count()
        + 1;
    (line, col)
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The field named by serde's "missing field `x`" message.
fn missing_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("missing field `")?;
    rest.split('`').next()
}

fn join(prefix: Option<String>, key: &str) -> String {
    match prefix {
        Some(p) if !p.is_empty() => format!("{p}.{key}"),
        _ => key.to_string(),
    }
}

/// What serde calls a Rust type, as a user reads it (`f64` is `a number`).
const TYPE_WORDS: [(&str, &str); 17] = [
    ("f64", "a number"),
    ("f32", "a number"),
    ("i8", "a whole number from -128 to 127"),
    ("i16", "a whole number from -32768 to 32767"),
    ("i32", "a whole number from -2147483648 to 2147483647"),
    ("i64", "a whole number"),
    ("u8", "a whole number from 0 to 255"),
    ("u16", "a whole number from 0 to 65535"),
    ("u32", "a whole number from 0 to 4294967295"),
    ("u64", "a whole number >= 0"),
    ("usize", "a whole number >= 0"),
    ("a sequence", "an array"),
    ("a map", "a table"),
    ("a boolean", "true or false"),
    ("a borrowed string", "a string"),
    ("option", "a value"),
    ("unit", "nothing"),
];

/// What serde calls the value it found, as a user reads it (`floating point` is a
/// `number`).
const VALUE_WORDS: [(&str, &str); 4] = [
    ("floating point `", "number `"),
    ("integer `", "whole number `"),
    ("invalid type: sequence,", "invalid type: array,"),
    ("invalid type: map,", "invalid type: table,"),
];

/// `message` with serde's Rust words replaced by a user's: `expected f64` becomes
/// `expected a number`, `expected struct FormatSpec` `expected a table`.
pub(crate) fn plain_types(message: &str) -> String {
    let mut m = message.to_string();
    for (from, to) in VALUE_WORDS {
        m = m.replace(from, to);
    }
    let mut out = String::new();
    let mut rest = m.as_str();
    while let Some(i) = rest.find("expected ") {
        out.push_str(&rest[..i + "expected ".len()]);
        rest = &rest[i + "expected ".len()..];
        if let Some(after) = rest.strip_prefix("struct ") {
            let end = after
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(after.len());
            out.push_str("a table");
            rest = &after[end..];
            continue;
        }
        for (from, to) in TYPE_WORDS {
            let ends_word = rest[from.len().min(rest.len())..]
                .chars()
                .next()
                .is_none_or(|c| !(c.is_alphanumeric() || c == '_'));
            if rest.starts_with(from) && ends_word {
                out.push_str(to);
                rest = &rest[from.len()..];
                break;
            }
        }
    }
    out.push_str(rest);
    out
}

/// One-line [`crate::Error::input`] for a `toml` error on `text`.
pub(crate) fn toml_error(text: &str, source: &Path, e: &toml::de::Error) -> crate::Error {
    let message: String = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
    let message = plain_types(&message);
    let span = e.span().map(|s| {
        let start = floor_char_boundary(text, s.start.min(text.len()));
        start..floor_char_boundary(text, s.end.min(text.len())).max(start)
    });
    let mut nodes = Vec::new();
    let syntax = match DeTable::parse(text) {
        Ok(doc) => {
            walk(doc.get_ref(), "", &mut nodes);
            false
        }
        Err(_) => {
            let (doc, _) = DeTable::parse_recoverable(text);
            walk(doc.get_ref(), "", &mut nodes);
            true
        }
    };
    let at = span
        .as_ref()
        .map(|s| {
            let (l, c) = line_col(text, s.start);
            format!("line {l}, column {c}")
        })
        .unwrap_or_default();
    if syntax {
        let field = span
            .as_ref()
            .and_then(|s| key_on_line(&nodes, text, s.start))
            .unwrap_or_default();
        let msg = if at.is_empty() {
            format!("invalid TOML: {message}")
        } else {
            format!("invalid TOML at {at}: {message}")
        };
        return crate::Error::input(source, field, msg);
    }
    let container = span.as_ref().and_then(|s| path_at(&nodes, s));
    let (field, msg) = match missing_field(&message) {
        Some(key) => {
            let line = span.as_ref().map(|s| line_col(text, s.start).0);
            let msg = match (&container, line) {
                (Some(_), Some(l)) => format!("{message} (in the table starting at line {l})"),
                _ => message.clone(),
            };
            (join(container, key), msg)
        }
        None if at.is_empty() => (container.unwrap_or_default(), message),
        None => (container.unwrap_or_default(), format!("{message} ({at})")),
    };
    crate::Error::input(source, field, msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rust_type_names_become_words() {
        for (serde, user) in [
            (
                "invalid type: string \"x\", expected f64",
                "invalid type: string \"x\", expected a number",
            ),
            (
                "invalid value: integer `400`, expected i8",
                "invalid value: whole number `400`, expected a whole number from -128 to 127",
            ),
            (
                "invalid type: floating point `1.5`, expected i64",
                "invalid type: number `1.5`, expected a whole number",
            ),
            (
                "invalid type: integer `3`, expected struct FormatSpec",
                "invalid type: whole number `3`, expected a table",
            ),
            (
                "invalid type: map, expected a sequence",
                "invalid type: table, expected an array",
            ),
            (
                "invalid type: boolean `true`, expected u32",
                "invalid type: boolean `true`, expected a whole number from 0 to 4294967295",
            ),
            // Not a type: left alone.
            (
                "unknown variant `x`, expected one of `trn`, `rnd`",
                "unknown variant `x`, expected one of `trn`, `rnd`",
            ),
            (
                "invalid length 2, expected an array of length 3",
                "invalid length 2, expected an array of length 3",
            ),
        ] {
            assert_eq!(plain_types(serde), user);
        }
    }
}
