//! Property tests of file parsers: bad input must get an error, never a panic.
//!
//! [`check`] runs a parser on [`CASES`] inputs drawn with a fixed seed (the same inputs on every
//! run and machine, nothing persisted between runs) and fails with the smallest input it can
//! find when the parser panics or breaks a property the test states. The inputs are
//! [`text_file`] or [`binary_file`] strategies around a valid file: random bytes, and structured
//! mutations of the valid file (truncations, flipped, inserted and removed bytes, an empty file;
//! numbers replaced by huge, negative, NaN and infinite values and by values of the wrong type;
//! deleted and repeated lines; binary size fields set to 0, `u32::MAX`, `u64::MAX` and the
//! like).
//!
//! ```
//! use fuzz_inputs::{check, text_file};
//! // A toy parser: comma-separated integers.
//! let tally = check("integers", text_file("1,2,3\n"), |bytes| {
//!     let text = std::str::from_utf8(bytes).map_err(|e| e.to_string());
//!     Ok(text.is_ok_and(|t| t.trim().split(',').all(|f| f.parse::<i64>().is_ok())))
//! });
//! assert_eq!(tally.cases(), fuzz_inputs::CASES);
//! ```

use std::fmt::Debug;
use std::sync::atomic::{AtomicU32, Ordering};

/// The property-testing crate the strategies are built on, for tests that combine them.
pub use proptest;
use proptest::prelude::*;
use proptest::sample::{select, Index};
use proptest::test_runner::{Config, RngAlgorithm, RngSeed, TestCaseError, TestError, TestRunner};

/// Inputs tried per parser.
pub const CASES: u32 = 256;

/// The seed of every run's inputs.
pub const SEED: u64 = 16;

/// The runner's settings: [`CASES`] cases, ChaCha seeded with [`SEED`], no failure files.
pub fn config() -> Config {
    Config {
        cases: CASES,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(SEED),
        failure_persistence: None,
        max_shrink_iters: 512,
        ..Config::default()
    }
}

/// What a parser did with the inputs of one [`check`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    /// Inputs the parser accepted.
    pub accepted: u32,
    /// Inputs the parser refused with an error.
    pub refused: u32,
}

impl Tally {
    /// Inputs tried.
    pub fn cases(&self) -> u32 {
        self.accepted + self.refused
    }
}

/// Runs `case` on [`CASES`] inputs of `strategy`. `case` returns `Ok(true)` when the parser
/// accepted the input, `Ok(false)` when it refused it with an error that passed the test's
/// checks, and `Err(why)` when a property failed (an error that does not name the file, a file
/// changed on disk).
///
/// # Panics
/// When `case` panics or returns `Err` for some input: the message names `parser`, the failure
/// and the smallest failing input found.
pub fn check<S>(
    parser: &str,
    strategy: S,
    case: impl Fn(&S::Value) -> Result<bool, String>,
) -> Tally
where
    S: Strategy,
    S::Value: Debug,
{
    let (accepted, refused) = (AtomicU32::new(0), AtomicU32::new(0));
    let mut runner = TestRunner::new(config());
    let result = runner.run(&strategy, |input| {
        match case(&input) {
            Ok(true) => accepted.fetch_add(1, Ordering::Relaxed),
            Ok(false) => refused.fetch_add(1, Ordering::Relaxed),
            Err(why) => return Err(TestCaseError::fail(why)),
        };
        Ok(())
    });
    match result {
        Ok(()) => {}
        Err(TestError::Fail(why, input)) => {
            let mut shown = format!("{input:?}");
            if shown.len() > 2000 {
                let cut = (0..=2000)
                    .rev()
                    .find(|&i| shown.is_char_boundary(i))
                    .unwrap_or(0);
                shown.truncate(cut);
                shown.push_str("...");
            }
            panic!("{parser}: {why}\nsmallest failing input: {shown}");
        }
        Err(TestError::Abort(why)) => panic!("{parser}: aborted: {why}"),
    }
    let tally = Tally {
        accepted: accepted.into_inner(),
        refused: refused.into_inner(),
    };
    eprintln!(
        "{parser}: {} cases ({} accepted, {} refused with an error), no panic",
        tally.cases(),
        tally.accepted,
        tally.refused
    );
    tally
}

/// Numbers a text format may not expect: huge, negative, tiny, non-finite, out of integer range.
pub const ODD_NUMBERS: [&str; 22] = [
    "0",
    "-0",
    "-1",
    "-1e9",
    "1e39",
    "-1e39",
    "1e308",
    "1e400",
    "1e-45",
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    ".inf",
    ".nan",
    "18446744073709551616",
    "9223372036854775807",
    "4294967296",
    "99999999999999999999999999",
    "0x10",
    "1_000",
];

/// Values of the wrong type, and stray syntax.
pub const WRONG_TYPES: [&str; 15] = [
    "\"text\"", "[]", "[1, 2]", "{}", "true", "null", "~", "", "=", ",", "#", "[", "\"", "'", ":",
];

