//! A small YAML tree with line numbers, built from `yaml-rust2` parser events.
//!
//! The ready-made `YamlLoader` forgets where each node came from and whether a
//! scalar was quoted; rcl needs both (quoted scalars are always strings, and
//! errors should name a line).

use yaml_rust2::parser::{Event, MarkedEventReceiver, Parser, Tag};
use yaml_rust2::scanner::{Marker, TScalarStyle};

use crate::value::{homogeneous_array, type_plain_scalar, ParamValue};

/// Deepest nesting accepted; keeps the recursive walks far from the stack limit.
pub(crate) const MAX_DEPTH: usize = 64;

/// One YAML node and the (1-based) line it starts on.
#[derive(Debug, Clone)]
pub(crate) struct Node {
    pub(crate) line: usize,
    pub(crate) kind: NodeKind,
}

#[derive(Debug, Clone)]
pub(crate) enum NodeKind {
    /// A scalar; `verbatim` is true for quoted/block scalars and `!!str` tags,
    /// which rcl never types as bool or number.
    Scalar {
        text: String,
        verbatim: bool,
    },
    Sequence(Vec<Node>),
    Mapping(Vec<(Node, Node)>),
    /// `*alias`: rejected by rcl ("Will not support aliasing"), and here.
    Alias,
}

impl Node {
    /// The text of a scalar used as a key, if it is one.
    pub(crate) fn key_text(&self) -> Option<&str> {
        match &self.kind {
            NodeKind::Scalar { text, .. } => Some(text),
            _ => None,
        }
    }

    /// A plain `~`, `null` or empty scalar (also what an empty document yields).
    pub(crate) fn is_null(&self) -> bool {
        matches!(&self.kind, NodeKind::Scalar { text, verbatim: false }
            if matches!(text.as_str(), "" | "~" | "null" | "Null" | "NULL"))
    }
}

/// A YAML syntax error: 1-based line and the parser's message.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SyntaxError {
    pub(crate) line: usize,
    pub(crate) message: String,
}

enum Frame {
    Sequence {
        line: usize,
        items: Vec<Node>,
    },
    Mapping {
        line: usize,
        entries: Vec<(Node, Node)>,
        key: Option<Node>,
    },
}

#[derive(Default)]
struct TreeBuilder {
    stack: Vec<Frame>,
    documents: Vec<Node>,
    error: Option<SyntaxError>,
}

impl TreeBuilder {
    fn push(&mut self, node: Node) {
        match self.stack.last_mut() {
            None => self.documents.push(node),
            Some(Frame::Sequence { items, .. }) => items.push(node),
            Some(Frame::Mapping { entries, key, .. }) => match key.take() {
                None => *key = Some(node),
                Some(k) => entries.push((k, node)),
            },
        }
    }

    fn open(&mut self, frame: Frame, line: usize) {
        if self.stack.len() >= MAX_DEPTH {
            self.error = Some(SyntaxError {
                line,
                message: format!("nesting deeper than {MAX_DEPTH} levels"),
            });
        } else {
            self.stack.push(frame);
        }
    }
}

fn is_str_tag(tag: &Option<Tag>) -> bool {
    tag.as_ref().is_some_and(|t| {
        t.suffix == "str" && matches!(t.handle.as_str(), "tag:yaml.org,2002:" | "!!")
    })
}

impl MarkedEventReceiver for TreeBuilder {
    fn on_event(&mut self, event: Event, mark: Marker) {
        if self.error.is_some() {
            return;
        }
        let line = mark.line();
        match event {
            Event::Scalar(text, style, _anchor, tag) => {
                let verbatim = style != TScalarStyle::Plain || is_str_tag(&tag);
                self.push(Node {
                    line,
                    kind: NodeKind::Scalar { text, verbatim },
                });
            }
            Event::Alias(_) => self.push(Node {
                line,
                kind: NodeKind::Alias,
            }),
            Event::SequenceStart(..) => self.open(
                Frame::Sequence {
                    line,
                    items: Vec::new(),
                },
                line,
            ),
            Event::MappingStart(..) => self.open(
                Frame::Mapping {
                    line,
                    entries: Vec::new(),
                    key: None,
                },
                line,
            ),
            Event::SequenceEnd | Event::MappingEnd => {
                let node = match self.stack.pop() {
                    Some(Frame::Sequence { line, items }) => Node {
                        line,
                        kind: NodeKind::Sequence(items),
                    },
                    Some(Frame::Mapping { line, entries, .. }) => Node {
                        line,
                        kind: NodeKind::Mapping(entries),
                    },
                    None => return,
                };
                self.push(node);
            }
            Event::Nothing
            | Event::StreamStart
            | Event::StreamEnd
            | Event::DocumentStart
            | Event::DocumentEnd => {}
        }
    }
}

