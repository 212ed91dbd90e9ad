//! JSON encoding of the wire samples, their JSON Schema, and their flattened CSV columns.
//!
//! The wire crate (`aerobot-msgs`) has no serde; this module describes every sample once
//! ([`json_struct!`] in [`crate::messages`]) and derives four views from that description:
//!
//! * [`JsonField::to_json`] / [`JsonField::from_json`]: the message body written to the MCAP
//!   file (`message_encoding = "json"`), read back exactly (`f64` values survive bit for bit,
//!   also NaN and ±inf, which JSON cannot express as numbers: they are written as the strings
//!   `"NaN"`, `"Infinity"`, `"-Infinity"`);
//! * [`JsonField::schema`]: a JSON Schema (draft 2020-12) object per sample, the channel's
//!   `jsonschema` schema. Every field has a single `type`, nested definitions are inlined and
//!   no array holds arrays, which is the subset Foxglove's schema parser accepts;
//! * [`JsonField::columns`] / [`JsonField::cells`]: flattened CSV columns (`header.seq`,
//!   `q[0]`, `disturbance.force[1]`, ...) in field-declaration order.

use serde_json::{Map, Value};

/// Why a JSON value could not be decoded into a sample field.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("field `{path}`: expected {expected}, found {found}")]
pub struct FieldError {
    /// Path of the offending field inside the message, e.g. `disturbance.force[1]`.
    pub path: String,
    /// What was expected, in words.
    pub expected: &'static str,
    /// The JSON kind that was found (`null`, `a string`, `an array of 3`, ...).
    pub found: String,
}

impl FieldError {
    /// An error at the current value (its path is filled in by the enclosing levels).
    pub fn new(expected: &'static str, found: &Value) -> Self {
        FieldError {
            path: String::new(),
            expected,
            found: describe(found),
        }
    }

    /// Prefixes the path with the struct field `name`.
    pub fn within_field(mut self, name: &str) -> Self {
        self.path = if self.path.is_empty() {
            name.to_owned()
        } else if self.path.starts_with('[') {
            format!("{name}{}", self.path)
        } else {
            format!("{name}.{}", self.path)
        };
        self
    }

    /// Prefixes the path with the array index `i`.
    pub fn within_index(mut self, i: usize) -> Self {
        self.path = if self.path.is_empty() || self.path.starts_with('[') {
            format!("[{i}]{}", self.path)
        } else {
            format!("[{i}].{}", self.path)
        };
        self
    }
}

/// Short description of a JSON value's kind for error messages.
fn describe(v: &Value) -> String {
    match v {
        Value::Null => "null".to_owned(),
        Value::Bool(b) => format!("the boolean {b}"),
        Value::Number(n) => format!("the number {n}"),
        Value::String(s) if s.len() <= 40 => format!("the string {s:?}"),
        Value::String(s) => format!("a string of {} bytes", s.len()),
        Value::Array(a) => format!("an array of {} elements", a.len()),
        Value::Object(_) => "an object".to_owned(),
    }
}

/// A value that has a JSON encoding, a JSON Schema and CSV columns.
///
/// The `schema` and `columns` methods describe the *type*; they take `&self` only so that the
/// struct macro can name a field's type through a default instance.
pub trait JsonField: Sized {
    /// Encodes the value.
    fn to_json(&self) -> Value;
    /// Decodes a value written by [`Self::to_json`].
    fn from_json(value: &Value) -> Result<Self, FieldError>;
    /// JSON Schema of the encoding (a JSON object).
    fn schema(&self) -> Value;
    /// Appends the flattened CSV column names, `prefix` being this value's own name.
    fn columns(&self, prefix: &str, out: &mut Vec<String>);
    /// Appends the CSV cells, one per column of [`Self::columns`].
    fn cells(&self, out: &mut Vec<String>);
}

fn object_schema(kind: &str) -> Value {
    let mut m = Map::new();
    m.insert("type".to_owned(), Value::from(kind));
    Value::Object(m)
}

impl JsonField for f64 {
    fn to_json(&self) -> Value {
        if self.is_finite() {
            Value::from(*self)
        } else if self.is_nan() {
            Value::from("NaN")
        } else if *self > 0.0 {
            Value::from("Infinity")
        } else {
            Value::from("-Infinity")
        }
    }

    fn from_json(value: &Value) -> Result<Self, FieldError> {
        const EXPECTED: &str = "a number (or \"NaN\", \"Infinity\", \"-Infinity\")";
        match value {
            Value::Number(n) => n.as_f64().ok_or_else(|| FieldError::new(EXPECTED, value)),
            Value::String(s) => match s.as_str() {
                "NaN" => Ok(f64::NAN),
                "Infinity" => Ok(f64::INFINITY),
                "-Infinity" => Ok(f64::NEG_INFINITY),
                _ => Err(FieldError::new(EXPECTED, value)),
            },
            _ => Err(FieldError::new(EXPECTED, value)),
        }
    }

