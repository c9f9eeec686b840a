//! Hostile payloads made from valid ones, for the property tests of the codec and the fuzz tests
//! of the services (feature `fuzz`; always compiled in this crate's own tests).
//!
//! Three families, as proptest strategies:
//! - [`bytes`]: byte-level damage to any encoding (bit flips, truncation, splices of another
//!   message's bytes, inserted garbage, huge protobuf length prefixes, deep protobuf nesting,
//!   repetition, which in protobuf concatenates repeated fields);
//! - [`json`]: token-level damage to proto3 JSON text (non-finite and out-of-range numbers,
//!   dropped or duplicated array elements, i.e. wrong lengths, hostile strings, enum names as
//!   numbers and numbers as strings, flipped booleans, deep nesting);
//! - [`hostile`]: a valid message with such JSON damage, decoded back into the message type, so
//!   it can be sent as well-formed protobuf that carries NaN, infinities or wrong lengths.
//!
//! Positions are [`Pos`]itions, scaled to the payload at hand, so one strategy serves seeds of
//! any size and shrinking (towards the start) keeps cases readable.

use crate::codec::{self, Format};
use proptest::prelude::*;

/// A position as a fraction of whatever length it is applied to: `Pos(0)` is the first,
/// `Pos(usize::MAX)` the last element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pos(pub usize);

impl Pos {
    /// The index this position names in a collection of `len` elements (0 when empty).
    pub fn index(self, len: usize) -> usize {
        ((len as u128 * self.0 as u128) >> usize::BITS) as usize
    }
}

fn pos() -> impl Strategy<Value = Pos> {
    any::<usize>().prop_map(Pos)
}

/// One byte-level change.
#[derive(Debug, Clone)]
pub enum ByteEdit {
    /// XORs the byte at the position with a non-zero mask.
    Flip(Pos, u8),
    /// Keeps only the first bytes (proportion given by the index).
    Truncate(Pos),
    /// Replaces a range with a range of another seed.
    Splice {
        at: Pos,
        len: Pos,
        donor: Pos,
        from: Pos,
    },
    /// Inserts bytes.
    Insert(Pos, Vec<u8>),
    /// Inserts a length-delimited field whose length prefix claims far more than there is.
    HugeLength { at: Pos, field: u8, length: u64 },
    /// Wraps the payload in `depth` levels of length-delimited field 3 (nested messages).
    Nest(u16),
    /// The payload `n` times in a row.
    Repeat(u8),
}

impl ByteEdit {
    fn apply(&self, bytes: &mut Vec<u8>, donors: &[Vec<u8>]) {
        match self {
            ByteEdit::Flip(at, mask) => {
                if !bytes.is_empty() {
                    let i = at.index(bytes.len());
                    bytes[i] ^= (*mask).max(1);
                }
            }
            ByteEdit::Truncate(at) => bytes.truncate(at.index(bytes.len() + 1)),
            ByteEdit::Splice {
                at,
                len,
                donor,
                from,
            } => {
                let donor = &donors[donor.index(donors.len())];
                let start = at.index(bytes.len() + 1);
                let end = (start + len.index(bytes.len() - start + 1)).min(bytes.len());
                let from = from.index(donor.len() + 1);
                let take = len.index(donor.len() - from + 1);
                bytes.splice(start..end, donor[from..from + take].iter().copied());
            }
            ByteEdit::Insert(at, extra) => {
                let i = at.index(bytes.len() + 1);
                bytes.splice(i..i, extra.iter().copied());
            }
            ByteEdit::HugeLength { at, field, length } => {
                let i = at.index(bytes.len() + 1);
                let mut prefix = vec![(field.max(&1) << 3) | 2];
                varint(*length, &mut prefix);
                bytes.splice(i..i, prefix);
            }
            ByteEdit::Nest(depth) => {
                for _ in 0..*depth {
                    let mut outer = vec![(3 << 3) | 2];
                    varint(bytes.len() as u64, &mut outer);
                    outer.append(bytes);
                    *bytes = outer;
                }
            }
            ByteEdit::Repeat(n) => {
                let one = bytes.clone();
                for _ in 1..(*n).max(1) {
                    bytes.extend_from_slice(&one);
                }
            }
        }
    }
}

fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    let huge = prop_oneof![
        Just(u32::MAX as u64),
        Just(u64::MAX),
        Just(1u64 << 40),
        1000u64..100_000
    ];
    prop_oneof![
        4 => (pos(), any::<u8>()).prop_map(|(i, m)| ByteEdit::Flip(i, m)),
        2 => pos().prop_map(ByteEdit::Truncate),
        2 => (pos(), pos(), pos(), pos()).prop_map(
            |(at, len, donor, from)| ByteEdit::Splice { at, len, donor, from }
        ),
        1 => (pos(), proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(i, b)| ByteEdit::Insert(i, b)),
        1 => (pos(), 1u8..21, huge)
            .prop_map(|(at, field, length)| ByteEdit::HugeLength { at, field, length }),
        1 => prop_oneof![1u16..8, 90u16..130, Just(2000u16)].prop_map(ByteEdit::Nest),
        1 => (2u8..16).prop_map(ByteEdit::Repeat),
    ]
}

