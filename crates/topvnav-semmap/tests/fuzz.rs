//! The pickle and `.npz` readers under generated input: trees of values encoded with their
//! sharing (memo references) read back as written; any cut or change of a valid stream,
//! and streams of random opcodes that nest, mark and share without end, give a value or an
//! error, never a panic, an abort or an allocation the input only claims. The case counts
//! keep the whole file within a few seconds in CI.

use proptest::prelude::*;
use std::io::Write;
use topvnav_semmap::npz::{npy_bytes, read_npz};
use topvnav_semmap::pickle::{load, Value};

/// A value tree of ints, strs, bytes, lists, tuples and str-keyed dicts, `depth` deep at most.
fn tree() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        any::<i32>().prop_map(|i| Value::Int(i64::from(i))),
        "[a-z]{0,8}".prop_map(Value::Str),
        proptest::collection::vec(any::<u8>(), 0..8).prop_map(Value::Bytes),
        Just(Value::None),
        any::<bool>().prop_map(Value::Bool),
    ];
    leaf.prop_recursive(5, 64, 6, |inner| {
        prop_oneof![
            proptest::collection::vec(inner.clone(), 0..6).prop_map(Value::List),
            proptest::collection::vec(inner.clone(), 0..4).prop_map(Value::Tuple),
            proptest::collection::vec(("[a-z]{1,4}", inner), 0..5)
                .prop_map(|kv| Value::Dict(kv.into_iter().map(|(k, v)| (Value::Str(k), v)).collect())),
        ]
    })
}

/// A protocol-4 encoder of [`tree`]'s values as Python writes them: every container
/// memoised as it is opened; a value equal to one already written whole is written as a
/// memo reference when `share` says so (Python shares by identity; equal is enough here).
struct Encoder {
    out: Vec<u8>,
    done: Vec<(Value, u32)>,
    memo: u32,
    share: bool,
}

impl Encoder {
    fn memoize(&mut self) -> u32 {
        self.out.push(0x94);
        self.memo += 1;
        self.memo - 1
    }

    fn value(&mut self, v: &Value) {
        if self.share {
            if let Some((_, m)) = self.done.iter().find(|(d, _)| d == v) {
                let m = *m;
                self.out.push(b'j');
                self.out.extend(m.to_le_bytes());
                return;
            }
        }
        let at = match v {
            Value::None => {
                self.out.push(b'N');
                return;
            }
            Value::Bool(b) => {
                self.out.push(if *b { 0x88 } else { 0x89 });
                return;
            }
            Value::Int(i) => {
                self.out.push(b'J');
                self.out.extend((*i as i32).to_le_bytes());
                return;
            }
            Value::Str(s) => {
                self.out.push(0x8c);
                self.out.push(s.len() as u8);
                self.out.extend(s.as_bytes());
                self.memoize()
            }
            Value::Bytes(b) => {
                self.out.push(b'C');
                self.out.push(b.len() as u8);
                self.out.extend(b);
                self.memoize()
            }
            Value::List(items) => {
                self.out.push(b']');
                let m = self.memoize();
                if !items.is_empty() {
                    self.out.push(b'(');
                    for i in items {
                        self.value(i);
                    }
                    self.out.push(b'e');
                }
                m
            }
            Value::Tuple(items) => {
                self.out.push(b'(');
                for i in items {
                    self.value(i);
                }
                self.out.push(b't');
                self.memoize()
            }
            Value::Dict(kv) => {
                self.out.push(b'}');
                let m = self.memoize();
                if !kv.is_empty() {
                    self.out.push(b'(');
                    for (k, v) in kv {
                        self.value(k);
                        self.value(v);
                    }
                    self.out.push(b'u');
                }
                m
            }
            _ => unreachable!("not generated"),
        };
        self.done.push((v.clone(), at));
    }
}

fn encode(v: &Value, share: bool) -> Vec<u8> {
    let mut e = Encoder { out: b"\x80\x04".to_vec(), done: Vec::new(), memo: 0, share };
    e.value(v);
    e.out.push(b'.');
    e.out
}

/// Opcodes that build, nest, mark and share, with their arguments.
fn opcode() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        Just(b"(".to_vec()),
        Just(b"t".to_vec()),
        Just(b"l".to_vec()),
        Just(b"d".to_vec()),
        Just(b"]".to_vec()),
        Just(b"}".to_vec()),
        Just(b")".to_vec()),
        Just(b"a".to_vec()),
        Just(b"e".to_vec()),
        Just(b"s".to_vec()),
        Just(b"u".to_vec()),
        Just(b"N".to_vec()),
        Just(b"R".to_vec()),
        Just(b"b".to_vec()),
        Just(b"0".to_vec()),
        Just(b"2".to_vec()),
        Just(vec![0x94]),
        (0x85u8..=0x87).prop_map(|o| vec![o]),
        any::<u8>().prop_map(|k| vec![b'K', k]),
        (0u8..8).prop_map(|m| vec![b'h', m]),
        (0u8..8).prop_map(|m| vec![b'q', m]),
        any::<u32>().prop_map(|n| {
            let mut v = vec![0x8e];
            v.extend(u64::from(n).to_le_bytes());
            v
        }),
        Just(b"cnumpy.core.multiarray\n_reconstruct\n".to_vec()),
        Just(b"cnumpy\ndtype\n".to_vec()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn a_tree_written_with_or_without_sharing_reads_back(v in tree(), share in any::<bool>()) {
        prop_assert_eq!(load(&encode(&v, share)[..]).unwrap(), v);
    }

    #[test]
    fn any_cut_or_change_of_a_valid_stream_is_a_value_or_an_error(
        v in tree(),
        cut in any::<prop::sample::Index>(),
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..4),
    ) {
        let mut b = encode(&v, true);
        for (i, x) in flips {
            let i = i.index(b.len());
            b[i] ^= x;
        }
        let n = cut.index(b.len() + 1);
        let _ = load(&b[..n]);
        let _ = load(&b[..]);
    }

    #[test]
    fn random_opcodes_that_nest_mark_and_share_end_in_a_value_or_an_error(
        ops in proptest::collection::vec(opcode(), 0..400),
        repeat in 1usize..2000,
    ) {
        let mut b = b"\x80\x04".to_vec();
        for _ in 0..repeat.min(4000 / (ops.len() + 1)).max(1) {
            for o in &ops {
                b.extend(o);
            }
        }
        b.push(b'.');
        let _ = load(&b[..]);
    }

    #[test]
    fn npz_archives_with_any_header_and_any_data_length_are_read_or_refused(
        descr in prop_oneof![Just("|u1".to_string()), Just("<f8".to_string()), Just(">i4".to_string()), Just("<U3".to_string()), Just("<c16".to_string()), "[<>|][a-zU][0-9]{1,9}"],
        shape in proptest::collection::vec(prop_oneof![0usize..5, Just(usize::MAX / 3), Just(1 << 40), 1usize..100_000], 0..4),
        data_len in 0usize..300,
        cut in any::<prop::sample::Index>(),
    ) {
        let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let npy = npy_bytes(&descr, &shape, &vec![1u8; data_len]);
        let n = cut.index(npy.len() + 1);
        z.start_file("sem_map.npy", zip::write::SimpleFileOptions::default()).unwrap();
        z.write_all(&npy[..n]).unwrap();
        let bytes = z.finish().unwrap().into_inner();
        let check = |_: &str, _: &[usize], _: &topvnav_semmap::pickle::Dtype| Ok(());
        let _ = read_npz(std::io::Cursor::new(bytes), std::path::Path::new("fuzz.npz"), &["sem_map"], &check);
    }
}