    fn schema(&self) -> Value {
        object_schema("number")
    }

    fn columns(&self, prefix: &str, out: &mut Vec<String>) {
        out.push(prefix.to_owned());
    }

    fn cells(&self, out: &mut Vec<String>) {
        // `Debug` is the shortest representation that parses back to the same bits
        // (`0.1`, `1e-7`, `NaN`, `inf`).
        out.push(format!("{self:?}"));
    }
}

fn unsigned_schema(max: u64) -> Value {
    let mut m = Map::new();
    m.insert("type".to_owned(), Value::from("integer"));
    m.insert("minimum".to_owned(), Value::from(0));
    m.insert("maximum".to_owned(), Value::from(max));
    Value::Object(m)
}

impl JsonField for u64 {
    fn to_json(&self) -> Value {
        Value::from(*self)
    }

    fn from_json(value: &Value) -> Result<Self, FieldError> {
        value
            .as_u64()
            .ok_or_else(|| FieldError::new("an integer in 0..=18446744073709551615", value))
    }

    fn schema(&self) -> Value {
        unsigned_schema(u64::MAX)
    }

    fn columns(&self, prefix: &str, out: &mut Vec<String>) {
        out.push(prefix.to_owned());
    }

    fn cells(&self, out: &mut Vec<String>) {
        out.push(self.to_string());
    }
}

impl JsonField for u32 {
    fn to_json(&self) -> Value {
        Value::from(*self)
    }

    fn from_json(value: &Value) -> Result<Self, FieldError> {
        value
            .as_u64()
            .and_then(|v| u32::try_from(v).ok())
            .ok_or_else(|| FieldError::new("an integer in 0..=4294967295", value))
    }

    fn schema(&self) -> Value {
        unsigned_schema(u64::from(u32::MAX))
    }

    fn columns(&self, prefix: &str, out: &mut Vec<String>) {
        out.push(prefix.to_owned());
    }

    fn cells(&self, out: &mut Vec<String>) {
        out.push(self.to_string());
    }
}

impl<T: JsonField + Copy + Default, const N: usize> JsonField for [T; N] {
    fn to_json(&self) -> Value {
        Value::Array(self.iter().map(JsonField::to_json).collect())
    }

    fn from_json(value: &Value) -> Result<Self, FieldError> {
        let items = match value {
            Value::Array(items) if items.len() == N => items,
            _ => {
                return Err(FieldError {
                    path: String::new(),
                    expected: "an array of the sample's fixed length",
                    found: format!("{} (length {N} expected)", describe(value)),
                });
            }
        };
        let mut out = [T::default(); N];
        for (i, (slot, item)) in out.iter_mut().zip(items).enumerate() {
            *slot = T::from_json(item).map_err(|e| e.within_index(i))?;
        }
        Ok(out)
    }

    fn schema(&self) -> Value {
        let mut m = Map::new();
        m.insert("type".to_owned(), Value::from("array"));
        m.insert("items".to_owned(), T::default().schema());
        m.insert("minItems".to_owned(), Value::from(N));
        m.insert("maxItems".to_owned(), Value::from(N));
        Value::Object(m)
    }

    fn columns(&self, prefix: &str, out: &mut Vec<String>) {
        for (i, item) in self.iter().enumerate() {
            item.columns(&format!("{prefix}[{i}]"), out);
        }
    }

    fn cells(&self, out: &mut Vec<String>) {
        for item in self {
            item.cells(out);
        }
    }
}

/// Codec forwarding to [`JsonField`]: the default for struct fields.
pub mod field {
    use super::{FieldError, JsonField, Value};

    /// See [`JsonField::to_json`].
    pub fn to_json<T: JsonField>(v: &T) -> Value {
        v.to_json()
    }
    /// See [`JsonField::from_json`].
    pub fn from_json<T: JsonField>(v: &Value) -> Result<T, FieldError> {
        T::from_json(v)
    }
    /// See [`JsonField::schema`].
    pub fn schema<T: JsonField>(witness: &T) -> Value {
        witness.schema()
    }
    /// See [`JsonField::columns`].
    pub fn columns<T: JsonField>(witness: &T, prefix: &str, out: &mut Vec<String>) {
        witness.columns(prefix, out);
    }
    /// See [`JsonField::cells`].
    pub fn cells<T: JsonField>(v: &T, out: &mut Vec<String>) {
        v.cells(out);
    }
}

