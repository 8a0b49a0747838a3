//! Sample arrays on the wire: a JSON array of numbers, or the samples' IEEE-754 bytes.
//!
//! Every sample array a rig sends (`samples` channels, the arrays of a `result`) may be either
//!
//! - a JSON array of numbers, `[0.125, -3.5, …]` (the simplest for a lab's driver), or
//! - `{"f64le": "<base64>"}`: the samples as little-endian IEEE-754 doubles, 8 bytes each, in
//!   standard base64 (RFC 4648 §4, with padding). Python: `{"f64le":
//!   base64.b64encode(struct.pack(f"<{len(xs)}d", *xs)).decode()}`.
//!
//! The second form is exact by construction and cheap to read: a 10 s, 5 kHz, two-channel
//! result is ~1.1 MB instead of ~2 MB of decimal text, and is decoded without parsing 100 000
//! decimal numbers (`swinglab bench --only rig` measures both). Decoded values are checked like
//! any others ([`super::protocol::FromRig::check`]): NaN and infinities are refused whichever
//! form carried them.
//!
//! The console reads both forms; it writes its own arrays (a throw's torque profile) as JSON
//! numbers. Which form a writer of [`FromRig`](super::protocol::FromRig) frames uses is chosen
//! per call: [`super::protocol::encode_line`] writes numbers (what recordings and the live view
//! show), [`super::protocol::encode_line_as`] with [`ArrayEncoding::F64le`] writes bytes (what
//! `swinglab rig serve` sends by default).

use base64::Engine;
use base64::engine::general_purpose::STANDARD;
use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::cell::Cell;

/// The key of the byte form.
pub const F64LE_KEY: &str = "f64le";

/// How sample arrays are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ArrayEncoding {
    /// JSON arrays of numbers.
    #[default]
    Json,
    /// `{"f64le": "<base64>"}`.
    F64le,
}

impl ArrayEncoding {
    pub fn name(self) -> &'static str {
        match self {
            ArrayEncoding::Json => "json",
            ArrayEncoding::F64le => F64LE_KEY,
        }
    }
}

impl std::str::FromStr for ArrayEncoding {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "json" => Ok(ArrayEncoding::Json),
            F64LE_KEY => Ok(ArrayEncoding::F64le),
            _ => Err(format!(
                "expected `json` (arrays of numbers) or `f64le` (base64 of little-endian doubles), \
                 found `{s}`"
            )),
        }
    }
}

thread_local! {
    /// The encoding of the serialisation running on this thread (serde's derive cannot pass a
    /// setting down to a field; [`with_encoding`] sets it for one call and restores it).
    static ENCODING: Cell<ArrayEncoding> = const { Cell::new(ArrayEncoding::Json) };
}

/// Run `f` (a serialisation) with sample arrays written as `enc`.
pub fn with_encoding<R>(enc: ArrayEncoding, f: impl FnOnce() -> R) -> R {
    struct Restore(ArrayEncoding);
    impl Drop for Restore {
        fn drop(&mut self) {
            ENCODING.with(|e| e.set(self.0));
        }
    }
    let _restore = Restore(ENCODING.with(|e| e.replace(enc)));
    f()
}

fn current() -> ArrayEncoding {
    ENCODING.with(Cell::get)
}

/// The base64 text of `v`'s little-endian bytes.
pub fn f64le_base64(v: &[f64]) -> String {
    if cfg!(target_endian = "little") {
        STANDARD.encode(bytemuck::cast_slice::<f64, u8>(v))
    } else {
        STANDARD.encode(v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>())
    }
}

/// The samples of a base64 text of little-endian doubles, decoded straight into the samples'
/// memory (no intermediate byte buffer: this is most of the cost of reading a large result).
pub fn from_f64le_base64(text: &str) -> Result<Vec<f64>, String> {
    // at most 3 bytes per 4 characters: room for every sample the text can hold
    let mut v = vec![0.0f64; (text.len() / 4 * 3).div_ceil(8)];
    let bytes = STANDARD
        .decode_slice(text, bytemuck::cast_slice_mut::<f64, u8>(&mut v))
        .map_err(|e| format!("`{F64LE_KEY}`: not standard base64 ({e})"))?;
    if bytes % 8 != 0 {
        return Err(format!(
            "`{F64LE_KEY}`: {bytes} bytes, not a whole number of 8-byte doubles"
        ));
    }
    v.truncate(bytes / 8);
    if cfg!(target_endian = "big") {
        for x in &mut v {
            *x = f64::from_bits(u64::from_le(x.to_bits()));
        }
    }
    Ok(v)
}

struct F64le<'a>(&'a [f64]);

impl Serialize for F64le<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(1))?;
        m.serialize_entry(F64LE_KEY, &f64le_base64(self.0))?;
        m.end()
    }
}

/// `#[serde(with = "arrays")]`: one sample array, written in the current encoding.
pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    match current() {
        ArrayEncoding::Json => v.serialize(s),
        ArrayEncoding::F64le => F64le(v).serialize(s),
    }
}

/// `#[serde(with = "arrays")]`: one sample array, read from either form.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Samples::deserialize(d).map(|s| s.0)
}

/// `#[serde(with = "arrays::channels")]`: a map of named channels, each in either form.
pub mod channels {
    use super::{ArrayEncoding, F64le, Samples, current};
    use serde::ser::SerializeMap;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use std::collections::BTreeMap;

