//! Just enough of Python's pickle to read the semantic-map files the ObjectNav community
//! publishes: dictionaries, numbers, strings and bytes, and NumPy arrays (as NumPy pickles
//! them: `numpy.core.multiarray._reconstruct` and `numpy.dtype`, then their state).
//!
//! Nothing is executed: a global names a constructor this reader knows (the two above and
//! NumPy's scalar), or it stays a name, and calling an unknown one gives [`Value::Call`],
//! which the caller reports as an unexpected field. Protocols 2 to 5 are read.

use std::collections::HashMap;
use std::io::Read;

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
    /// The stream is not a well-formed pickle.
    #[error("at byte {at}: {what}")]
    Malformed {
        /// What was wrong.
        what: String,
        /// Where.
        at: u64,
    },
}

/// The element type of a NumPy array.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dtype {
    /// `f` float, `i` signed, `u` unsigned, `b` bool, `U` unicode string.
    pub kind: char,
    /// Bytes per element (for `U`: 4 per character).
    pub size: usize,
    /// Little-endian (or single bytes).
    pub little: bool,
}

impl Dtype {
    /// Parses a NumPy type string (`<f8`, `|u1`, `f4`, `b1`, `<U12`, `bool`, `float64`).
    pub fn parse(s: &str) -> Option<Dtype> {
        let (little, body) = match s.as_bytes().first()? {
            b'<' | b'|' | b'=' => (true, &s[1..]),
            b'>' => (false, &s[1..]),
            _ => (true, s),
        };
        let named = match body {
            "bool" | "?" => Some(('b', 1)),
            "float64" | "double" => Some(('f', 8)),
            "float32" => Some(('f', 4)),
            "int64" => Some(('i', 8)),
            "int32" => Some(('i', 4)),
            "uint8" => Some(('u', 1)),
            _ => None,
        };
        let (kind, size) = match named {
            Some(n) => n,
            None => {
                let kind = body.chars().next()?;
                let n: usize = body[1..].parse().ok()?;
                match kind {
                    'U' => ('U', n * 4),
                    'f' | 'i' | 'u' | 'b' => (kind, n),
                    '?' => ('b', 1),
                    _ => return None,
                }
            }
        };
        let ok = match kind {
            'f' => size == 4 || size == 8,
            'i' | 'u' => matches!(size, 1 | 2 | 4 | 8),
            'b' => size == 1,
            _ => size > 0,
        };
        ok.then_some(Dtype { kind, size, little })
    }
}

/// A NumPy array: shape, element type and the raw bytes in C order.
#[derive(Debug, Clone, PartialEq)]
pub struct NdArray {
    /// Extent along each axis.
    pub shape: Vec<usize>,
    /// The element type.
    pub dtype: Dtype,
    /// `shape.iter().product() * dtype.size` bytes, row-major.
    pub data: Vec<u8>,
}

impl NdArray {
    /// Elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// True for an array of no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every element as a number (bools 0/1), or None for strings.
    pub fn to_f64(&self) -> Option<Vec<f64>> {
        let d = &self.dtype;
        let get = |b: &[u8]| -> Option<f64> {
            let mut a = [0u8; 8];
            a[..b.len()].copy_from_slice(b);
            if !d.little {
                a[..b.len()].reverse();
            }
            Some(match (d.kind, d.size) {
                ('f', 8) => f64::from_le_bytes(a),
                ('f', 4) => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                ('i', n) => {
                    let shift = 64 - 8 * n as u32;
                    ((i64::from_le_bytes(a) << shift) >> shift) as f64
                }
                ('u', _) => u64::from_le_bytes(a) as f64,
                ('b', 1) => f64::from(u8::from(a[0] != 0)),
                _ => return None,
            })
        };
        self.data.chunks_exact(d.size).map(get).collect()
    }