/// A seed (one of `seeds`, also the splice donors) with one to four byte-level edits.
pub fn bytes(seeds: Vec<Vec<u8>>) -> impl Strategy<Value = Vec<u8>> {
    assert!(!seeds.is_empty(), "mutations need at least one seed");
    (pos(), proptest::collection::vec(byte_edit(), 1..5)).prop_map(move |(seed, edits)| {
        let mut b = seeds[seed.index(seeds.len())].clone();
        for e in &edits {
            e.apply(&mut b, &seeds);
        }
        b
    })
}

/// Number literals that do not belong in a finite double, a uint32 or a uint64.
const HOSTILE_NUMBERS: &[&str] = &[
    "\"NaN\"",
    "\"Infinity\"",
    "\"-Infinity\"",
    "NaN",
    "1e999",
    "-1e999",
    "1.7976931348623157e308",
    "-0",
    "4294967296",
    "-1",
    "18446744073709551616",
    "123456789012345678901234567890",
    "0.5",
    "\"12\"",
    "\"abc\"",
    "null",
    "true",
    "{}",
    "[]",
];

/// Strings that are not identifiers, enum names or anything sensible.
const HOSTILE_STRINGS: &[&str] = &[
    "\"\"",
    "\"a/b\"",
    "\"**\"",
    "\"$*\"",
    "\"nope\"",
    "\"MOVEMENT_KIND_NOPE\"",
    "\"1\"",
    "\"2\"",
    "\"99\"",
    "1",
    "2",
    "99",
    "-5",
    "\"\\u0000\"",
    "\"\u{1F916}\"",
    "null",
    "[]",
];

/// One token-level change of JSON text.
#[derive(Debug, Clone)]
pub enum JsonEdit {
    /// Replaces a number with one of [`HOSTILE_NUMBERS`].
    Number(Pos, Pos),
    /// Removes a number from its array (a wrong length).
    DropNumber(Pos),
    /// Repeats a number in its array (a wrong length).
    DupNumber(Pos, u8),
    /// Replaces a string value (not a key) with one of [`HOSTILE_STRINGS`].
    String(Pos, Pos),
    /// Replaces a string value with `n` repetitions of a character.
    LongString(Pos, u32),
    /// Turns a boolean into its opposite.
    Bool(Pos),
    /// Wraps a number in `depth` arrays.
    Nest(Pos, u16),
}

/// Where the tokens of JSON text are.
#[derive(Default)]
struct Tokens {
    numbers: Vec<(usize, usize)>,
    /// String values (keys left out), with quotes.
    strings: Vec<(usize, usize)>,
    bools: Vec<(usize, usize)>,
}

fn tokens(text: &str) -> Tokens {
    let b = text.as_bytes();
    let mut t = Tokens::default();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'"' => {
                let start = i;
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                i = (i + 1).min(b.len());
                let mut j = i;
                while j < b.len() && b[j].is_ascii_whitespace() {
                    j += 1;
                }
                if b.get(j) != Some(&b':') {
                    t.strings.push((start, i));
                }
            }
            b'-' | b'0'..=b'9' => {
                let start = i;
                while i < b.len() && matches!(b[i], b'-' | b'+' | b'.' | b'e' | b'E' | b'0'..=b'9')
                {
                    i += 1;
                }
                t.numbers.push((start, i));
            }
            b't' if text[i..].starts_with("true") => {
                t.bools.push((i, i + 4));
                i += 4;
            }
            b'f' if text[i..].starts_with("false") => {
                t.bools.push((i, i + 5));
                i += 5;
            }
            _ => i += 1,
        }
    }
    t
}

impl JsonEdit {
    fn apply(&self, text: &mut String) {
        let t = tokens(text);
        let pick = |v: &[(usize, usize)], i: &Pos| (!v.is_empty()).then(|| v[i.index(v.len())]);
        let (range, with) = match self {
            JsonEdit::Number(at, what) => match pick(&t.numbers, at) {
                Some(r) => (
                    r,
                    HOSTILE_NUMBERS[what.index(HOSTILE_NUMBERS.len())].to_string(),
                ),
                None => return,
            },
            JsonEdit::DropNumber(at) => match pick(&t.numbers, at) {
                Some((s, e)) => {
                    // Take a neighbouring comma with it, so the text stays JSON.
                    let rest = text[e..].trim_start();
                    if rest.starts_with(',') {
                        let comma = e + text[e..].find(',').unwrap_or(0);
                        ((s, comma + 1), String::new())
                    } else {
                        let before = text[..s].trim_end();
                        if before.ends_with(',') {
                            ((before.len() - 1, e), String::new())
                        } else {
                            ((s, e), String::new())
                        }
                    }
                }
                None => return,
            },
            JsonEdit::DupNumber(at, n) => match pick(&t.numbers, at) {
                Some((s, e)) => {
                    let literal = &text[s..e];
                    let copies = vec![literal; usize::from(*n).max(1) + 1].join(",");
                    ((s, e), copies)
                }
                None => return,
            },
            JsonEdit::String(at, what) => match pick(&t.strings, at) {
                Some(r) => (
                    r,
                    HOSTILE_STRINGS[what.index(HOSTILE_STRINGS.len())].to_string(),
                ),
                None => return,
            },
            JsonEdit::LongString(at, n) => match pick(&t.strings, at) {
                Some(r) => (r, format!("\"{}\"", "x".repeat(*n as usize))),
                None => return,
            },
            JsonEdit::Bool(at) => match pick(&t.bools, at) {
                Some((s, e)) => {
                    let flipped = if &text[s..e] == "true" {
                        "false"
                    } else {
                        "true"
                    };
                    ((s, e), flipped.to_string())
                }
                None => return,
            },
            JsonEdit::Nest(at, depth) => match pick(&t.numbers, at) {
                Some((s, e)) => {
                    let d = usize::from(*depth);
                    (
                        (s, e),
                        format!("{}{}{}", "[".repeat(d), &text[s..e], "]".repeat(d)),
                    )
                }
                None => return,
            },
        };
        text.replace_range(range.0..range.1, &with);
    }
}

