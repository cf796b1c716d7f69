//! Point labels: read from `POINT:LABELS`, `LABELS2`..., made unique as
//! marker names.

use super::{Group, Parameter};

/// Labels from `POINT:LABELS`, `LABELS2`, ...; padded with empty strings to `n`.
/// One pass over the group (a map by name), not one scan per `LABELSk`.
pub(super) fn point_labels(groups: &[Group], n: usize) -> Vec<String> {
    let mut labels = Vec::with_capacity(n.min(1 << 16));
    if let Some(g) = groups.iter().find(|g| g.name.eq_ignore_ascii_case("POINT")) {
        let by_name: std::collections::HashMap<std::borrow::Cow<'_, str>, &Parameter> = g
            .parameters
            .iter()
            .rev() // the first of duplicated names wins, as `Group::parameter` finds it
            .map(|p| {
                let key = if p.name.bytes().any(|c| c.is_ascii_lowercase()) {
                    std::borrow::Cow::Owned(p.name.to_ascii_uppercase())
                } else {
                    std::borrow::Cow::Borrowed(p.name.as_str())
                };
                (key, p)
            })
            .collect();
        let mut k = 1;
        while labels.len() < n {
            let name = if k == 1 {
                "LABELS".to_string()
            } else {
                format!("LABELS{k}")
            };
            let Some(p) = by_name.get(name.as_str()) else {
                break;
            };
            for s in p.as_strings() {
                if labels.len() < n {
                    labels.push(s);
                }
            }
            k += 1;
        }
    }
    // `n` is bounded by the data section here, so this cannot be huge.
    labels.resize(n, String::new());
    labels
}

/// Marker names from point labels: an empty label becomes `point<k>`, a
/// repeated one gets the first free `_2`, `_3`... suffix.
pub(super) fn unique_names(labels: &[String]) -> Vec<String> {
    use std::collections::{HashMap, HashSet};
    // The first occurrence of a name keeps it; a repeat gets the first free
    // `_2`, `_3`... suffix. Each base's suffix counter only moves forward, so
    // renaming n copies of one label is O(n), not O(n^2); one allocation per
    // name that keeps its label.
    let bases: Vec<std::borrow::Cow<'_, str>> = labels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if l.is_empty() {
                std::borrow::Cow::Owned(format!("point{}", i + 1))
            } else {
                std::borrow::Cow::Borrowed(l.as_str())
            }
        })
        .collect();
    let taken: HashSet<&str> = bases.iter().map(|b| b.as_ref()).collect();
    let mut first_seen: HashSet<&str> = HashSet::with_capacity(bases.len());
    let mut generated: HashSet<String> = HashSet::new();
    let mut next: HashMap<&str, usize> = HashMap::new();
    let mut out = Vec::with_capacity(bases.len());
    for b in &bases {
        let b = b.as_ref();
        if first_seen.insert(b) {
            out.push(b.to_string());
            continue;
        }
        let k = next.entry(b).or_insert(2);
        let name = loop {
            let candidate = format!("{b}_{k}");
            *k += 1;
            if !taken.contains(candidate.as_str()) && !generated.contains(&candidate) {
                break candidate;
            }
        };
        generated.insert(name.clone());
        out.push(name);
    }
    out
}