    /// Every element of a unicode array as a string (NumPy's fixed-width UTF-32, padded with
    /// NULs), or None for numbers.
    pub fn to_strings(&self) -> Option<Vec<String>> {
        if self.dtype.kind != 'U' {
            return None;
        }
        let little = self.dtype.little;
        Some(
            self.data
                .chunks_exact(self.dtype.size)
                .map(|e| {
                    e.chunks_exact(4)
                        .map(|c| {
                            let b = [c[0], c[1], c[2], c[3]];
                            if little {
                                u32::from_le_bytes(b)
                            } else {
                                u32::from_be_bytes(b)
                            }
                        })
                        .take_while(|&u| u != 0)
                        .filter_map(char::from_u32)
                        .collect()
                })
                .collect(),
        )
    }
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
    /// A list.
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

    /// The key as text: a str, or an int written out (SemExp keys floors by int).
    pub fn key_text(&self) -> String {
        match self {
            Value::Str(s) => s.clone(),
            Value::Int(i) => i.to_string(),
            v => v.kind().to_string(),
        }
    }
}

/// What the stack holds: values, and the marks that opcodes like TUPLE pop back to.
enum Slot {
    Mark,
    V(Value),
}

/// Reads one pickle from `r`.
pub fn load(r: impl Read) -> Result<Value, PickleError> {
    let mut m =
        Machine { r: std::io::BufReader::with_capacity(1 << 16, r), at: 0, stack: Vec::new(), memo: HashMap::new() };
    m.run()
}

struct Machine<R: Read> {
    r: std::io::BufReader<R>,
    at: u64,
    stack: Vec<Slot>,
    memo: HashMap<u32, Value>,
}

impl<R: Read> Machine<R> {
    fn bad<T>(&self, what: impl Into<String>) -> Result<T, PickleError> {
        Err(PickleError::Malformed { what: what.into(), at: self.at })
    }

    fn bytes(&mut self, n: usize) -> Result<Vec<u8>, PickleError> {
        // Read in pieces so that a corrupt length cannot ask for a huge allocation up front.
        let mut out = Vec::with_capacity(n.min(1 << 24));
        let got = (&mut self.r).take(n as u64).read_to_end(&mut out)?;
        self.at += got as u64;
        if got != n {
            return self.bad(format!("the stream ends inside a {n}-byte item"));
        }
        Ok(out)
    }

    fn u8(&mut self) -> Result<u8, PickleError> {
        Ok(self.bytes(1)?[0])
    }

    fn uint(&mut self, n: usize) -> Result<u64, PickleError> {
        let b = self.bytes(n)?;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(&b);
        Ok(u64::from_le_bytes(a))
    }

    fn line(&mut self) -> Result<String, PickleError> {
        let mut out = Vec::new();
        loop {
            let c = self.u8()?;
            if c == b'\n' {
                break;
            }
            if out.len() > 4096 {
                return self.bad("a text line longer than 4096 bytes");
            }
            out.push(c);
        }
        String::from_utf8(out).or_else(|_| self.bad("a line that is not UTF-8"))
    }

    fn text(&mut self, n: usize) -> Result<Value, PickleError> {
        let b = self.bytes(n)?;
        match String::from_utf8(b) {
            Ok(s) => Ok(Value::Str(s)),
            Err(_) => self.bad("a str that is not UTF-8"),
        }
    }

    fn push(&mut self, v: Value) {
        self.stack.push(Slot::V(v));
    }

    fn pop(&mut self) -> Result<Value, PickleError> {
        match self.stack.pop() {
            Some(Slot::V(v)) => Ok(v),
            Some(Slot::Mark) => self.bad("a mark where a value was expected"),
            None => self.bad("the stack is empty"),
        }
    }

    fn top(&mut self) -> Result<&mut Value, PickleError> {
        let at = self.at;
        match self.stack.last_mut() {
            Some(Slot::V(v)) => Ok(v),
            _ => Err(PickleError::Malformed { what: "no value on the stack".into(), at }),
        }
    }

    /// The values down to the last mark, in order, with the mark removed.
    fn pop_mark(&mut self) -> Result<Vec<Value>, PickleError> {
        let Some(k) = self.stack.iter().rposition(|s| matches!(s, Slot::Mark)) else {
            return self.bad("no mark on the stack");
        };
        let items = self.stack.split_off(k + 1);
        self.stack.pop();
        Ok(items.into_iter().filter_map(|s| if let Slot::V(v) = s { Some(v) } else { None }).collect())
    }