/// Codec of a NUL-padded UTF-8 text field (`[u8; N]`, e.g. a URDF link name): a JSON string
/// of the bytes before the first NUL. A field that is not valid NUL-padded UTF-8 (a corrupt
/// sample) is written as an array of its `N` byte values instead, so it still reads back
/// exactly.
pub mod text {
    use super::{FieldError, Map, Value, describe};

    /// The text, if the bytes are valid NUL-padded UTF-8.
    pub fn as_str<const N: usize>(bytes: &[u8; N]) -> Option<&str> {
        let len = bytes.iter().position(|&b| b == 0).unwrap_or(N);
        if bytes[len..].iter().any(|&b| b != 0) {
            return None;
        }
        core::str::from_utf8(&bytes[..len]).ok()
    }

    /// Encodes the field.
    pub fn to_json<const N: usize>(bytes: &[u8; N]) -> Value {
        match as_str(bytes) {
            Some(s) => Value::from(s),
            None => Value::Array(bytes.iter().map(|&b| Value::from(b)).collect()),
        }
    }

    /// Decodes a string of at most `N` bytes without NUL, or an array of `N` byte values.
    pub fn from_json<const N: usize>(value: &Value) -> Result<[u8; N], FieldError> {
        let mut out = [0u8; N];
        match value {
            Value::String(s) if s.len() <= N && !s.as_bytes().contains(&0) => {
                out[..s.len()].copy_from_slice(s.as_bytes());
                Ok(out)
            }
            Value::Array(items) if items.len() == N => {
                for (i, (slot, item)) in out.iter_mut().zip(items).enumerate() {
                    *slot = item
                        .as_u64()
                        .and_then(|b| u8::try_from(b).ok())
                        .ok_or_else(|| {
                            FieldError::new("a byte value 0..=255", item).within_index(i)
                        })?;
                }
                Ok(out)
            }
            _ => Err(FieldError {
                path: String::new(),
                expected: "a string without NUL that fits the field, or an array of its bytes",
                found: format!("{} (field capacity {N} bytes)", describe(value)),
            }),
        }
    }

    /// `{"type": "string"}`.
    pub fn schema<const N: usize>(_witness: &[u8; N]) -> Value {
        let mut m = Map::new();
        m.insert("type".to_owned(), Value::from("string"));
        m.insert("maxLength".to_owned(), Value::from(N));
        Value::Object(m)
    }

    /// One column.
    pub fn columns<const N: usize>(_witness: &[u8; N], prefix: &str, out: &mut Vec<String>) {
        out.push(prefix.to_owned());
    }

    /// The text (or, for a corrupt field, its bytes in hex).
    pub fn cells<const N: usize>(bytes: &[u8; N], out: &mut Vec<String>) {
        match as_str(bytes) {
            Some(s) => out.push(s.to_owned()),
            None => out.push(bytes.iter().map(|b| format!("{b:02x}")).collect()),
        }
    }
}

