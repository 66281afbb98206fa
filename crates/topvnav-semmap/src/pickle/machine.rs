//! The pickle machine: opcodes run over an arena of objects, so that a memo reference is
//! the same object (filled in later as Python fills it in), then the tree handed back.

use super::numpy::{Dtype, NdArray};
use super::{PickleError, Value, MAX_COPIED_BYTES, MAX_DEPTH, MAX_OBJECTS, MAX_VALUES};
use std::collections::HashMap;
use std::io::Read;
use std::sync::Arc;

/// An object's index in the arena.
type Id = u32;

/// An object the stream built.
enum Obj {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Bytes(Arc<Vec<u8>>),
    Tuple(Vec<Id>),
    List(Vec<Id>),
    Dict(Vec<(Id, Id)>),
    Global(String),
    Dtype(Dtype),
    /// What NumPy's `_reconstruct` made, waiting for its state (BUILD).
    Unbuilt,
    Array(NdArray),
    Call(String, Id),
}

/// What the stack holds: objects, and the marks that opcodes like TUPLE pop back to.
enum Slot {
    Mark,
    V(Id),
}

pub(super) struct Machine<R: Read> {
    r: std::io::BufReader<R>,
    at: u64,
    objs: Vec<Obj>,
    stack: Vec<Slot>,
    memo: HashMap<u32, Id>,
}

impl<R: Read> Machine<R> {
    pub(super) fn new(r: R) -> Self {
        Self {
            r: std::io::BufReader::with_capacity(1 << 16, r),
            at: 0,
            objs: Vec::new(),
            stack: Vec::new(),
            memo: HashMap::new(),
        }
    }

    fn bad<T>(&self, what: impl Into<String>) -> Result<T, PickleError> {
        Err(PickleError::Malformed { what: what.into(), at: self.at })
    }

    fn bytes(&mut self, n: u64) -> Result<Vec<u8>, PickleError> {
        // Read in pieces so that a corrupt length cannot ask for a huge allocation up front;
        // the stream's own cap ends a long one.
        let mut out = Vec::with_capacity(n.min(1 << 24) as usize);
        let got = (&mut self.r).take(n).read_to_end(&mut out)?;
        self.at += got as u64;
        if got as u64 != n {
            return self.bad(format!("the stream ends inside a {n}-byte item"));
        }
        Ok(out)
    }

    fn u8(&mut self) -> Result<u8, PickleError> {
        Ok(self.bytes(1)?[0])
    }