    fn run(&mut self) -> Result<Value, PickleError> {
        loop {
            let at = self.at;
            let op = self.u8()?;
            match op {
                0x80 => {
                    let proto = self.u8()?;
                    if !(2..=5).contains(&proto) {
                        return self.bad(format!("pickle protocol {proto} (2 to 5 are read)"));
                    }
                }
                0x95 => {
                    self.uint(8)?;
                }
                b'.' => return self.pop(),
                b'(' => self.stack.push(Slot::Mark),
                b'N' => self.push(Value::None),
                0x88 => self.push(Value::Bool(true)),
                0x89 => self.push(Value::Bool(false)),
                b'K' => {
                    let v = self.uint(1)?;
                    self.push(Value::Int(v as i64));
                }
                b'M' => {
                    let v = self.uint(2)?;
                    self.push(Value::Int(v as i64));
                }
                b'J' => {
                    let v = self.uint(4)? as u32 as i32;
                    self.push(Value::Int(i64::from(v)));
                }
                0x8a => {
                    let n = self.u8()? as usize;
                    let b = self.bytes(n)?;
                    if n > 8 {
                        return self.bad("an int wider than 64 bits");
                    }
                    let mut a = if b.last().is_some_and(|&x| x & 0x80 != 0) { [0xff; 8] } else { [0; 8] };
                    a[..n].copy_from_slice(&b);
                    self.push(Value::Int(i64::from_le_bytes(a)));
                }
                b'G' => {
                    let b = self.bytes(8)?;
                    let mut a = [0u8; 8];
                    a.copy_from_slice(&b);
                    self.push(Value::Float(f64::from_be_bytes(a)));
                }
                0x8c => {
                    let n = self.u8()? as usize;
                    let v = self.text(n)?;
                    self.push(v);
                }
                b'X' => {
                    let n = self.uint(4)? as usize;
                    let v = self.text(n)?;
                    self.push(v);
                }
                0x8d => {
                    let n = self.uint(8)? as usize;
                    let v = self.text(n)?;
                    self.push(v);
                }
                b'C' => {
                    let n = self.u8()? as usize;
                    let b = self.bytes(n)?;
                    self.push(Value::Bytes(b));
                }
                b'B' => {
                    let n = self.uint(4)? as usize;
                    let b = self.bytes(n)?;
                    self.push(Value::Bytes(b));
                }
                0x8e => {
                    let n = self.uint(8)? as usize;
                    let b = self.bytes(n)?;
                    self.push(Value::Bytes(b));
                }
                b'U' => {
                    // SHORT_BINSTRING: Python 2 str, read as latin-1 text.
                    let n = self.u8()? as usize;
                    let b = self.bytes(n)?;
                    self.push(Value::Str(b.iter().map(|&c| char::from(c)).collect()));
                }
                b')' => self.push(Value::Tuple(Vec::new())),
                0x85..=0x87 => {
                    let n = usize::from(op - 0x84);
                    let mut items = Vec::with_capacity(n);
                    for _ in 0..n {
                        items.push(self.pop()?);
                    }
                    items.reverse();
                    self.push(Value::Tuple(items));
                }
                b't' => {
                    let items = self.pop_mark()?;
                    self.push(Value::Tuple(items));
                }
                b']' => self.push(Value::List(Vec::new())),
                b'l' => {
                    let items = self.pop_mark()?;
                    self.push(Value::List(items));
                }
                b'a' => {
                    let v = self.pop()?;
                    match self.top()? {
                        Value::List(l) => l.push(v),
                        _ => return self.bad("APPEND to something not a list"),
                    }
                }
                b'e' => {
                    let items = self.pop_mark()?;
                    match self.top()? {
                        Value::List(l) => l.extend(items),
                        _ => return self.bad("APPENDS to something not a list"),
                    }
                }
                b'}' => self.push(Value::Dict(Vec::new())),
                b'd' => {
                    let items = self.pop_mark()?;
                    match pairs(items) {
                        Some(p) => self.push(Value::Dict(p)),
                        None => return self.bad("DICT with an odd number of items"),
                    }
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    match self.top()? {
                        Value::Dict(d) => d.push((k, v)),
                        _ => return self.bad("SETITEM on something not a dict"),
                    }
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    let Some(p) = pairs(items) else { return self.bad("SETITEMS with an odd number of items") };
                    match self.top()? {
                        Value::Dict(d) => d.extend(p),
                        _ => return self.bad("SETITEMS on something not a dict"),
                    }
                }
                0x94 => {
                    let n = self.memo.len() as u32;
                    let v = self.top()?.clone();
                    self.memo.insert(n, v);
                }
                b'q' | b'r' => {
                    let n = if op == b'q' { self.uint(1)? } else { self.uint(4)? } as u32;
                    let v = self.top()?.clone();
                    self.memo.insert(n, v);
                }
                b'h' | b'j' => {
                    let n = if op == b'h' { self.uint(1)? } else { self.uint(4)? } as u32;
                    let Some(v) = self.memo.get(&n).cloned() else {
                        return self.bad(format!("memo {n} was never stored"));
                    };
                    self.push(v);
                }
                b'c' => {
                    let module = self.line()?;
                    let name = self.line()?;
                    self.push(Value::Global(format!("{module}.{name}")));
                }
                0x93 => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    match (module, name) {
                        (Value::Str(m), Value::Str(n)) => self.push(Value::Global(format!("{m}.{n}"))),
                        _ => return self.bad("STACK_GLOBAL of something not two strs"),
                    }
                }
                b'R' => {
                    let args = self.pop()?;
                    let f = self.pop()?;
                    let v = self.call(f, args)?;
                    self.push(v);
                }
                0x81 => {
                    // NEWOBJ: cls.__new__(cls, *args), for what NumPy pickles that way.
                    let args = self.pop()?;
                    let f = self.pop()?;
                    let v = self.call(f, args)?;
                    self.push(v);
                }
                b'b' => {
                    let state = self.pop()?;
                    let obj = self.pop()?;
                    let v = self.build(obj, state)?;
                    self.push(v);
                }
                _ => return Err(PickleError::Opcode { op, at }),
            }
        }
    }

    /// A call of global `f`: the NumPy constructors are understood, others kept as named.
    fn call(&self, f: Value, args: Value) -> Result<Value, PickleError> {
        let Value::Global(name) = f else { return self.bad(format!("a call of {}", f.kind())) };
        let short = name.rsplit_once('.').map_or(name.as_str(), |(_, n)| n);
        let is_numpy = name.starts_with("numpy.");
        let Value::Tuple(a) = &args else { return self.bad(format!("{name} called with {}", args.kind())) };
        match (is_numpy, short) {
            (true, "_reconstruct") => Ok(Value::Array(NdArray {
                shape: Vec::new(),
                dtype: Dtype { kind: 'u', size: 1, little: true },
                data: Vec::new(),
            })),
            (true, "dtype") => match a.first() {
                Some(Value::Str(s)) => match Dtype::parse(s) {
                    Some(d) => Ok(Value::Dtype(d)),
                    None => self.bad(format!("the NumPy dtype {s:?} is not read")),
                },
                _ => self.bad("numpy.dtype called without a type string"),
            },
            (true, "scalar") => match (a.first(), a.get(1)) {
                (Some(Value::Dtype(d)), Some(Value::Bytes(b))) => {
                    let arr = NdArray { shape: vec![1], dtype: d.clone(), data: b.clone() };
                    match arr.to_f64().and_then(|v| v.first().copied()) {
                        Some(x) if d.kind == 'f' => Ok(Value::Float(x)),
                        Some(x) => Ok(Value::Int(x as i64)),
                        None => Ok(Value::Array(arr)),
                    }
                }
                _ => self.bad("numpy scalar called without a dtype and bytes"),
            },
            _ => Ok(Value::Call(name.clone(), Box::new(args.clone()))),
        }
    }

    /// Sets an object's state: a dtype's byte order, an array's shape, type and data.
    fn build(&self, obj: Value, state: Value) -> Result<Value, PickleError> {
        match (obj, state) {
            (Value::Dtype(mut d), Value::Tuple(s)) => {
                if let Some(Value::Str(order)) = s.get(1) {
                    d.little = order != ">";
                }
                Ok(Value::Dtype(d))
            }
            (Value::Array(_), Value::Tuple(s)) => {
                // (version, shape, dtype, is_fortran, raw data)
                let (Some(Value::Tuple(shape)), Some(Value::Dtype(dtype)), Some(fortran), Some(raw)) =
                    (s.get(1), s.get(2), s.get(3), s.get(4))
                else {
                    return self.bad("a NumPy array's state is not (version, shape, dtype, fortran, data)");
                };
                let shape: Option<Vec<usize>> =
                    shape.iter().map(|v| if let Value::Int(i) = v { usize::try_from(*i).ok() } else { None }).collect();
                let Some(shape) = shape else { return self.bad("a NumPy array's shape is not ints") };
                if *fortran == Value::Bool(true) && shape.iter().filter(|&&n| n > 1).count() > 1 {
                    return self.bad("a Fortran-ordered NumPy array (save it in C order)");
                }
                let data = match raw {
                    Value::Bytes(b) => b.clone(),
                    Value::Str(s) => s.chars().map(|c| c as u32 as u8).collect(),
                    v => return self.bad(format!("a NumPy array's data is {}", v.kind())),
                };
                let n: usize = shape.iter().product();
                if n.checked_mul(dtype.size) != Some(data.len()) {
                    return self.bad(format!(
                        "a NumPy array of shape {shape:?} and {} bytes per element holds {} bytes",
                        dtype.size,
                        data.len()
                    ));
                }
                Ok(Value::Array(NdArray { shape, dtype: dtype.clone(), data }))
            }
            (obj, _) => Ok(obj),
        }
    }
}

