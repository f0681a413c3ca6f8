//! What tools read of a generated type besides its wire form: a JSON view of a value
//! (`draco log dump`), seeded samples (the codec's cross-tests against lcm-gen) and a table
//! entry per type (name, fingerprint, encoder and decoder by name).

use crate::codec::{DecodeError, Message};

/// A JSON view of a value: members by LCM name, arrays as lists, floats exactly (shortest
/// round-trip form; `float` printed as the double it widens to). Non-finite floats become
/// `null`.
pub trait JsonValue {
    fn write_json(&self, out: &mut String);
}

macro_rules! json_int {
    ($($t:ty),*) => {$(
        impl JsonValue for $t {
            fn write_json(&self, out: &mut String) {
                use std::fmt::Write;
                let _ = write!(out, "{}", self);
            }
        }
    )*};
}
json_int!(i8, i16, i32, i64, u8);

impl JsonValue for f64 {
    fn write_json(&self, out: &mut String) {
        use std::fmt::Write;
        if self.is_finite() {
            let _ = write!(out, "{self:?}");
        } else {
            out.push_str("null");
        }
    }
}

impl JsonValue for f32 {
    fn write_json(&self, out: &mut String) {
        (*self as f64).write_json(out)
    }
}

impl JsonValue for bool {
    fn write_json(&self, out: &mut String) {
        out.push_str(if *self { "true" } else { "false" });
    }
}

impl JsonValue for String {
    fn write_json(&self, out: &mut String) {
        use std::fmt::Write;
        out.push('"');
        for c in self.chars() {
            match c {
                '"' => out.push_str("\\\""),
                '\\' => out.push_str("\\\\"),
                c if (c as u32) < 0x20 => {
                    let _ = write!(out, "\\u{:04x}", c as u32);
                }
                c => out.push(c),
            }
        }
        out.push('"');
    }
}

fn write_list<'a, T: JsonValue + 'a>(items: impl Iterator<Item = &'a T>, out: &mut String) {
    out.push('[');
    for (i, x) in items.enumerate() {
        if i > 0 {
            out.push(',');
        }
        x.write_json(out);
    }
    out.push(']');
}

impl<T: JsonValue, const N: usize> JsonValue for [T; N] {
    fn write_json(&self, out: &mut String) {
        write_list(self.iter(), out)
    }
}

impl<T: JsonValue> JsonValue for Vec<T> {
    fn write_json(&self, out: &mut String) {
        write_list(self.iter(), out)
    }
}

/// Deterministic pseudo-random generator (SplitMix64, Steele et al. 2014) for samples.
#[derive(Clone, Debug)]
pub struct SampleRng {
    state: u64,
    depth: u32,
}

impl SampleRng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        SampleRng {
            state: seed,
            depth: 0,
        }
    }

    /// Sample a nested struct; below depth 3 variable arrays are empty, so recursive types
    /// stay finite.
    pub fn nested<T: Introspect>(&mut self) -> T {
        self.depth += 1;
        let v = T::sample(self);
        self.depth -= 1;
        v
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        z ^ (z >> 31)
    }

    /// A small array length, 0..=3.
    pub fn small_len(&mut self) -> u8 {
        if self.depth >= 3 {
            return 0;
        }
        (self.next_u64() % 4) as u8
    }

    /// A finite double: mostly moderate values, sometimes raw bit patterns.
    pub fn finite_f64(&mut self) -> f64 {
        loop {
            let bits = self.next_u64();
            let v = match bits % 4 {
                0 => f64::from_bits(self.next_u64()),
                1 => (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64,
                _ => ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e3,
            };
            if v.is_finite() {
                return v;
            }
        }
    }
}

/// Deterministic random instances, for cross-language and robustness tests.
pub trait Introspect: Sized {
    fn sample(rng: &mut SampleRng) -> Self;
}

macro_rules! sample_int {
    ($($t:ty),*) => {$(
        impl Introspect for $t {
            fn sample(rng: &mut SampleRng) -> Self { rng.next_u64() as $t }
        }
    )*};
}
sample_int!(i8, i16, i32, i64, u8);

impl Introspect for f64 {
    fn sample(rng: &mut SampleRng) -> Self {
        rng.finite_f64()
    }
}

impl Introspect for f32 {
    fn sample(rng: &mut SampleRng) -> Self {
        loop {
            let v = rng.finite_f64() as f32;
            if v.is_finite() {
                return v;
            }
        }
    }
}

impl Introspect for bool {
    fn sample(rng: &mut SampleRng) -> Self {
        rng.next_u64() & 1 == 1
    }
}

impl Introspect for String {
    fn sample(rng: &mut SampleRng) -> Self {
        const ALPHABET: &[char] = &[
            'a', 'Z', '0', ' ', '_', 'é', 'λ', '→', '😀', '"', '\\', '\n',
        ];
        let n = (rng.next_u64() % 9) as usize;
        (0..n)
            .map(|_| ALPHABET[(rng.next_u64() % ALPHABET.len() as u64) as usize])
            .collect()
    }
}

/// Run-time description of a generated type, for tools that go by name or fingerprint.
#[derive(Clone, Copy)]
pub struct TypeInfo {
    /// `package.name`.
    pub name: &'static str,
    /// Wire fingerprint.
    pub fingerprint: u64,
    /// Decode a whole message to its JSON view.
    pub decode_json: fn(&[u8]) -> Result<String, DecodeError>,
    /// Encode the sample of a seed (see [`Introspect`]).
    pub sample_bytes: fn(u64) -> Vec<u8>,
    /// JSON view of the sample of a seed.
    pub sample_json: fn(u64) -> String,
}

impl TypeInfo {
    /// The descriptor of `T`.
    pub const fn of<T: Message + Introspect + JsonValue>() -> TypeInfo {
        TypeInfo {
            name: T::TYPE_NAME,
            fingerprint: T::FINGERPRINT,
            decode_json: |b| {
                let v = T::decode(b)?;
                let mut s = String::new();
                v.write_json(&mut s);
                Ok(s)
            },
            sample_bytes: |seed| {
                let v = T::sample(&mut SampleRng::new(seed));
                v.encode().expect("samples are consistent")
            },
            sample_json: |seed| {
                let mut s = String::new();
                T::sample(&mut SampleRng::new(seed)).write_json(&mut s);
                s
            },
        }
    }
}
