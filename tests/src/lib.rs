//! End-to-end tests of brace live in `tests/*.rs`; this library only hosts shared helpers.