/// Alternating keys and values as pairs; None for an odd count.
fn pairs(items: Vec<Value>) -> Option<Vec<(Value, Value)>> {
    if items.len() % 2 != 0 {
        return None;
    }
    let mut it = items.into_iter();
    let mut out = Vec::new();
    while let (Some(k), Some(v)) = (it.next(), it.next()) {
        out.push((k, v));
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `pickle.dumps({'a': 1, 'b': [1.5, None, True], 'c': (b'xy', 'é')}, protocol=2)` as
    /// Python 3.11 writes it.
    const SMALL: &[u8] = b"\x80\x02}q\x00(X\x01\x00\x00\x00aq\x01K\x01X\x01\x00\x00\x00bq\x02]q\x03(G?\xf8\x00\x00\x00\x00\x00\x00N\x88eX\x01\x00\x00\x00cq\x04c_codecs\nencode\nq\x05X\x02\x00\x00\x00xyq\x06X\x06\x00\x00\x00latin1q\x07\x86q\x08Rq\tX\x02\x00\x00\x00\xc3\xa9q\n\x86q\x0bu.";

    #[test]
    fn a_protocol_2_pickle_of_plain_values_reads_back() {
        let v = load(SMALL).unwrap();
        let Value::Dict(d) = v else { panic!("{v:?}") };
        assert_eq!(d[0], (Value::Str("a".into()), Value::Int(1)));
        assert_eq!(d[1].1, Value::List(vec![Value::Float(1.5), Value::None, Value::Bool(true)]));
        // Protocol 2 writes bytes as a call of _codecs.encode: kept as that call, unexecuted.
        let Value::Tuple(t) = &d[2].1 else { panic!() };
        assert!(matches!(&t[0], Value::Call(name, _) if name == "_codecs.encode"));
        assert_eq!(t[1], Value::Str("é".into()));
    }

    /// `pickle.dumps({'Home': {0: {'sem_map': np.array([[[0, 1], [1, 0]], [[0, 0], [0, 1]]],
    /// dtype=np.float64), 'origin': np.array([-120, 350]), 'floor_height': 0.25}}},
    /// protocol=4)`, as NumPy 1.26 on Python 3.11 writes it (SemExp's `*_info.pbz2` form).
    const NUMPY: &[u8] = b"\x80\x04\x95Z\x01\x00\x00\x00\x00\x00\x00}\x94\x8c\x04Home\x94}\x94K\x00}\x94(\x8c\x07sem_map\x94\x8c\x15numpy.core.multiarray\x94\x8c\x0c_reconstruct\x94\x93\x94\x8c\x05numpy\x94\x8c\x07ndarray\x94\x93\x94K\x00\x85\x94C\x01b\x94\x87\x94R\x94(K\x01K\x02K\x02K\x02\x87\x94h\x08\x8c\x05dtype\x94\x93\x94\x8c\x02f8\x94\x89\x88\x87\x94R\x94(K\x03\x8c\x01<\x94NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00t\x94b\x89C@\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\xf0?\x00\x00\x00\x00\x00\x00\xf0?\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\xf0?\x94t\x94b\x8c\x06origin\x94h\x07h\nK\x00\x85\x94h\x0c\x87\x94R\x94(K\x01K\x02\x85\x94h\x11\x8c\x02i8\x94\x89\x88\x87\x94R\x94(K\x03h\x15NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00t\x94b\x89C\x10\x88\xff\xff\xff\xff\xff\xff\xff^\x01\x00\x00\x00\x00\x00\x00\x94t\x94b\x8c\x0cfloor_height\x94G?\xd0\x00\x00\x00\x00\x00\x00uss.";

    #[test]
    fn numpy_arrays_pickled_by_numpy_read_back_with_shape_type_and_values() {
        let Value::Dict(top) = load(NUMPY).unwrap() else { panic!() };
        assert_eq!(top[0].0, Value::Str("Home".into()));
        let Value::Dict(floors) = &top[0].1 else { panic!() };
        assert_eq!(floors[0].0, Value::Int(0));
        let Value::Dict(f) = &floors[0].1 else { panic!() };
        let Value::Array(m) = &f[0].1 else { panic!("{:?}", f[0].1) };
        assert_eq!((m.shape.clone(), m.dtype.kind, m.dtype.size), (vec![2, 2, 2], 'f', 8));
        assert_eq!(m.to_f64().unwrap(), vec![0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        let Value::Array(o) = &f[1].1 else { panic!() };
        assert_eq!(o.to_f64().unwrap(), vec![-120.0, 350.0]);
        assert_eq!(f[2], (Value::Str("floor_height".into()), Value::Float(0.25)));
    }

    #[test]
    fn a_pickled_numpy_scalar_is_its_number() {
        // pickle.dumps(np.float64(2.5), protocol=4)
        let b = b"\x80\x04\x95i\x00\x00\x00\x00\x00\x00\x00\x8c\x15numpy.core.multiarray\x94\x8c\x06scalar\x94\x93\x94\x8c\x05numpy\x94\x8c\x05dtype\x94\x93\x94\x8c\x02f8\x94\x89\x88\x87\x94R\x94(K\x03\x8c\x01<\x94NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00t\x94bC\x08\x00\x00\x00\x00\x00\x00\x04@\x94\x86\x94R\x94.";
        assert_eq!(load(&b[..]).unwrap(), Value::Float(2.5));
    }

    #[test]
    fn a_truncated_or_foreign_stream_is_an_error_with_its_offset() {
        let e = load(&SMALL[..20]).unwrap_err().to_string();
        assert!(e.contains("ends inside") || e.contains("at byte"), "{e}");
        let e = load(&b"\x80\x04\xff."[..]).unwrap_err().to_string();
        assert!(e.contains("0xff") && e.contains("byte 2"), "{e}");
        let e = load(&b"\x80\x09."[..]).unwrap_err().to_string();
        assert!(e.contains("protocol 9"), "{e}");
    }

    #[test]
    fn numpy_type_strings_parse_to_their_kinds_and_sizes() {
        assert_eq!(Dtype::parse("<f8"), Some(Dtype { kind: 'f', size: 8, little: true }));
        assert_eq!(Dtype::parse(">i4"), Some(Dtype { kind: 'i', size: 4, little: false }));
        assert_eq!(Dtype::parse("|b1"), Some(Dtype { kind: 'b', size: 1, little: true }));
        assert_eq!(Dtype::parse("<U7"), Some(Dtype { kind: 'U', size: 28, little: true }));
        assert_eq!(Dtype::parse("f2"), None);
        assert_eq!(Dtype::parse("<c16"), None);
        let a = NdArray { shape: vec![3], dtype: Dtype::parse("<i2").unwrap(), data: vec![1, 0, 0xff, 0xff, 0, 0x80] };
        assert_eq!(a.to_f64().unwrap(), vec![1.0, -1.0, -32768.0]);
    }
}
