//! Rendering of errors and warnings with source spans.
