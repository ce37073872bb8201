//! Compiled evaluation: flat instruction tapes over a work array.
