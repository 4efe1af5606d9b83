//! "Did you mean": the closest names by edit distance, for every message about an
//! unknown name (the compiler's diagnostics and the simulator's command line alike).
//!
//! One rule: the distance is Levenshtein's over characters, ignoring ASCII case
//! (`Lambda` is a likely typo of `lambda`), and a candidate is close enough when it is
//! at most a third of the typed name's length away (at least 1).

/// Levenshtein distance between two strings (by characters, case-sensitive).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.iter().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The candidates close enough to `name` to be a likely typo, best first (at most 3;
/// ties in alphabetical order).
pub fn suggestions<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Vec<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    let lower = name.to_lowercase();
    let mut scored: Vec<(usize, &str)> = candidates
        .into_iter()
        .filter(|c| *c != name)
        .map(|c| (edit_distance(&lower, &c.to_lowercase()), c))
        .filter(|(d, _)| *d <= limit)
        .collect();
    scored.sort();
    scored.dedup();
    scored.into_iter().take(3).map(|(_, c)| c).collect()
}

/// The closest candidate, if any is close enough (the simulator's messages name one).
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    suggestions(name, candidates).first().copied()
}

/// A note "did you mean `a` or `b`?", if there is any candidate (the compiler's
/// diagnostics list up to three).
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    let s = suggestions(name, candidates);
    match s.len() {
        0 => None,
        1 => Some(format!("did you mean `{}`?", s[0])),
        _ => {
            let quoted: Vec<String> = s.iter().map(|c| format!("`{c}`")).collect();
            Some(format!(
                "did you mean {} or {}?",
                quoted[..quoted.len() - 1].join(", "),
                quoted[quoted.len() - 1]
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_counts_insertions_deletions_substitutions() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("front.k", "front.k"), 0);
        assert_eq!(edit_distance("m_s", "m_L"), 1);
    }

    #[test]
    fn suggests_only_likely_typos() {
        let c = ["spring", "damper", "body"];
        assert_eq!(suggestions("sprign", c), vec!["spring"]);
        assert!(suggestions("xyz", c).is_empty());
        let valid = ["front.k_s", "rear.k_s", "m_L", "lambda"];
        assert_eq!(closest("front.ks", valid), Some("front.k_s"));
        assert_eq!(closest("Lambda", valid), Some("lambda"));
        assert_eq!(closest("zzzzzz", valid), None);
        // The name itself is never suggested.
        assert_eq!(closest("lambda", valid), None);
    }

    #[test]
    fn note_lists_up_to_three_best_first() {
        let c = ["ka", "kb", "kc", "kd", "k"];
        assert_eq!(
            did_you_mean("kx", c).as_deref(),
            Some("did you mean `k`, `ka` or `kb`?")
        );
        assert_eq!(
            did_you_mean("sprign", ["spring"]).as_deref(),
            Some("did you mean `spring`?")
        );
        assert_eq!(did_you_mean("xyz", ["spring"]), None);
    }
}
