use super::*;
use std::sync::Arc;

/// `pickle.dumps({'a': 1, 'b': [1.5, None, True], 'c': (b'xy', 'é')}, protocol=2)` as
/// Python 3.11 writes it.
const SMALL: &[u8] = b"\x80\x02}q\x00(X\x01\x00\x00\x00aq\x01K\x01X\x01\x00\x00\x00bq\x02]q\x03(G?\xf8\x00\x00\x00\x00\x00\x00N\x88eX\x01\x00\x00\x00cq\x04c_codecs\nencode\nq\x05X\x02\x00\x00\x00xyq\x06X\x06\x00\x00\x00latin1q\x07\x86q\x08Rq\tX\x02\x00\x00\x00\xc3\xa9q\n\x86q\x0bu.";

#[test]
fn a_protocol_2_pickle_of_plain_values_reads_back() {
    let v = load(SMALL).unwrap();
    let Value::Dict(d) = v else { panic!("{v:?}") };
    assert_eq!(d[0], (Value::Str("a".into()), Value::Int(1)));
    assert_eq!(d[1].1, Value::List(vec![Value::Float(1.5), Value::None, Value::Bool(true)]));
    // Protocol 2 writes bytes as a call of _codecs.encode: read as the bytes it makes.
    let Value::Tuple(t) = &d[2].1 else { panic!() };
    assert_eq!(t[0], Value::Bytes(b"xy".to_vec()));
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
    let a = NdArray::new(vec![3], Dtype::parse("<i2").unwrap(), Arc::new(vec![1, 0, 0xff, 0xff, 0, 0x80])).unwrap();
    assert_eq!(a.to_f64().unwrap(), vec![1.0, -1.0, -32768.0]);
}

/// The error text of loading `b`, which must fail.
fn refused(b: &[u8]) -> String {
    load(b).expect_err("a hostile pickle must be refused").to_string()
}

#[test]
fn a_million_nested_tuples_are_refused_by_depth_not_by_the_stack() {
    // PROTO 4, EMPTY_LIST, then 1,000,000 x TUPLE1: each tuple holds the last.
    let mut b = b"\x80\x04]".to_vec();
    b.extend(std::iter::repeat_n(0x85u8, 1_000_000));
    b.push(b'.');
    let e = refused(&b);
    assert!(e.contains(&format!("nest more than {MAX_DEPTH} deep")), "{e}");
    assert!(e.starts_with("at byte 1000003:"), "{e}");
}

#[test]
fn dicts_nested_200000_deep_and_500000_marks_are_refused_by_depth() {
    // 200,000 x (EMPTY_DICT, BININT1 0), then 200,000 x SETITEM: each dict holds the next.
    let mut b = b"\x80\x04".to_vec();
    for _ in 0..200_000 {
        b.extend(b"}K\x00");
    }
    b.extend(b"}");
    b.extend(std::iter::repeat_n(b's', 200_000));
    b.push(b'.');
    assert!(refused(&b).contains("nest more than"), "{}", refused(&b));
    // 500,000 MARKs, then 500,000 TUPLEs: tuples in tuples.
    let mut b = b"\x80\x04".to_vec();
    b.extend(std::iter::repeat_n(b'(', 500_000));
    b.extend(std::iter::repeat_n(b't', 500_000));
    b.push(b'.');
    assert!(refused(&b).contains("nest more than"), "{}", refused(&b));
}

#[test]
fn a_memoised_tuple_paired_with_itself_forty_times_is_refused_not_grown() {
    // `h\x00h\x00\x86q\x00` 40 times: 2^40 leaves if memo values were copied or expanded.
    let mut b = b"\x80\x04)q\x00".to_vec();
    for _ in 0..40 {
        b.extend(b"h\x00h\x00\x86q\x00");
    }
    b.push(b'.');
    assert_eq!(b.len(), 286);
    let e = refused(&b);
    assert!(e.contains(&format!("more than {MAX_VALUES} values")), "{e}");
    // Shared a few times, it reads, each reference the same value.
    let mut b = b"\x80\x04)q\x00".to_vec();
    for _ in 0..3 {
        b.extend(b"h\x00h\x00\x86q\x00");
    }
    b.push(b'.');
    let Value::Tuple(t) = load(&b[..]).unwrap() else { panic!() };
    assert_eq!(t[0], t[1]);
}