/// Sizes a binary header may not expect.
pub const ODD_SIZES: [u64; 14] = [
    0,
    1,
    2,
    3,
    255,
    65_535,
    1 << 31,
    u32::MAX as u64,
    1 << 32,
    1 << 40,
    1 << 62,
    i64::MAX as u64,
    u64::MAX - 7,
    u64::MAX,
];

/// An integer field of a binary format, for [`binary_file`]'s size mutations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    /// Byte offset in the valid file.
    pub offset: usize,
    /// 4 or 8.
    pub bytes: usize,
    /// Big-endian (PNG) rather than little-endian.
    pub big_endian: bool,
}

#[derive(Clone, Debug)]
enum Mutation {
    Truncate(Index),
    Flip(Index, u8),
    Insert(Index, Vec<u8>),
    Remove(Index, usize),
    Empty,
    Number(Index, &'static str),
    Word(Index, &'static str),
    DeleteLine(Index),
    RepeatLine(Index),
    Size(Index, u64),
    Float(Index, f32),
}

fn byte_mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<Index>().prop_map(Mutation::Truncate),
        (any::<Index>(), 1..=255u8).prop_map(|(i, x)| Mutation::Flip(i, x)),
        (any::<Index>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(i, b)| Mutation::Insert(i, b)),
        (any::<Index>(), 1..64usize).prop_map(|(i, n)| Mutation::Remove(i, n)),
        Just(Mutation::Empty),
    ]
}

fn text_mutation() -> impl Strategy<Value = Mutation> {
    let token = || select([&ODD_NUMBERS[..], &WRONG_TYPES[..]].concat());
    prop_oneof![
        2 => byte_mutation(),
        3 => (any::<Index>(), token()).prop_map(|(i, t)| Mutation::Number(i, t)),
        2 => (any::<Index>(), token()).prop_map(|(i, t)| Mutation::Word(i, t)),
        1 => any::<Index>().prop_map(Mutation::DeleteLine),
        1 => any::<Index>().prop_map(Mutation::RepeatLine),
    ]
}

fn binary_mutation() -> impl Strategy<Value = Mutation> {
    let odd_float = select(vec![
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::MAX,
        -1.0,
        1e-45,
    ]);
    prop_oneof![
        3 => byte_mutation(),
        3 => (any::<Index>(), select(ODD_SIZES.to_vec())).prop_map(|(i, v)| Mutation::Size(i, v)),
        1 => (any::<Index>(), odd_float).prop_map(|(i, v)| Mutation::Float(i, v)),
    ]
}

/// Random printable text (lines of ASCII punctuation, letters and digits).
fn random_text(max_len: usize) -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(
        prop_oneof![
            8 => 0x20u8..0x7f,
            1 => Just(b'\n'),
        ],
        0..max_len,
    )
}

/// One mutation for most inputs (an input that is nearly valid reaches deepest), up to four
/// for the rest.
fn mutation_list<S: Strategy<Value = Mutation>>(
    mutation: fn() -> S,
) -> impl Strategy<Value = Vec<Mutation>> {
    prop_oneof![
        2 => prop::collection::vec(mutation(), 1..=1),
        1 => prop::collection::vec(mutation(), 2..=4),
    ]
}

/// Random bytes, valid text mutated one to four times, or random printable text.
pub fn text_file(valid: &str) -> impl Strategy<Value = Vec<u8>> {
    let valid = valid.as_bytes().to_vec();
    let max = 2 * valid.len() + 64;
    prop_oneof![
        1 => prop::collection::vec(any::<u8>(), 0..max),
        1 => random_text(max),
        6 => mutation_list(text_mutation).prop_map(move |ms| apply_all(&valid, &ms, &[])),
    ]
}

/// Random bytes, or the valid file mutated one to four times (its `fields` set to odd sizes
/// among the mutations).
pub fn binary_file(valid: Vec<u8>, fields: Vec<Field>) -> impl Strategy<Value = Vec<u8>> {
    let max = (2 * valid.len() + 64).min(1 << 16);
    prop_oneof![
        1 => prop::collection::vec(any::<u8>(), 0..max),
        6 => mutation_list(binary_mutation).prop_map(move |ms| apply_all(&valid, &ms, &fields)),
    ]
}

fn apply_all(valid: &[u8], mutations: &[Mutation], fields: &[Field]) -> Vec<u8> {
    let mut bytes = valid.to_vec();
    for m in mutations {
        apply(&mut bytes, m, fields);
    }
    bytes
}

