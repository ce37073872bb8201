//! Did-you-mean: the names closest to a misspelt one, by edit distance.

/// At most this many guesses in one message.
const FEW: usize = 3;

/// The candidates likely meant by `name`, closest first (ties alphabetically), at most
/// `max`: within one edit per three characters, case ignored (so `L` finds `l`), and
/// at most one edit further than the best.
pub fn closest_few<'c>(
    name: &str,
    candidates: impl IntoIterator<Item = &'c str>,
    max: usize,
) -> Vec<&'c str> {
    let limit = name.chars().count() / 3;
    let lower = name.to_lowercase();
    let mut scored: Vec<(usize, &str)> = candidates
        .into_iter()
        .filter(|c| *c != name)
        .map(|c| (edit_distance(&lower, &c.to_lowercase()), c))
        .filter(|(d, _)| *d <= limit)
        .collect();
    scored.sort();
    scored.dedup();
    let best = scored.first().map_or(0, |s| s.0);
    scored
        .into_iter()
        .filter(|(d, _)| *d <= best + 1)
        .take(max)
        .map(|(_, c)| c)
        .collect()
}

/// The closest candidate, if one is close enough to be a likely typo.
pub fn closest<'c>(name: &str, candidates: impl IntoIterator<Item = &'c str>) -> Option<&'c str> {
    closest_few(name, candidates, 1).first().copied()
}

/// "did you mean `a`?", "did you mean `a` or `b`?", ... for the closest few.
pub fn did_you_mean<'c>(
    name: &str,
    candidates: impl IntoIterator<Item = &'c str>,
) -> Option<String> {
    let few = closest_few(name, candidates, FEW);
    let quoted: Vec<String> = few.iter().map(|c| format!("`{c}`")).collect();
    match quoted.as_slice() {
        [] => None,
        [one] => Some(format!("did you mean {one}?")),
        [init @ .., last] => Some(format!("did you mean {} or {last}?", init.join(", "))),
    }
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for j in 0..b.len() {
            let cur = row[j + 1];
            row[j + 1] = if ca == b[j] {
                prev
            } else {
                1 + prev.min(row[j]).min(row[j + 1])
            };
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typos_find_their_names_and_far_names_find_none() {
        assert_eq!(closest("sped", ["speed", "push"]), Some("speed"));
        assert_eq!(closest("L", ["l", "m_cart"]), Some("l"));
        assert_eq!(closest("xx", ["x"]), None);
        assert_eq!(closest("tolerance", ["tol", "max_iter"]), None);
    }

    #[test]
    fn the_few_are_the_closest_within_one_edit_of_the_best() {
        let names = ["mu_init", "mu_min", "mu_strategy", "tau_min"];
        assert_eq!(closest_few("mu_int", names, 3), ["mu_init", "mu_min"]);
        let help = did_you_mean("max_iters", ["max_iter", "acceptable_iter", "max_soc"]);
        assert_eq!(help.as_deref(), Some("did you mean `max_iter`?"));
        let help = did_you_mean("rot_a", ["root", "rot_z", "rot_y", "rot_x", "skew"]);
        assert_eq!(
            help.as_deref(),
            Some("did you mean `rot_x`, `rot_y` or `rot_z`?")
        );
    }
}
