//! The iteration table on stderr, in Ipopt's layout.

use super::algorithm::RowKind;
use crate::solution::IterationInfo;

pub const HEADER: &str =
    "iter    objective    inf_pr   inf_du lg(mu)  ||d||  lg(rg) alpha_du alpha_pr  ls";

/// `v` in C's `%.{digits}e` style (two-digit exponent), right-aligned in `width`.
fn sci(v: f64, digits: usize, width: usize) -> String {
    let text = if v.is_finite() {
        let s = format!("{v:.digits$e}");
        match s.split_once('e') {
            Some((mantissa, exp)) => {
                let e: i32 = exp.parse().unwrap_or(0);
                format!("{mantissa}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
            }
            None => s,
        }
    } else {
        format!("{v}")
    };
    format!("{text:>width$}")
}

/// One row; a restoration-phase row is marked with `r` after the iteration number, and
/// `kind`'s letter follows alpha_pr ([`RowKind::letter`]).
pub(super) fn row(info: &IterationInfo, kind: RowKind) -> String {
    let rg = if info.regularization > 0.0 {
        format!("{:5.1}", info.regularization.log10())
    } else {
        "    -".to_string()
    };
    format!(
        "{:4}{} {} {} {} {:5.1} {} {} {} {}{} {:2}",
        info.iteration,
        if kind == RowKind::Restoration {
            'r'
        } else {
            ' '
        },
        sci(info.objective, 7, 14),
        sci(info.inf_pr, 2, 8),
        sci(info.inf_du, 2, 8),
        if info.mu > 0.0 {
            info.mu.log10()
        } else {
            f64::NEG_INFINITY
        },
        sci(info.step_norm, 2, 8),
        rg,
        sci(info.alpha_dual, 2, 8),
        sci(info.alpha_primal, 2, 8),
        kind.letter(),
        info.line_search_trials
    )
}
