//! "Did you mean" suggestions: the closest candidate name by edit distance.

/// The candidate closest to `name`, if it is close enough to be a plausible typo: a case-insensitive
/// Damerau–Levenshtein distance of at most one third of the name's length (at least 1), or a
/// candidate that starts with the name or contains it.
pub fn closest<'a, I>(name: &str, candidates: I) -> Option<&'a str>
where
    I: IntoIterator<Item = &'a str>,
{
    let lower = name.to_lowercase();
    let limit = (name.chars().count() / 3).max(1);
    let mut best: Option<(usize, &'a str)> = None;
    for c in candidates {
        if c == name {
            continue;
        }
        let cl = c.to_lowercase();
        let d = strsim::damerau_levenshtein(&lower, &cl);
        let close = d <= limit || (lower.len() >= 3 && (cl.starts_with(&lower) || lower.starts_with(&cl)));
        if close && best.is_none_or(|(bd, bc)| d < bd || (d == bd && c < bc)) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// `did you mean `x`?` or nothing.
pub fn did_you_mean<'a, I>(name: &str, candidates: I) -> Option<String>
where
    I: IntoIterator<Item = &'a str>,
{
    closest(name, candidates).map(|c| format!("did you mean `{c}`?"))
}

/// `a`, `b` or `c` (backticked), for listing choices.
pub fn one_of(choices: &[&str]) -> String {
    let quoted: Vec<String> = choices.iter().map(|c| format!("`{c}`")).collect();
    match quoted.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, init)) => format!("{} or {last}", init.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions() {
        let names = ["tube_entry", "tube_exit", "start"];
        assert_eq!(closest("tube_entr", names), Some("tube_entry"));
        assert_eq!(closest("strat", names), Some("start"));
        assert_eq!(closest("banana", names), None);
        assert_eq!(closest("mas", ["mass", "inertia"]), Some("mass"));
        assert_eq!(one_of(&["a", "b", "c"]), "`a`, `b` or `c`");
    }
}
