//! "Did you mean": the closest names by edit distance.

/// Levenshtein distance between two strings (by characters).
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

/// The candidates close enough to `name` to be a likely typo, best first (at most 3).
pub fn suggestions<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let limit = (name.chars().count() / 3).max(1);
    let mut scored: Vec<(usize, &str)> = candidates
        .into_iter()
        .filter(|c| *c != name)
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, c)| *d <= limit || c.eq_ignore_ascii_case(name))
        .collect();
    scored.sort();
    scored.dedup();
    scored
        .into_iter()
        .take(3)
        .map(|(_, c)| c.to_string())
        .collect()
}

/// A note "did you mean `a` or `b`?", if there is any candidate.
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
    fn distance() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("m_s", "m_s"), 0);
    }

    #[test]
    fn suggests_close_names() {
        let c = ["spring", "damper", "body"];
        assert_eq!(suggestions("sprign", c), vec!["spring".to_string()]);
        assert!(suggestions("xyz", c).is_empty());
    }
}