fn json_edit() -> impl Strategy<Value = JsonEdit> {
    prop_oneof![
        4 => (pos(), pos()).prop_map(|(a, w)| JsonEdit::Number(a, w)),
        2 => pos().prop_map(JsonEdit::DropNumber),
        2 => (pos(), 1u8..4).prop_map(|(a, n)| JsonEdit::DupNumber(a, n)),
        3 => (pos(), pos()).prop_map(|(a, w)| JsonEdit::String(a, w)),
        1 => (pos(), prop_oneof![129u32..200, Just(70_000u32)])
            .prop_map(|(a, n)| JsonEdit::LongString(a, n)),
        1 => pos().prop_map(JsonEdit::Bool),
        1 => (pos(), prop_oneof![1u16..4, Just(127u16), Just(1000u16)])
            .prop_map(|(a, d)| JsonEdit::Nest(a, d)),
    ]
}

/// The JSON text of a seed with one to four token-level edits.
pub fn json(seeds: Vec<String>) -> impl Strategy<Value = Vec<u8>> {
    assert!(!seeds.is_empty(), "mutations need at least one seed");
    (pos(), proptest::collection::vec(json_edit(), 1..5)).prop_map(move |(seed, edits)| {
        let mut text = seeds[seed.index(seeds.len())].clone();
        for e in &edits {
            e.apply(&mut text);
        }
        text.into_bytes()
    })
}

/// Messages of type `M` that decode fine but hold hostile values: the JSON edits of [`json`]
/// applied to a seed's proto3 JSON and decoded back (edits that make the text undecodable fall
/// back to the seed with one non-finite number).
pub fn hostile<M>(seeds: Vec<M>) -> impl Strategy<Value = M>
where
    M: prost::Message
        + serde::Serialize
        + serde::de::DeserializeOwned
        + Default
        + Clone
        + std::fmt::Debug
        + 'static,
{
    let texts: Vec<String> = seeds
        .iter()
        .map(|m| String::from_utf8(codec::encode(Format::Json, m)).unwrap_or_default())
        .collect();
    (pos(), proptest::collection::vec(json_edit(), 1..4), pos()).prop_map(
        move |(seed, edits, fallback)| {
            let mut text = texts[seed.index(texts.len())].clone();
            for e in &edits {
                e.apply(&mut text);
            }
            codec::decode::<M>(Format::Json, text.as_bytes()).unwrap_or_else(|_| {
                let mut text = texts[seed.index(texts.len())].clone();
                JsonEdit::Number(fallback, Pos(0)).apply(&mut text);
                codec::decode::<M>(Format::Json, text.as_bytes())
                    .unwrap_or_else(|_| seeds[seed.index(seeds.len())].clone())
            })
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_find_values_not_keys() {
        let text = r#"{"task":"reach","query":[0.3,-1e-2],"all":true}"#;
        let t = tokens(text);
        let slice =
            |v: &[(usize, usize)]| -> Vec<&str> { v.iter().map(|&(s, e)| &text[s..e]).collect() };
        assert_eq!(slice(&t.strings), ["\"reach\""]);
        assert_eq!(slice(&t.numbers), ["0.3", "-1e-2"]);
        assert_eq!(slice(&t.bools), ["true"]);
    }

    #[test]
    fn dropping_a_number_keeps_the_text_json() {
        for (at, expected) in [(0, r#"{"q":[2,3]}"#), (usize::MAX, r#"{"q":[1,2]}"#)] {
            let mut text = r#"{"q":[1,2,3]}"#.to_string();
            JsonEdit::DropNumber(Pos(at)).apply(&mut text);
            assert_eq!(text, expected);
        }
    }

    #[test]
    fn huge_length_prefix_is_a_varint_of_the_claimed_length() {
        let mut b = vec![];
        ByteEdit::HugeLength {
            at: Pos(0),
            field: 2,
            length: 300,
        }
        .apply(&mut b, &[vec![0]]);
        assert_eq!(b, [0x12, 0xac, 0x02]);
    }
}
