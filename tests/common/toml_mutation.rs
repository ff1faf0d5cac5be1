//! Mutations of a parsed TOML file for the property tests over input files (issue 8): set a
//! value, drop a key, add an unknown key. Shared by tests/closure_fuzz.rs and
//! tests/dem_case_fuzz.rs, each with its own strategy of replacement values.

use proptest::prelude::*;

#[derive(Clone, Debug)]
pub enum Mutation {
    /// Set the leaf with this index (modulo the count) to a value.
    Set(usize, toml::Value),
    /// Drop the leaf with this index.
    Drop(usize),
    /// Add an unknown key to the table with this index.
    Unknown(usize),
}

/// Mostly value changes, with `value` giving the replacements.
pub fn mutation(value: impl Strategy<Value = toml::Value>) -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), value).prop_map(|(i, v)| Mutation::Set(i, v)),
        1 => any::<usize>().prop_map(Mutation::Drop),
        1 => any::<usize>().prop_map(Mutation::Unknown),
    ]
}

/// Dotted paths of every value (leaves) and every table (the root included), in a fixed order.
fn paths(
    t: &toml::Table,
    prefix: &[String],
    leaves: &mut Vec<Vec<String>>,
    tables: &mut Vec<Vec<String>>,
) {
    tables.push(prefix.to_vec());
    for (k, v) in t {
        let mut p = prefix.to_vec();
        p.push(k.clone());
        match v {
            toml::Value::Table(inner) => paths(inner, &p, leaves, tables),
            _ => leaves.push(p),
        }
    }
}

fn table_at<'a>(t: &'a mut toml::Table, path: &[String]) -> &'a mut toml::Table {
    path.iter().fold(t, |t, k| {
        t.get_mut(k).and_then(|v| v.as_table_mut()).unwrap()
    })
}

/// Apply `m` to `t` (a file with at least one leaf).
pub fn apply(t: &mut toml::Table, m: &Mutation) {
    let (mut leaves, mut tables) = (vec![], vec![]);
    paths(t, &[], &mut leaves, &mut tables);
    let leaf = |i: usize| {
        let (key, parent) = leaves[i % leaves.len()].split_last().unwrap();
        (parent.to_vec(), key.clone())
    };
    match m {
        Mutation::Set(i, v) => {
            let (parent, key) = leaf(*i);
            table_at(t, &parent).insert(key, v.clone());
        }
        Mutation::Drop(i) => {
            let (parent, key) = leaf(*i);
            table_at(t, &parent).remove(&key);
        }
        Mutation::Unknown(i) => {
            let p = &tables[i % tables.len()];
            table_at(t, p).insert("fuzz_unknown_key".into(), toml::Value::Float(1.0));
        }
    }
}
