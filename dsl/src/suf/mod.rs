//! `brace suf`: an independent check of a robust block's robust counterpart (in progress).

pub mod conic;
pub mod directions;