/// Parses every document of `text` into trees.
pub(crate) fn parse_documents(text: &str) -> Result<Vec<Node>, SyntaxError> {
    // Pull events one by one: `Parser::load` recurses once per nesting level and
    // can overflow the stack on hostile input; this loop cannot.
    let mut builder = TreeBuilder::default();
    let mut parser = Parser::new_from_str(text);
    loop {
        let (event, mark) = parser.next_token().map_err(|e| SyntaxError {
            line: e.marker().line(),
            message: e.info().to_owned(),
        })?;
        let done = event == Event::StreamEnd;
        builder.on_event(event, mark);
        if let Some(e) = builder.error.take() {
            return Err(e);
        }
        if done {
            return Ok(builder.documents);
        }
    }
}

/// Types a value node (scalar or sequence of scalars); `Err` holds the reason.
pub(crate) fn node_to_value(node: &Node) -> Result<ParamValue, String> {
    match &node.kind {
        NodeKind::Scalar { text, verbatim } => {
            if *verbatim {
                Ok(ParamValue::String(text.clone()))
            } else {
                type_plain_scalar(text)
            }
        }
        NodeKind::Sequence(items) => {
            let mut values = Vec::with_capacity(items.len());
            for (index, item) in items.iter().enumerate() {
                match &item.kind {
                    NodeKind::Scalar { .. } => values.push(
                        node_to_value(item).map_err(|e| format!("array element {index}: {e}"))?,
                    ),
                    NodeKind::Sequence(_) => {
                        return Err(format!(
                            "array element {index} is a nested list; arrays must hold plain values"
                        ))
                    }
                    NodeKind::Mapping(_) => {
                        return Err(format!(
                            "array element {index} is a map; arrays must hold plain values"
                        ))
                    }
                    NodeKind::Alias => return Err(alias_reason()),
                }
            }
            homogeneous_array(values)
        }
        NodeKind::Mapping(_) => Err("a map is not a parameter value".to_owned()),
        NodeKind::Alias => Err(alias_reason()),
    }
}

pub(crate) fn alias_reason() -> String {
    "YAML aliases (*name) are not supported, as in rcl".to_owned()
}

/// Parses the value part of a `-p name:=value` argument as rcl does (as YAML).
pub(crate) fn parse_value_text(text: &str) -> Result<ParamValue, String> {
    let documents = parse_documents(text).map_err(|e| format!("invalid YAML: {}", e.message))?;
    match documents.as_slice() {
        [] => Err("no value (write \"\" for an empty string)".to_owned()),
        [node] => match &node.kind {
            NodeKind::Mapping(_) => Err(
                "a map is not a parameter value (set nested names one by one: -p group.name:=value)"
                    .to_owned(),
            ),
            _ => node_to_value(node),
        },
        _ => Err("several YAML documents in one value".to_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_lines_and_quoting() {
        let docs = parse_documents("a:\n  b: '1'\n  c: 2\n").unwrap();
        let NodeKind::Mapping(top) = &docs[0].kind else {
            panic!("not a map")
        };
        let NodeKind::Mapping(inner) = &top[0].1.kind else {
            panic!("not a map")
        };
        assert_eq!(inner[0].1.line, 2);
        assert_eq!(
            node_to_value(&inner[0].1),
            Ok(ParamValue::String("1".into()))
        );
        assert_eq!(node_to_value(&inner[1].1), Ok(ParamValue::Integer(2)));
    }

    #[test]
    fn syntax_errors_carry_a_line() {
        let err = parse_documents("a: 1\nb: [1, 2\n").unwrap_err();
        assert!(err.line >= 2, "{err:?}");
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let text = "[".repeat(10_000);
        assert!(parse_documents(&text).is_err());
    }

    #[test]
    fn value_text() {
        assert_eq!(parse_value_text("102"), Ok(ParamValue::Integer(102)));
        assert_eq!(parse_value_text("102.0"), Ok(ParamValue::Double(102.0)));
        assert_eq!(
            parse_value_text("[a, b]"),
            Ok(ParamValue::StringArray(vec!["a".into(), "b".into()]))
        );
        assert_eq!(
            parse_value_text("'true'"),
            Ok(ParamValue::String("true".into()))
        );
        assert!(parse_value_text("").is_err());
        assert!(parse_value_text("{a: 1}").unwrap_err().contains("map"));
        assert!(parse_value_text("[[1]]").unwrap_err().contains("nested"));
    }
}
