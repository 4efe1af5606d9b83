//! Parsing: `.bg` text to a syntax tree with spans.
