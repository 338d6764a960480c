//! "Did you mean" suggestions: the closest candidate name by edit distance, and short listings of
//! names.
//!
//! [`closest`] compares a name with every candidate, which is right for the few names a field or an
//! option takes. A scope can hold any number of names (a generated file of 200,000 constants), so
//! [`Index`] prepares them once: up to [`EXACT_UP_TO`] names it answers exactly as [`closest`]; above,
//! it compares the name only with the candidates an edit is likely to have come from (bounded work per
//! look-up, so a file's cost grows linearly with its unknown names).

/// Hashed by foldhash's fast hasher, as the checker's maps ([`crate::check`]).
type HashMap<K, V> = std::collections::HashMap<K, V, foldhash::fast::RandomState>;

/// The candidate closest to `name`, if it is close enough to be a plausible typo: a case-insensitive
/// Damerau–Levenshtein distance of at most one third of the name's length (at least 1), or, for names
/// of three characters or more, a candidate that starts with the name or that the name starts with.
/// Ties go to the alphabetically first candidate.
pub fn closest<'a, I>(name: &str, candidates: I) -> Option<&'a str>
where
    I: IntoIterator<Item = &'a str>,
{
    let query = Query::new(name);
    let mut best: Option<(usize, &'a str)> = None;
    for c in candidates {
        query.consider(c, &c.to_lowercase(), &mut best);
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

/// Names listed in a help before the rest is only counted.
pub const LISTED: usize = 8;

/// As [`one_of`] for at most [`LISTED`] names; more are cut to the first few and counted:
/// "`a`, `b`, ... `h` and 12 more".
pub fn some_of(choices: &[&str]) -> String {
    if choices.len() <= LISTED {
        return one_of(choices);
    }
    let shown: Vec<String> = choices.iter().take(LISTED).map(|c| format!("`{c}`")).collect();
    format!("{} and {} more", shown.join(", "), choices.len() - LISTED)
}

/// Up to this many candidates, [`Index::closest`] compares the name with each one (as [`closest`]).
pub const EXACT_UP_TO: usize = 1000;

/// Above [`EXACT_UP_TO`]: at most this many candidates of the name's first letter and a similar length
/// are compared with it, besides those one edit away and those it is a prefix of or starts with.
const SCAN_LIMIT: usize = 256;

/// Candidate names of one scope, prepared for many look-ups.
#[derive(Debug, Default)]
pub struct Index {
    /// Sorted, without duplicates.
    names: Vec<String>,
    /// For more than [`EXACT_UP_TO`] names.
    large: Option<Large>,
}

/// The look-up tables of a large [`Index`] (indices into `names`).
#[derive(Debug, Default)]
struct Large {
    lower: Vec<String>,
    /// Lower-case name → its indices.
    by_lower: HashMap<String, Vec<u32>>,
    /// (hash of a lower-case name with one character deleted, index), grouped by bucket: the candidates one
    /// edit (deletion, insertion, substitution, adjacent transposition) away from a name share a
    /// variant with it (the symmetric-deletion method).
    deletions: Vec<(u64, u32)>,
    /// `deletions` by the top [`Large::bucket_bits`] bits of the hash: bucket `b` is
    /// `deletions[starts[b]..starts[b + 1]]`, so a look-up reads one bucket (about one entry) instead
    /// of binary-searching millions of entries, a cache miss per step.
    starts: Vec<u32>,
    /// Indices sorted by lower-case name, for the names a query is a prefix of.
    sorted_lower: Vec<u32>,
    /// (first lower-case character, length in characters) → indices in name order.
    by_head: HashMap<(char, usize), Vec<u32>>,
}

impl Index {
    /// Prepares `names` (any order; duplicates are dropped).
    pub fn new(mut names: Vec<String>) -> Index {
        names.sort();
        names.dedup();
        let large = (names.len() > EXACT_UP_TO).then(|| Large::new(&names));
        Index { names, large }
    }

    /// The names, sorted.
    pub fn names(&self) -> Vec<&str> {
        self.names.iter().map(String::as_str).collect()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// As [`closest`] over the names. Exact up to [`EXACT_UP_TO`] names; above, the best among the
    /// names one edit away, the names `name` starts with or is the start of, and up to a few hundred
    /// of the names with its first letter and a length within the distance limit.
    pub fn closest<'s>(&'s self, name: &str) -> Option<&'s str> {
        let Some(large) = &self.large else {
            return closest(name, self.names.iter().map(String::as_str));
        };
        let query = Query::new(name);
        let mut best: Option<(usize, &str)> = None;
        let consider = |i: &u32, best: &mut Option<(usize, &'s str)>| self.consider(large, &query, *i, best);
        // Differing in case only, or by one edit.
        for i in large.by_lower.get(&query.lower).into_iter().flatten() {
            consider(i, &mut best);
        }
        let mut variants: Vec<u64> =
            std::iter::once(hash(&query.lower)).chain(deletions(&query.lower)).collect();
        variants.sort_unstable();
        variants.dedup();
        for h in variants {
            for (_, i) in large.bucket(h).iter().filter(|(k, _)| *k == h) {
                consider(i, &mut best);
            }
        }
        // Every name one edit away is found above: only a name at distance 0 could beat one.
        if best.is_some_and(|(d, _)| d <= 1) {
            return best.map(|(_, c)| c);
        }
        if query.prefixes {
            // Names the query starts with.
            for (end, _) in query.lower.char_indices().skip(1) {
                for i in large.by_lower.get(&query.lower[..end]).into_iter().flatten() {
                    consider(i, &mut best);
                }
            }
            // Names starting with the query, the first few in order.
            let from = large.sorted_lower.partition_point(|i| {
                large.lower.get(*i as usize).is_some_and(|l| l.as_str() < query.lower.as_str())
            });
            for i in large.sorted_lower[from..]
                .iter()
                .take_while(|i| large.lower.get(**i as usize).is_some_and(|l| l.starts_with(&query.lower)))
                .take(SCAN_LIMIT)
            {
                consider(i, &mut best);
            }
        }
        // Further edits: names with the same first letter and a length within the limit (and closer
        // than the best so far: the distance is at least the difference in length), nearest lengths
        // first.
        if let Some(first) = query.lower.chars().next() {
            let len = query.lower.chars().count();
            let mut budget = SCAN_LIMIT;
            let within = best.map_or(query.limit, |(d, _)| d.saturating_sub(1).min(query.limit));
            for delta in 0..=within {
                for l in [len.checked_sub(delta), (delta > 0).then_some(len + delta)].into_iter().flatten() {
                    for i in large.by_head.get(&(first, l)).into_iter().flatten() {
                        if budget == 0 {
                            break;
                        }
                        budget -= 1;
                        consider(i, &mut best);
                    }
                }
            }
        }
        best.map(|(_, c)| c)
    }

    /// `did you mean `x`?` or nothing.
    pub fn did_you_mean(&self, name: &str) -> Option<String> {
        self.closest(name).map(|c| format!("did you mean `{c}`?"))
    }

    /// [`Query::consider`] for name `i`.
    fn consider<'s>(&'s self, large: &Large, query: &Query<'_>, i: u32, best: &mut Option<(usize, &'s str)>) {
        if let (Some(n), Some(l)) = (self.names.get(i as usize), large.lower.get(i as usize)) {
            query.consider(n, l, best);
        }
    }
}

impl Large {
    fn new(names: &[String]) -> Large {
        let lower: Vec<String> = names.iter().map(|n| n.to_lowercase()).collect();
        let mut by_lower: HashMap<String, Vec<u32>> = HashMap::default();
        let mut deletion_keys = Vec::new();
        let mut by_head: HashMap<(char, usize), Vec<u32>> = HashMap::default();
        for (i, l) in lower.iter().enumerate() {
            let i = i as u32;
            by_lower.entry(l.clone()).or_default().push(i);
            deletion_keys.push((hash(l), i));
            deletion_keys.extend(deletions(l).map(|h| (h, i)));
            if let Some(first) = l.chars().next() {
                by_head.entry((first, l.chars().count())).or_default().push(i);
            }
        }
        // Grouped by bucket with a counting sort (stable: within a bucket the entries keep their
        // order, by name, so each hash's entries come in the order a sort by (hash, name) gives).
        let bits = Large::bucket_bits(deletion_keys.len());
        let mut starts = vec![0u32; (1usize << bits) + 1];
        for (h, _) in &deletion_keys {
            if let Some(count) = starts.get_mut(Large::bucket_of(*h, bits) + 1) {
                *count += 1;
            }
        }
        let mut running = 0;
        for start in &mut starts {
            running += *start;
            *start = running;
        }
        let mut next = starts.clone();
        let mut grouped = vec![(0u64, 0u32); deletion_keys.len()];
        for &(h, i) in &deletion_keys {
            if let Some(slot) = next.get_mut(Large::bucket_of(h, bits))
                && let Some(entry) = grouped.get_mut(*slot as usize)
            {
                *entry = (h, i);
                *slot += 1;
            }
        }
        let deletion_keys = grouped;
        let mut sorted_lower: Vec<u32> = (0..lower.len() as u32).collect();
        sorted_lower.sort_by(|a, b| lower[*a as usize].cmp(&lower[*b as usize]).then(a.cmp(b)));
        Large { lower, by_lower, deletions: deletion_keys, starts, sorted_lower, by_head }
    }

    /// Bits of bucket index for `entries` deletion keys: about one entry per bucket (at most 2^24).
    fn bucket_bits(entries: usize) -> u32 {
        entries.max(2).next_power_of_two().trailing_zeros().min(24)
    }

    fn bucket_of(h: u64, bits: u32) -> usize {
        (h >> (64 - bits)) as usize
    }

    /// The entries of `deletions` whose hash falls in `h`'s bucket (grouped by bucket, so a bucket is
    /// one run).
    fn bucket(&self, h: u64) -> &[(u64, u32)] {
        let bits = (self.starts.len() - 1).trailing_zeros();
        let b = Large::bucket_of(h, bits);
        match (self.starts.get(b), self.starts.get(b + 1)) {
            (Some(&from), Some(&to)) => self.deletions.get(from as usize..to as usize).unwrap_or(&[]),
            _ => &[],
        }
    }
}

/// A name being looked up: lower case, its distance limit, whether prefixes count.
struct Query<'n> {
    name: &'n str,
    lower: String,
    limit: usize,
    prefixes: bool,
}

