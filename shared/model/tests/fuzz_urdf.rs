//! Property-based fuzzing of the URDF loader (issue 17): edits of `launch/aerobot.urdf` (a
//! number replaced by an odd one, a line removed or repeated, a link reference renamed, the
//! text cut, bytes inserted) load into a model or fail with an error naming the file. No
//! panic, no hang; a model that loads gets its `Data` and its terms at the zero
//! configuration without panicking. `PROPTEST_CASES=100000 cargo test -p aerobot-model
//! --release --test fuzz_urdf` runs longer.
#![allow(clippy::unwrap_used)]

mod common;

use std::time::Duration;

use aerobot_model::{ContactModel, Data, LoadOptions, compute_all_terms, model_from_str};
use aerobot_test_support::fuzz::{config, watchdog};
use common::AEROBOT_URDF;
use proptest::prelude::*;

const SOURCE: &str = "fuzz/aerobot.urdf";

/// Byte ranges of the numbers in the URDF's attribute values.
fn numbers() -> &'static [(usize, usize)] {
    static SPANS: std::sync::OnceLock<Vec<(usize, usize)>> = std::sync::OnceLock::new();
    SPANS.get_or_init(|| {
        let b = AEROBOT_URDF.as_bytes();
        let mut spans = Vec::new();
        let mut i = 0;
        while i < b.len() {
            let starts = b[i].is_ascii_digit()
                || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit());
            if starts && i > 0 && matches!(b[i - 1], b'"' | b' ') {
                let s = i;
                i += 1;
                while i < b.len() && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'-')) {
                    i += 1;
                }
                spans.push((s, i));
            } else {
                i += 1;
            }
        }
        spans
    })
}

#[derive(Debug, Clone)]
enum Edit {
    /// Replace the `k`-th number.
    Number(usize, &'static str),
    /// Remove line `k`.
    RemoveLine(usize),
    /// Repeat line `k`.
    RepeatLine(usize),
    /// Rename the `k`-th `link="..."` reference.
    Rename(usize, &'static str),
    /// Cut the text at a byte (on a char boundary).
    Truncate(usize),
    /// Insert text at a byte.
    Insert(usize, String),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let odd = prop::sample::select(vec![
        "nan", "inf", "-inf", "0", "-0", "-1", "1e308", "-1e308", "5e-324", "1e-300", "x", "",
        "1 2", "1e999", "0x10", "+", "1.0.0",
    ]);
    let name = prop::sample::select(vec!["torso", "thigh", "nowhere", "", "shank", "world"]);
    let edit = prop_oneof![
        (any::<usize>(), odd).prop_map(|(k, v)| Edit::Number(k, v)),
        any::<usize>().prop_map(Edit::RemoveLine),
        any::<usize>().prop_map(Edit::RepeatLine),
        (any::<usize>(), name).prop_map(|(k, n)| Edit::Rename(k, n)),
        any::<usize>().prop_map(Edit::Truncate),
        (any::<usize>(), "[<>/=\" a-z0-9]{1,20}").prop_map(|(k, s)| Edit::Insert(k, s)),
    ];
    prop::collection::vec(edit, 1..5)
}

fn floor_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(edits: &[Edit]) -> String {
    // Numbers first (their spans are of the original text), then the other edits.
    let mut text = AEROBOT_URDF.to_string();
    let spans = numbers();
    let mut numbered: Vec<(usize, &str)> = edits
        .iter()
        .filter_map(|e| match e {
            Edit::Number(k, v) => Some((k % spans.len(), *v)),
            _ => None,
        })
        .collect();
    numbered.sort_by_key(|&(k, _)| std::cmp::Reverse(k));
    numbered.dedup_by_key(|(k, _)| *k);
    for (k, v) in numbered {
        let (s, e) = spans[k];
        text.replace_range(s..e, v);
    }
    for e in edits {
        match e {
            Edit::Number(..) => {}
            Edit::RemoveLine(k) | Edit::RepeatLine(k) => {
                let mut lines: Vec<&str> = text.lines().collect();
                if lines.is_empty() {
                    continue;
                }
                let k = k % lines.len();
                if matches!(e, Edit::RemoveLine(_)) {
                    lines.remove(k);
                } else {
                    lines.insert(k, lines[k]);
                }
                text = lines.join("\n");
            }
            Edit::Rename(k, n) => {
                let refs: Vec<usize> = text.match_indices("link=\"").map(|(i, _)| i + 6).collect();
                if refs.is_empty() {
                    continue;
                }
                let s = refs[k % refs.len()];
                let end = s + text[s..].find('"').unwrap_or(0);
                text.replace_range(s..end, n);
            }
            Edit::Truncate(k) => {
                let at = floor_boundary(&text, k % (text.len() + 1));
                text.truncate(at);
            }
            Edit::Insert(k, s) => {
                let at = floor_boundary(&text, k % (text.len() + 1));
                text.insert_str(at, s);
            }
        }
    }
    text
}

fn load_is_total(xml: &str) -> Result<(), TestCaseError> {
    match model_from_str(xml, SOURCE, &LoadOptions::default()) {
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.starts_with(SOURCE), "the error names no file: {msg}");
        }
        Ok(model) => {
            let mut data = Data::new(&model);
            if let Ok(contacts) = ContactModel::aerobot(&model) {
                let q = vec![0.0; model.nq()];
                let v = vec![0.0; model.nv()];
                compute_all_terms(&model, &contacts, &mut data, &q, &v);
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn edited_urdfs_load_or_name_the_file(e in edits()) {
        let _w = watchdog("fuzz_urdf", Duration::from_secs(20));
        load_is_total(&apply(&e))?;
    }

    #[test]
    fn any_text_loads_or_names_the_file(xml in "\\PC{0,200}") {
        let _w = watchdog("fuzz_urdf", Duration::from_secs(20));
        load_is_total(&xml)?;
    }
}

#[test]
fn the_edits_reach_the_numbers() {
    assert!(numbers().len() > 50, "{} numbers", numbers().len());
    let edited = apply(&[Edit::Number(0, "nan")]);
    assert_ne!(edited, AEROBOT_URDF);
}