#[test]
fn an_object_filled_in_after_it_is_memoised_is_the_same_object_at_every_reference() {
    // pickle.dumps(d, protocol=2) with d = {'H': {0: {'sem_map': a, 'origin': o,
    // 'floor_height': 0.25}, 1: {'sem_map': a, 'origin': o}}}, a = np.uint8 array
    // [[[0, 1], [1, 0]]] and o = [-120.0, 350.0], as NumPy 2.4 on Python 3.11 writes it:
    // floor 1 refers to memo 14 and 29, the arrays as they were *before* their BUILD, and
    // every byte string is `_codecs.encode(text, 'latin1')`.
    let b = b"\x80\x02}q\x00X\x01\x00\x00\x00Hq\x01}q\x02(K\x00}q\x03(X\x07\x00\x00\x00sem_mapq\x04cnumpy._core.multiarray\n_reconstruct\nq\x05cnumpy\nndarray\nq\x06K\x00\x85q\x07c_codecs\nencode\nq\x08X\x01\x00\x00\x00bq\tX\x06\x00\x00\x00latin1q\n\x86q\x0bRq\x0c\x87q\rRq\x0e(K\x01K\x01K\x02K\x02\x87q\x0fcnumpy\ndtype\nq\x10X\x02\x00\x00\x00u1q\x11\x89\x88\x87q\x12Rq\x13(K\x03X\x01\x00\x00\x00|q\x14NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tq\x15b\x89h\x08X\x04\x00\x00\x00\x00\x01\x01\x00q\x16h\n\x86q\x17Rq\x18tq\x19bX\x06\x00\x00\x00originq\x1ah\x05h\x06K\x00\x85q\x1bh\x0c\x87q\x1cRq\x1d(K\x01K\x02\x85q\x1eh\x10X\x02\x00\x00\x00f8q\x1f\x89\x88\x87q Rq!(K\x03X\x01\x00\x00\x00<q\"NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tq#b\x89h\x08X\x12\x00\x00\x00\x00\x00\x00\x00\x00\x00^\xc3\x80\x00\x00\x00\x00\x00\xc3\xa0u@q$h\n\x86q%Rq&tq'bX\x0c\x00\x00\x00floor_heightq(G?\xd0\x00\x00\x00\x00\x00\x00uK\x01}q)(h\x04h\x0eh\x1ah\x1duus.";
    let Value::Dict(top) = load(&b[..]).unwrap() else { panic!() };
    let Value::Dict(floors) = &top[0].1 else { panic!() };
    assert_eq!(floors.len(), 2);
    let field = |f: usize, k: usize| -> NdArray {
        let Value::Dict(d) = &floors[f].1 else { panic!() };
        let Value::Array(a) = &d[k].1 else { panic!("floor {f} field {k}: {:?}", d[k].1) };
        a.clone()
    };
    for f in 0..2 {
        let m = field(f, 0);
        assert_eq!((m.shape.clone(), m.dtype.kind, m.dtype.size), (vec![1, 2, 2], 'u', 1), "floor {f}");
        assert_eq!(m.to_f64().unwrap(), vec![0.0, 1.0, 1.0, 0.0]);
        assert_eq!(field(f, 1).to_f64().unwrap(), vec![-120.0, 350.0], "floor {f}");
    }
    // The second floor's array is the first's bytes, not a copy.
    assert!(Arc::ptr_eq(&field(0, 0).data, &field(1, 0).data));
}

#[test]
fn protocol_5_bytearrays_read_and_out_of_band_buffers_are_named() {
    // pickle.dumps(bytearray(b'ab'), protocol=5)
    let b = b"\x80\x05\x95\r\x00\x00\x00\x00\x00\x00\x00\x96\x02\x00\x00\x00\x00\x00\x00\x00ab\x94.";
    assert_eq!(load(&b[..]).unwrap(), Value::Bytes(b"ab".to_vec()));
    let e = refused(b"\x80\x05\x97.");
    assert!(e.contains("out-of-band buffer"), "{e}");
}

#[test]
fn bytes_after_the_stop_and_lengths_past_the_stream_are_errors_without_allocating() {
    let e = refused(b"\x80\x04K\x01.garbage");
    assert_eq!(e, "at byte 5: more data follows the pickle's end (STOP)");
    // BINBYTES8 claiming 3.75 GiB with four bytes behind it: an error, not an allocation.
    let mut b = b"\x80\x04\x8e".to_vec();
    b.extend((15u64 << 28).to_le_bytes());
    b.extend(b"abcd");
    let e = refused(&b);
    assert!(e.contains("the stream ends inside a 4026531840-byte item"), "{e}");
    // An int key and a float key stay two keys; a tuple names nothing.
    assert_eq!(Value::Float(0.0).key_text().as_deref(), Some("0.0"));
    assert_eq!(Value::Float(1.0).key_text().as_deref(), Some("1.0"));
    assert_eq!(Value::Int(0).key_text().as_deref(), Some("0"));
    assert_eq!(Value::Tuple(vec![]).key_text(), None);
}