impl<'n> Query<'n> {
    fn new(name: &'n str) -> Query<'n> {
        let lower = name.to_lowercase();
        let limit = (name.chars().count() / 3).max(1);
        let prefixes = lower.len() >= 3;
        Query { name, lower, limit, prefixes }
    }

    /// Takes candidate `c` (lower case `cl`) as `best` when it is close enough and closer, or as close
    /// and alphabetically first.
    fn consider<'c>(&self, c: &'c str, cl: &str, best: &mut Option<(usize, &'c str)>) {
        if c == self.name {
            return;
        }
        let d = strsim::damerau_levenshtein(&self.lower, cl);
        let close =
            d <= self.limit || (self.prefixes && (cl.starts_with(&self.lower) || self.lower.starts_with(cl)));
        if close && best.is_none_or(|(bd, bc)| d < bd || (d == bd && c < bc)) {
            *best = Some((d, c));
        }
    }
}

/// The hash of the text `a` followed by `b`, the same for any split of the same text: 64-bit FNV-1a
/// (Fowler, Noll, Vo), `h ← (h ⊕ byte) · 1099511628211` from `14695981039346656037`, byte by byte, then
/// a final avalanche (the murmur3 finaliser) so that the top bits pick the bucket well. A collision
/// only costs a comparison: candidates are compared by their edit distance, not by hash.
fn hash_parts(a: &str, b: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in a.bytes().chain(b.bytes()) {
        h = (h ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    h ^ (h >> 33)
}

fn hash(s: &str) -> u64 {
    hash_parts(s, "")
}

/// The hashes of `s` with each one of its characters deleted in turn.
fn deletions(s: &str) -> impl Iterator<Item = u64> + '_ {
    s.char_indices().map(move |(i, c)| hash_parts(&s[..i], &s[i + c.len_utf8()..]))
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

    #[test]
    fn long_listings_are_cut_and_counted() {
        let names: Vec<String> = (0..20).map(|i| format!("n{i:02}")).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let listed = some_of(&refs);
        assert!(listed.ends_with("`n07` and 12 more"), "{listed}");
        assert_eq!(some_of(&refs[..3]), one_of(&refs[..3]));
    }

    /// A large index finds what the exact scan finds for typical slips: one edit anywhere (also in
    /// the first letter), a case difference, a prefix, two edits after the first letter.
    #[test]
    fn a_large_index_finds_the_slips_the_exact_scan_finds() {
        let mut names: Vec<String> = (0..5000).map(|i| format!("k{i:06}")).collect();
        names.extend(["tube_entry", "tube_exit", "mouth_x", "wall_height", "Wall_z"].map(String::from));
        let index = Index::new(names.clone());
        assert!(index.large.is_some());
        for query in [
            "k00017",
            "x000017",
            "k0000177",
            "k000071",
            "tube_entr",
            "TUBE_EXIT",
            "mouht_x",
            "wal_hieght",
            "wall_z",
            "tube",
            "zzzzzz",
        ] {
            assert_eq!(index.closest(query), closest(query, names.iter().map(String::as_str)), "{query}");
        }
    }

    #[test]
    fn a_small_index_is_the_exact_scan() {
        let names = vec!["start".to_string(), "strat_b".to_string(), "goal".to_string()];
        let index = Index::new(names.clone());
        for q in ["strat", "gaol", "x", "star"] {
            assert_eq!(index.closest(q), closest(q, names.iter().map(String::as_str)), "{q}");
        }
    }
}
