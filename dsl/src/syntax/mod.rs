//! The pest grammar and the AST, in which every node carries its source span.