/// Describes a wire struct field by field and implements [`JsonField`] for it:
///
/// ```text
/// json_struct!(Type, "title", skip [padding fields], {
///     field: "description",
///     field with codec_module: "description", // a module in scope with the five functions
/// });
/// ```
///
/// The struct literal in `from_json` names every field (the listed ones plus the `skip`ped
/// padding, which is written as zero), so adding a field to a wire type without describing it
/// here fails to compile.
macro_rules! json_struct {
    (@call [] $fn:ident ($($arg:expr),*)) => { $crate::codec::field::$fn($($arg),*) };
    (@call [$codec:ident] $fn:ident ($($arg:expr),*)) => { $codec::$fn($($arg),*) };
    ($ty:ty, $title:literal, skip [$($skip:ident),*], {
        $($field:ident $(with $codec:ident)? : $desc:literal),* $(,)?
    }) => {
        impl $crate::codec::JsonField for $ty {
            fn to_json(&self) -> serde_json::Value {
                let mut m = serde_json::Map::new();
                $(
                    m.insert(
                        stringify!($field).to_owned(),
                        json_struct!(@call [$($codec)?] to_json (&self.$field)),
                    );
                )*
                serde_json::Value::Object(m)
            }

            fn from_json(
                value: &serde_json::Value,
            ) -> Result<Self, $crate::codec::FieldError> {
                let obj = value.as_object().ok_or_else(|| {
                    $crate::codec::FieldError::new("an object", value)
                })?;
                Ok(Self {
                    $(
                        $field: {
                            let v = obj.get(stringify!($field)).ok_or_else(|| {
                                $crate::codec::FieldError {
                                    path: stringify!($field).to_owned(),
                                    expected: "the field to be present",
                                    found: "no such key".to_owned(),
                                }
                            })?;
                            json_struct!(@call [$($codec)?] from_json (v))
                                .map_err(|e| e.within_field(stringify!($field)))?
                        },
                    )*
                    $($skip: Default::default(),)*
                })
            }

            fn schema(&self) -> serde_json::Value {
                let mut props = serde_json::Map::new();
                $(
                    let mut s = json_struct!(@call [$($codec)?] schema (&self.$field));
                    if let Some(o) = s.as_object_mut() {
                        o.insert("description".to_owned(), serde_json::Value::from($desc));
                    }
                    props.insert(stringify!($field).to_owned(), s);
                )*
                let mut m = serde_json::Map::new();
                m.insert("type".to_owned(), serde_json::Value::from("object"));
                m.insert("title".to_owned(), serde_json::Value::from($title));
                m.insert("properties".to_owned(), serde_json::Value::Object(props));
                m.insert(
                    "required".to_owned(),
                    serde_json::Value::from(vec![$(stringify!($field)),*]),
                );
                serde_json::Value::Object(m)
            }

            fn columns(&self, prefix: &str, out: &mut Vec<String>) {
                $(
                    let name = if prefix.is_empty() {
                        stringify!($field).to_owned()
                    } else {
                        format!("{prefix}.{}", stringify!($field))
                    };
                    json_struct!(@call [$($codec)?] columns (&self.$field, &name, out));
                )*
            }

            fn cells(&self, out: &mut Vec<String>) {
                $(json_struct!(@call [$($codec)?] cells (&self.$field, out));)*
            }
        }
    };
}
pub(crate) use json_struct;

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn floats_round_trip_bit_for_bit_including_non_finite() {
        let values = [
            0.0,
            -0.0,
            0.1,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -1.234_567_890_123_456_7e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for v in values {
            let text = serde_json::to_string(&v.to_json()).unwrap();
            let back = f64::from_json(&serde_json::from_str(&text).unwrap()).unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v:?} -> {text} -> {back:?}");
        }
        assert_eq!(f64::NAN.to_json(), Value::from("NaN"));
        assert_eq!(f64::NEG_INFINITY.to_json(), Value::from("-Infinity"));
    }

    #[test]
    fn decoding_errors_name_the_path_and_the_expectation() {
        let err = <[f64; 3]>::from_json(&serde_json::json!([1.0, "x", 2.0])).unwrap_err();
        assert_eq!(err.path, "[1]");
        assert!(err.to_string().contains("expected a number"), "{err}");
        assert!(err.to_string().contains("the string \"x\""), "{err}");
        let err = <[f64; 3]>::from_json(&serde_json::json!([1.0])).unwrap_err();
        assert!(err.found.contains("length 3 expected"), "{err}");
        let err = u32::from_json(&serde_json::json!(4_294_967_296u64)).unwrap_err();
        assert!(err.expected.contains("4294967295"), "{err}");
        assert_eq!(
            FieldError::new("x", &Value::Null)
                .within_index(2)
                .within_field("q")
                .within_field("header")
                .path,
            "header.q[2]"
        );
    }

    #[test]
    fn text_fields_are_strings_unless_corrupt() {
        let mut b = [0u8; 8];
        b[..5].copy_from_slice(b"torso");
        assert_eq!(text::to_json(&b), Value::from("torso"));
        assert_eq!(text::from_json::<8>(&Value::from("torso")).unwrap(), b);
        // Not NUL-padded: kept as bytes.
        let mut bad = b;
        bad[7] = b'x';
        let j = text::to_json(&bad);
        assert!(j.is_array());
        assert_eq!(text::from_json::<8>(&j).unwrap(), bad);
        assert!(
            text::from_json::<4>(&Value::from("torso")).is_err(),
            "too long"
        );
        assert!(
            text::from_json::<8>(&Value::from("a\0b")).is_err(),
            "NUL inside"
        );
        let mut cells = Vec::new();
        text::cells(&bad, &mut cells);
        assert_eq!(cells, vec!["746f72736f000078".to_owned()]);
    }

    #[test]
    fn array_columns_are_indexed() {
        let mut cols = Vec::new();
        [0.0f64; 3].columns("q", &mut cols);
        assert_eq!(cols, ["q[0]", "q[1]", "q[2]"]);
        let mut cells = Vec::new();
        [1.5f64, f64::NAN, 1e-7].cells(&mut cells);
        assert_eq!(cells, ["1.5", "NaN", "1e-7"]);
    }
}
