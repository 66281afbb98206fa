//! Just enough of Python's pickle to read the semantic-map files the ObjectNav community
//! publishes: dictionaries, numbers, strings and bytes, and NumPy arrays (as NumPy pickles
//! them: `numpy.core.multiarray._reconstruct` and `numpy.dtype`, then their state).
//!
//! Nothing is executed: a global names a constructor this reader knows (the two above,
//! NumPy's scalar, and `_codecs.encode`, which protocol 2 writes bytes with), or it stays a
//! name, and calling an unknown one gives [`Value::Call`], which the caller reports as an
//! unexpected field. Protocols 2 to 5 are read (5's out-of-band buffers are not in a file).
//!
//! **Objects are shared as Python shares them.** The stream builds objects and refers back
//! to them through its memo; an object is filled in after it is memoised (a dict's items, an
//! array's state), so the reader keeps every object once ([`machine`]'s arena) and every
//! reference sees the finished object. What it hands back is a tree ([`Value`]), an array's
//! bytes shared between the places that hold it.
//!
//! **Bounded.** A hostile stream cannot make the reader take unbounded time, memory or
//! stack: at most [`MAX_OBJECTS`] objects, values nested at most [`MAX_DEPTH`] deep, at most
//! [`MAX_VALUES`] values in the tree handed back (an object shared *n* times counts *n*
//! times, so a pair of pairs of pairs… cannot double its way to gigabytes), at most
//! [`MAX_COPIED_BYTES`] of strings and bytes copied into it, and the bytes of the stream
//! itself capped by the caller (`topvnav_files::Inflating`).

mod machine;
mod numpy;

pub use numpy::{byte_size, Dtype, NdArray};
use std::io::Read;

/// The most objects a stream may build (a map file builds a few hundred).
pub const MAX_OBJECTS: usize = 4_000_000;

/// The deepest values may nest (a map file nests four: scenes, floors, fields, arrays).
pub const MAX_DEPTH: usize = 64;

/// The most values the tree handed back may hold, shared values counted each time.
pub const MAX_VALUES: usize = 1_000_000;

/// The most bytes of strings and bytes objects copied into the tree handed back (arrays'
/// data are shared, not copied).
pub const MAX_COPIED_BYTES: usize = 256 << 20;

/// An error of the pickle stream, with the byte offset where it happened.
#[derive(Debug, thiserror::Error)]
pub enum PickleError {
    /// The stream could not be read.
    #[error("read failed: {0}")]
    Io(#[from] std::io::Error),
    /// An opcode this reader does not know.
    #[error("at byte {at}: unsupported pickle opcode 0x{op:02x}")]
    Opcode {
        /// The opcode.
        op: u8,
        /// Its offset.
        at: u64,
    },
    /// The stream is not a well-formed pickle, or passes one of the bounds.
    #[error("at byte {at}: {what}")]
    Malformed {
        /// What was wrong.
        what: String,
        /// Where.
        at: u64,
    },
}

/// A value of the pickle.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `None`.
    None,
    /// A bool.
    Bool(bool),
    /// An int (beyond 64 bits is an error).
    Int(i64),
    /// A float.
    Float(f64),
    /// A str.
    Str(String),
    /// A bytes object.
    Bytes(Vec<u8>),
    /// A tuple.
    Tuple(Vec<Value>),
    /// A list (or a set).
    List(Vec<Value>),
    /// A dict, in insertion order.
    Dict(Vec<(Value, Value)>),
    /// A global's name, `module.name`, not yet called.
    Global(String),
    /// A NumPy dtype.
    Dtype(Dtype),
    /// A NumPy array.
    Array(NdArray),
    /// The result of calling a global this reader does not know, with its arguments.
    Call(String, Box<Value>),
}

impl Value {
    /// A short name of the value's kind, for error messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Value::None => "None",
            Value::Bool(_) => "a bool",
            Value::Int(_) => "an int",
            Value::Float(_) => "a float",
            Value::Str(_) => "a str",
            Value::Bytes(_) => "bytes",
            Value::Tuple(_) => "a tuple",
            Value::List(_) => "a list",
            Value::Dict(_) => "a dict",
            Value::Global(_) => "a global",
            Value::Dtype(_) => "a dtype",
            Value::Array(_) => "an array",
            Value::Call(..) => "an unknown object",
        }
    }

    /// The value as a number (int, float, bool, or a one-element array).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            Value::Bool(b) => Some(f64::from(u8::from(*b))),
            Value::Array(a) if a.len() == 1 => a.to_f64()?.first().copied(),
            _ => None,
        }
    }

    /// The key as text: a str, an int or a float written out (SemExp keys floors by int;
    /// `0.0` and `1.0` stay two keys), a bool as Python writes it; None for other kinds,
    /// which name nothing.
    pub fn key_text(&self) -> Option<String> {
        match self {
            Value::Str(s) => Some(s.clone()),
            Value::Int(i) => Some(i.to_string()),
            Value::Float(f) if f.is_finite() => Some(format!("{f:?}")),
            Value::Bool(b) => Some(if *b { "True" } else { "False" }.to_string()),
            _ => None,
        }
    }
}

/// Reads one pickle from `r`: the whole stream, which must end at the pickle's STOP.
pub fn load(r: impl Read) -> Result<Value, PickleError> {
    machine::Machine::new(r).run()
}

#[cfg(test)]
mod tests;