    pub fn serialize<S: Serializer>(
        channels: &BTreeMap<String, Vec<f64>>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        match current() {
            ArrayEncoding::Json => channels.serialize(s),
            ArrayEncoding::F64le => {
                let mut m = s.serialize_map(Some(channels.len()))?;
                for (k, v) in channels {
                    m.serialize_entry(k, &F64le(v))?;
                }
                m.end()
            }
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<BTreeMap<String, Vec<f64>>, D::Error> {
        let m = BTreeMap::<String, Samples>::deserialize(d)?;
        Ok(m.into_iter().map(|(k, v)| (k, v.0)).collect())
    }
}

/// One sample array read from either form.
struct Samples(Vec<f64>);

impl<'de> Deserialize<'de> for Samples {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(SamplesVisitor).map(Samples)
    }
}

struct SamplesVisitor;

impl<'de> Visitor<'de> for SamplesVisitor {
    type Value = Vec<f64>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "an array of numbers or {{\"{F64LE_KEY}\": \"<base64 of little-endian doubles>\"}}"
        )
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<f64>, A::Error> {
        // the size hint comes from the peer: bounded, so a lying hint cannot reserve memory
        let mut v = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 16));
        while let Some(x) = seq.next_element::<f64>()? {
            v.push(x);
        }
        Ok(v)
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Vec<f64>, A::Error> {
        let Some(key) = map.next_key::<String>()? else {
            return Err(de::Error::custom(format_args!(
                "an empty object: expected {{\"{F64LE_KEY}\": \"<base64>\"}}"
            )));
        };
        if key != F64LE_KEY {
            return Err(de::Error::custom(format_args!(
                "unknown array encoding `{}`: expected `{F64LE_KEY}` (base64 of little-endian \
                 doubles)",
                super::protocol::abbreviate(&key, 40)
            )));
        }
        let v = map.next_value_seed(Base64Seed)?;
        if map.next_key::<String>()?.is_some() {
            return Err(de::Error::custom(format_args!(
                "`{F64LE_KEY}` must be the only key of an encoded array"
            )));
        }
        Ok(v)
    }
}

/// The base64 text, decoded where it lies (no copy of the text when it can be borrowed).
struct Base64Seed;

impl<'de> de::DeserializeSeed<'de> for Base64Seed {
    type Value = Vec<f64>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Vec<f64>, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for Base64Seed {
    type Value = Vec<f64>;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a base64 string of little-endian doubles")
    }
    fn visit_str<E: de::Error>(self, s: &str) -> Result<Vec<f64>, E> {
        from_f64le_base64(s).map_err(E::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Holder {
        #[serde(with = "super")]
        x: Vec<f64>,
        #[serde(with = "super::channels")]
        ch: BTreeMap<String, Vec<f64>>,
    }

    fn holder() -> Holder {
        let odd = [0.1, -0.0, 1e-310, f64::MAX, -2.5e-7, 1.0 / 3.0];
        Holder {
            x: odd.to_vec(),
            ch: [("a".to_string(), odd[..2].to_vec()), ("b".into(), vec![])].into(),
        }
    }

    #[test]
    fn both_forms_round_trip_bit_for_bit_and_only_when_asked() {
        let h = holder();
        let json = serde_json::to_string(&h).unwrap();
        assert!(json.starts_with(r#"{"x":[0.1,-0.0,"#), "{json}");
        let bin = with_encoding(ArrayEncoding::F64le, || serde_json::to_string(&h).unwrap());
        assert!(bin.starts_with(r#"{"x":{"f64le":""#), "{bin}");
        // restored after the call
        assert_eq!(serde_json::to_string(&h).unwrap(), json);
        for text in [&json, &bin] {
            let back: Holder = serde_json::from_str(text).unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&back.x), bits(&h.x));
            assert_eq!(back, h);
            // through a parsed Value too (the decoder's any-key-order path)
            let v: serde_json::Value = serde_json::from_str(text).unwrap();
            assert_eq!(serde_json::from_value::<Holder>(v).unwrap(), h);
        }
    }

    #[test]
    fn the_byte_form_is_what_python_writes() {
        // python3 -c 'import base64,struct;print(base64.b64encode(struct.pack("<2d",1.5,-2.0)).decode())'
        assert_eq!(f64le_base64(&[1.5, -2.0]), "AAAAAAAA+D8AAAAAAAAAwA==");
        assert_eq!(
            from_f64le_base64("AAAAAAAA+D8AAAAAAAAAwA==").unwrap(),
            [1.5, -2.0]
        );
    }

    #[test]
    fn malformed_byte_forms_are_refused_with_the_reason() {
        let bad = |x: &str| {
            serde_json::from_str::<Holder>(&format!(r#"{{"x":{x},"ch":{{}}}}"#))
                .unwrap_err()
                .to_string()
        };
        assert!(bad(r#"{"f64le":"AAAA"}"#).contains("not a whole number"));
        assert!(bad(r#"{"f64le":"!!!!"}"#).contains("not standard base64"));
        assert!(bad(r#"{"f64be":"AAAAAAAA+D8="}"#).contains("unknown array encoding `f64be`"));
        assert!(bad(r#"{}"#).contains("empty object"));
        assert!(bad(r#"{"f64le":"AAAAAAAA+D8=","n":1}"#).contains("only key"));
        assert!(bad(r#"{"f64le":3}"#).contains("base64 string"));
        assert!(bad(r#""AAAA""#).contains("an array of numbers or"));
        assert!(bad(r#"[1,"a"]"#).contains("expected f64"));
    }

    #[test]
    fn encodings_parse_from_their_names() {
        assert_eq!("json".parse(), Ok(ArrayEncoding::Json));
        assert_eq!("f64le".parse(), Ok(ArrayEncoding::F64le));
        assert!(
            "binary"
                .parse::<ArrayEncoding>()
                .unwrap_err()
                .contains("`json`")
        );
    }
}