/// A position in `0..=len` (0 for an empty file).
fn at(i: &Index, len: usize) -> usize {
    i.index(len + 1)
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation, fields: &[Field]) {
    let len = bytes.len();
    match m {
        Mutation::Truncate(i) => bytes.truncate(at(i, len)),
        Mutation::Flip(i, x) if len > 0 => bytes[i.index(len)] ^= x,
        Mutation::Flip(..) => {}
        Mutation::Insert(i, b) => {
            let k = at(i, len);
            bytes.splice(k..k, b.iter().copied());
        }
        Mutation::Remove(i, n) => {
            let k = at(i, len);
            bytes.drain(k..(k + n).min(len));
        }
        Mutation::Empty => bytes.clear(),
        Mutation::Number(i, t) => replace_token(bytes, i, t, |b| b.is_ascii_digit()),
        Mutation::Word(i, t) => replace_token(bytes, i, t, |b| b.is_ascii_alphabetic()),
        Mutation::DeleteLine(i) | Mutation::RepeatLine(i) => {
            let lines: Vec<&[u8]> = bytes.split_inclusive(|&b| b == b'\n').collect();
            if lines.is_empty() {
                return;
            }
            let k = i.index(lines.len());
            let mut out = Vec::with_capacity(len * 2);
            for (j, line) in lines.iter().enumerate() {
                let copies = match (j == k, m) {
                    (false, _) => 1,
                    (true, Mutation::DeleteLine(_)) => 0,
                    (true, _) => 2,
                };
                for _ in 0..copies {
                    out.extend_from_slice(line);
                }
            }
            *bytes = out;
        }
        Mutation::Size(i, v) => {
            let Some(f) = (!fields.is_empty()).then(|| fields[i.index(fields.len())]) else {
                return;
            };
            let mut value: Vec<u8> = if f.bytes == 8 {
                v.to_le_bytes().to_vec()
            } else {
                (*v as u32).to_le_bytes().to_vec()
            };
            if f.big_endian {
                value.reverse();
            }
            if f.offset + value.len() <= len {
                bytes[f.offset..f.offset + value.len()].copy_from_slice(&value);
            }
        }
        Mutation::Float(i, v) if len >= 4 => {
            let k = i.index(len / 4) * 4;
            bytes[k..k + 4].copy_from_slice(&v.to_le_bytes());
        }
        Mutation::Float(..) => {}
    }
}

/// Replaces a maximal run of bytes starting where `starts` holds (a number: digits, `.`, `e`,
/// signs; a word: letters, digits, `_`) with `token`; appends `token` where there is none.
fn replace_token(bytes: &mut Vec<u8>, i: &Index, token: &str, starts: impl Fn(u8) -> bool) {
    let inside = |b: u8| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'+' | b'-');
    let mut spans = Vec::new();
    let mut k = 0;
    while k < bytes.len() {
        if starts(bytes[k]) && (k == 0 || !inside(bytes[k - 1])) {
            let s = k;
            while k < bytes.len() && inside(bytes[k]) {
                k += 1;
            }
            spans.push((s, k));
        } else {
            k += 1;
        }
    }
    if spans.is_empty() {
        bytes.extend_from_slice(token.as_bytes());
        return;
    }
    let (s, e) = spans[i.index(spans.len())];
    bytes.splice(s..e, token.bytes());
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::strategy::ValueTree;

    fn draw(strategy: impl Strategy<Value = Vec<u8>>, n: usize) -> Vec<Vec<u8>> {
        let mut runner = TestRunner::new(config());
        (0..n)
            .map(|_| strategy.new_tree(&mut runner).unwrap().current())
            .collect()
    }

    #[test]
    fn the_inputs_are_the_same_on_every_run() {
        let valid = "a = 1\nb = [2.5, 3]\n";
        assert_eq!(draw(text_file(valid), 50), draw(text_file(valid), 50));
    }

    #[test]
    fn text_mutations_reach_odd_numbers_truncations_and_empty_files() {
        let valid = "resolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nimage: map.pgm\n";
        let inputs = draw(text_file(valid), 400);
        let has = |s: &str| {
            inputs
                .iter()
                .any(|b| String::from_utf8_lossy(b).contains(s))
        };
        assert!(has("nan") && has("1e39") && has("\"text\""));
        assert!(inputs.iter().any(|b| b.is_empty()));
        assert!(inputs
            .iter()
            .any(|b| !b.is_empty() && valid.as_bytes().starts_with(b)));
    }

    #[test]
    fn size_mutations_write_the_fields() {
        let valid = vec![0u8; 16];
        let field = Field {
            offset: 4,
            bytes: 4,
            big_endian: true,
        };
        let inputs = draw(binary_file(valid, vec![field]), 400);
        assert!(inputs
            .iter()
            .any(|b| b.len() == 16 && b[4..8] == [0xff; 4] && b[..4] == [0; 4]));
    }

    #[test]
    fn check_counts_every_case() {
        let tally = check("non-empty", text_file("x"), |b| Ok(!b.is_empty()));
        assert_eq!(tally.cases(), CASES);
        assert!(tally.accepted > 0 && tally.refused > 0);
    }
}