    fn uint(&mut self, n: u64) -> Result<u64, PickleError> {
        let b = self.bytes(n)?;
        let mut a = [0u8; 8];
        a[..b.len()].copy_from_slice(&b);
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

    fn text(&mut self, n: u64) -> Result<Obj, PickleError> {
        let b = self.bytes(n)?;
        match String::from_utf8(b) {
            Ok(s) => Ok(Obj::Str(s)),
            Err(_) => self.bad("a str that is not UTF-8"),
        }
    }

    /// Adds an object to the arena.
    fn new_obj(&mut self, o: Obj) -> Result<Id, PickleError> {
        if self.objs.len() >= MAX_OBJECTS {
            return self.bad(format!("the pickle builds more than {MAX_OBJECTS} objects (a map file builds hundreds)"));
        }
        self.objs.push(o);
        Ok((self.objs.len() - 1) as Id)
    }

    fn push(&mut self, o: Obj) -> Result<(), PickleError> {
        let id = self.new_obj(o)?;
        self.stack.push(Slot::V(id));
        Ok(())
    }

    fn pop(&mut self) -> Result<Id, PickleError> {
        match self.stack.pop() {
            Some(Slot::V(v)) => Ok(v),
            Some(Slot::Mark) => self.bad("a mark where a value was expected"),
            None => self.bad("the stack is empty"),
        }
    }

    fn top(&self) -> Result<Id, PickleError> {
        match self.stack.last() {
            Some(Slot::V(v)) => Ok(*v),
            _ => self.bad("no value on the stack"),
        }
    }

    /// The values down to the last mark, in order, with the mark removed.
    fn pop_mark(&mut self) -> Result<Vec<Id>, PickleError> {
        let Some(k) = self.stack.iter().rposition(|s| matches!(s, Slot::Mark)) else {
            return self.bad("no mark on the stack");
        };
        let items = self.stack.split_off(k + 1);
        self.stack.pop();
        Ok(items.into_iter().filter_map(|s| if let Slot::V(v) = s { Some(v) } else { None }).collect())
    }

    /// Adds `items` to the list (or set) on top of the stack.
    fn extend_list(&mut self, items: Vec<Id>, op: &str) -> Result<(), PickleError> {
        let t = self.top()? as usize;
        match &mut self.objs[t] {
            Obj::List(l) => {
                l.extend(items);
                Ok(())
            }
            _ => self.bad(format!("{op} to something not a list")),
        }
    }

    /// Adds alternating keys and values to the dict on top of the stack.
    fn extend_dict(&mut self, items: Vec<Id>, op: &str) -> Result<(), PickleError> {
        let Some(p) = pairs(items) else { return self.bad(format!("{op} with an odd number of items")) };
        let t = self.top()? as usize;
        match &mut self.objs[t] {
            Obj::Dict(d) => {
                d.extend(p);
                Ok(())
            }
            _ => self.bad(format!("{op} on something not a dict")),
        }
    }

    fn memo_put(&mut self, n: u32) -> Result<(), PickleError> {
        let v = self.top()?;
        self.memo.insert(n, v);
        Ok(())
    }

    fn memo_get(&mut self, n: u32) -> Result<(), PickleError> {
        let Some(&v) = self.memo.get(&n) else { return self.bad(format!("memo {n} was never stored")) };
        self.stack.push(Slot::V(v));
        Ok(())
    }

    /// Runs the stream to its STOP and hands back the tree of what it built.
    pub(super) fn run(mut self) -> Result<Value, PickleError> {
        let root = self.opcodes()?;
        let mut rest = [0u8; 1];
        if self.r.read(&mut rest)? > 0 {
            return self.bad("more data follows the pickle's end (STOP)");
        }
        // What the tree passes is said at the STOP that asked for it.
        let stop = self.at - 1;
        let mut budget = Budget { values: 0, copied: 0 };
        self.value(root, 0, &mut budget).map_err(|what| PickleError::Malformed { what, at: stop })
    }

    /// Runs opcodes to STOP; the object on the stack then.
    fn opcodes(&mut self) -> Result<Id, PickleError> {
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
                b'0' => {
                    self.pop()?;
                }
                b'1' => {
                    self.pop_mark()?;
                }
                b'2' => {
                    let v = self.top()?;
                    self.stack.push(Slot::V(v));
                }
                b'N' => self.push(Obj::None)?,
                0x88 => self.push(Obj::Bool(true))?,
                0x89 => self.push(Obj::Bool(false))?,
                b'K' => {
                    let v = self.uint(1)?;
                    self.push(Obj::Int(v as i64))?;
                }
                b'M' => {
                    let v = self.uint(2)?;
                    self.push(Obj::Int(v as i64))?;
                }
                b'J' => {
                    let v = self.uint(4)? as u32 as i32;
                    self.push(Obj::Int(i64::from(v)))?;
                }
                0x8a | 0x8b => {
                    let n = if op == 0x8a { self.uint(1)? } else { self.uint(4)? };
                    if n > 8 {
                        return self.bad("an int wider than 64 bits");
                    }
                    let b = self.bytes(n)?;
                    let mut a = if b.last().is_some_and(|&x| x & 0x80 != 0) { [0xff; 8] } else { [0; 8] };
                    a[..b.len()].copy_from_slice(&b);
                    self.push(Obj::Int(i64::from_le_bytes(a)))?;
                }
                b'G' => {
                    let b = self.bytes(8)?;
                    let mut a = [0u8; 8];
                    a.copy_from_slice(&b);
                    self.push(Obj::Float(f64::from_be_bytes(a)))?;
                }
                0x8c | b'X' | 0x8d => {
                    let n = match op {
                        0x8c => self.uint(1)?,
                        b'X' => self.uint(4)?,
                        _ => self.uint(8)?,
                    };
                    let v = self.text(n)?;
                    self.push(v)?;
                }
                b'C' | b'B' | 0x8e | 0x96 => {
                    // SHORT_BINBYTES, BINBYTES, BINBYTES8, and protocol 5's BYTEARRAY8.
                    let n = match op {
                        b'C' => self.uint(1)?,
                        b'B' => self.uint(4)?,
                        _ => self.uint(8)?,
                    };
                    let b = self.bytes(n)?;
                    self.push(Obj::Bytes(Arc::new(b)))?;
                }
                0x97 => {
                    return self.bad("an out-of-band buffer (NEXT_BUFFER): pickle it without buffer_callback");
                }
                0x98 => {
                    // READONLY_BUFFER: the buffer on the stack stays what it is.
                    self.top()?;
                }
                b'U' => {
                    // SHORT_BINSTRING: Python 2 str, read as latin-1 text.
                    let n = self.uint(1)?;
                    let b = self.bytes(n)?;
                    self.push(Obj::Str(b.iter().map(|&c| char::from(c)).collect()))?;
                }
                b')' => self.push(Obj::Tuple(Vec::new()))?,
                0x85..=0x87 => {
                    let n = usize::from(op - 0x84);
                    let mut items = Vec::with_capacity(n);
                    for _ in 0..n {
                        items.push(self.pop()?);
                    }
                    items.reverse();
                    self.push(Obj::Tuple(items))?;
                }
                b't' => {
                    let items = self.pop_mark()?;
                    self.push(Obj::Tuple(items))?;
                }
                b']' | 0x8f => self.push(Obj::List(Vec::new()))?,
                b'l' | 0x91 => {
                    let items = self.pop_mark()?;
                    self.push(Obj::List(items))?;
                }
                b'a' => {
                    let v = self.pop()?;
                    self.extend_list(vec![v], "APPEND")?;
                }
                b'e' | 0x90 => {
                    let items = self.pop_mark()?;
                    self.extend_list(items, "APPENDS")?;
                }
                b'}' => self.push(Obj::Dict(Vec::new()))?,
                b'd' => {
                    let items = self.pop_mark()?;
                    match pairs(items) {
                        Some(p) => self.push(Obj::Dict(p))?,
                        None => return self.bad("DICT with an odd number of items"),
                    }
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    self.extend_dict(vec![k, v], "SETITEM")?;
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    self.extend_dict(items, "SETITEMS")?;
                }
                0x94 => self.memo_put(self.memo.len() as u32)?,
                b'q' => {
                    let n = self.uint(1)? as u32;
                    self.memo_put(n)?;
                }
                b'r' => {
                    let n = self.uint(4)? as u32;
                    self.memo_put(n)?;
                }
                b'h' => {
                    let n = self.uint(1)? as u32;
                    self.memo_get(n)?;
                }
                b'j' => {
                    let n = self.uint(4)? as u32;
                    self.memo_get(n)?;
                }
                b'c' => {
                    let module = self.line()?;
                    let name = self.line()?;
                    self.push(Obj::Global(format!("{module}.{name}")))?;
                }
                0x93 => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    match (&self.objs[module as usize], &self.objs[name as usize]) {
                        (Obj::Str(m), Obj::Str(n)) => {
                            let g = format!("{m}.{n}");
                            self.push(Obj::Global(g))?;
                        }
                        _ => return self.bad("STACK_GLOBAL of something not two strs"),
                    }
                }
                b'R' | 0x81 => {
                    // REDUCE, and NEWOBJ (cls.__new__(cls, *args)) for what NumPy pickles that way.
                    let args = self.pop()?;
                    let f = self.pop()?;
                    let v = self.call(f, args)?;
                    self.push(v)?;
                }
                0x92 => {
                    // NEWOBJ_EX: the keyword arguments are not needed for what is read.
                    self.pop()?;
                    let args = self.pop()?;
                    let f = self.pop()?;
                    let v = self.call(f, args)?;
                    self.push(v)?;
                }
                b'b' => {
                    let state = self.pop()?;
                    let obj = self.top()?;
                    self.build(obj, state)?;
                }
                _ => return Err(PickleError::Opcode { op, at }),
            }
        }
    }

    /// A call of global `f`: the NumPy constructors and `_codecs.encode` are understood,
    /// others kept as named.
    fn call(&self, f: Id, args: Id) -> Result<Obj, PickleError> {
        let Obj::Global(name) = &self.objs[f as usize] else {
            return self.bad("a call of something that is not a global");
        };
        let short = name.rsplit_once('.').map_or(name.as_str(), |(_, n)| n);
        let is_numpy = name.starts_with("numpy.");
        let Obj::Tuple(a) = &self.objs[args as usize] else {
            return self.bad(format!("{name} called without a tuple"));
        };
        let arg = |i: usize| a.get(i).map(|&id| &self.objs[id as usize]);
        match (is_numpy, short) {
            (true, "_reconstruct") => Ok(Obj::Unbuilt),
            (true, "dtype") => match arg(0) {
                Some(Obj::Str(s)) => match Dtype::parse(s) {
                    Some(d) => Ok(Obj::Dtype(d)),
                    None => self.bad(format!("the NumPy dtype {s:?} is not read")),
                },
                _ => self.bad("numpy.dtype called without a type string"),
            },
            (true, "scalar") => match (arg(0), arg(1)) {
                (Some(Obj::Dtype(d)), Some(Obj::Bytes(b))) => {
                    let arr = NdArray::new(vec![], d.clone(), b.clone())
                        .or_else(|e| self.bad(format!("a NumPy scalar: {e}")))?;
                    match arr.to_f64().and_then(|v| v.first().copied()) {
                        Some(x) if d.kind == 'f' => Ok(Obj::Float(x)),
                        Some(x) => Ok(Obj::Int(x as i64)),
                        None => Ok(Obj::Array(arr)),
                    }
                }
                _ => self.bad("numpy scalar called without a dtype and bytes"),
            },
            // Protocol 2 writes bytes as `_codecs.encode(text, 'latin1')`: a conversion of data.
            (false, "encode") if name == "_codecs.encode" => match (arg(0), arg(1)) {
                (Some(Obj::Str(s)), Some(Obj::Str(enc))) if matches!(enc.as_str(), "latin1" | "latin-1") => {
                    let bytes: Option<Vec<u8>> = s.chars().map(|c| u8::try_from(u32::from(c)).ok()).collect();
                    match bytes {
                        Some(b) => Ok(Obj::Bytes(Arc::new(b))),
                        None => self.bad("_codecs.encode of a character beyond latin-1"),
                    }
                }
                _ => Ok(Obj::Call(name.clone(), args)),
            },
            _ => Ok(Obj::Call(name.clone(), args)),
        }
    }

    /// Sets an object's state in place: a dtype's byte order, an array's shape, type and
    /// data; other objects keep theirs.
    fn build(&mut self, obj: Id, state: Id) -> Result<(), PickleError> {
        let Obj::Tuple(s) = &self.objs[state as usize] else { return Ok(()) };
        let item = |i: usize| s.get(i).map(|&id| &self.objs[id as usize]);
        let built = match &self.objs[obj as usize] {
            Obj::Dtype(d) => {
                let mut d = d.clone();
                if let Some(Obj::Str(order)) = item(1) {
                    d.little = order != ">";
                }
                Obj::Dtype(d)
            }
            Obj::Unbuilt => {
                // (version, shape, dtype, is_fortran, raw data)
                let (Some(Obj::Tuple(shape)), Some(Obj::Dtype(dtype)), Some(fortran), Some(raw)) =
                    (item(1), item(2), item(3), item(4))
                else {
                    return self.bad("a NumPy array's state is not (version, shape, dtype, fortran, data)");
                };
                let shape: Option<Vec<usize>> = shape
                    .iter()
                    .map(|&id| if let Obj::Int(i) = self.objs[id as usize] { usize::try_from(i).ok() } else { None })
                    .collect();
                let Some(shape) = shape else { return self.bad("a NumPy array's shape is not ints") };
                if matches!(fortran, Obj::Bool(true)) && shape.iter().filter(|&&n| n > 1).count() > 1 {
                    return self.bad("a Fortran-ordered NumPy array (save it in C order)");
                }
                let data = match raw {
                    Obj::Bytes(b) => b.clone(),
                    Obj::Str(s) => Arc::new(s.chars().map(|c| c as u32 as u8).collect()),
                    _ => return self.bad("a NumPy array's data is not bytes"),
                };
                match NdArray::new(shape, dtype.clone(), data) {
                    Ok(a) => Obj::Array(a),
                    Err(e) => return self.bad(format!("a NumPy array of {e}")),
                }
            }
            _ => return Ok(()),
        };
        self.objs[obj as usize] = built;
        Ok(())
    }

    /// The tree of object `id`, within the depth and size bounds.
    fn value(&self, id: Id, depth: usize, b: &mut Budget) -> Result<Value, String> {
        if depth > MAX_DEPTH {
            return Err(format!("values nest more than {MAX_DEPTH} deep (or a container holds itself)"));
        }
        b.values += 1;
        if b.values > MAX_VALUES {
            return Err(format!(
                "the pickle holds more than {MAX_VALUES} values (shared objects counted each time they appear)"
            ));
        }
        let mut copy = |n: usize| -> Result<(), String> {
            b.copied += n;
            if b.copied > MAX_COPIED_BYTES {
                return Err(format!("the pickle's strings and bytes pass {MAX_COPIED_BYTES} bytes"));
            }
            Ok(())
        };
        Ok(match &self.objs[id as usize] {
            Obj::None => Value::None,
            Obj::Bool(v) => Value::Bool(*v),
            Obj::Int(v) => Value::Int(*v),
            Obj::Float(v) => Value::Float(*v),
            Obj::Str(s) => {
                copy(s.len())?;
                Value::Str(s.clone())
            }
            Obj::Bytes(v) => {
                copy(v.len())?;
                Value::Bytes(v.to_vec())
            }
            Obj::Global(g) => Value::Global(g.clone()),
            Obj::Dtype(d) => Value::Dtype(d.clone()),
            Obj::Array(a) => Value::Array(a.clone()),
            Obj::Unbuilt => Value::Call("numpy._reconstruct (never given its state)".into(), Box::new(Value::None)),
            Obj::Tuple(items) => Value::Tuple(self.values(items, depth, b)?),
            Obj::List(items) => Value::List(self.values(items, depth, b)?),
            Obj::Dict(items) => {
                let mut out = Vec::with_capacity(items.len().min(1 << 16));
                for &(k, v) in items {
                    out.push((self.value(k, depth + 1, b)?, self.value(v, depth + 1, b)?));
                }
                Value::Dict(out)
            }
            Obj::Call(name, args) => Value::Call(name.clone(), Box::new(self.value(*args, depth + 1, b)?)),
        })
    }

    fn values(&self, items: &[Id], depth: usize, b: &mut Budget) -> Result<Vec<Value>, String> {
        items.iter().map(|&i| self.value(i, depth + 1, b)).collect()
    }
}

/// What the tree handed back has used of its bounds.
struct Budget {
    values: usize,
    copied: usize,
}

/// Alternating keys and values as pairs; None for an odd count.
fn pairs(items: Vec<Id>) -> Option<Vec<(Id, Id)>> {
    if items.len() % 2 != 0 {
        return None;
    }
    Some(items.chunks_exact(2).map(|p| (p[0], p[1])).collect())
}
