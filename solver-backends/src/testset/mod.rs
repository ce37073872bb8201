//! Classic NLPs with known optima: the conformance suite every backend must pass.
