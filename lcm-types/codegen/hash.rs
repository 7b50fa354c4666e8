//! LCM type fingerprints, computed exactly as lcm-gen computes them.
//!
//! lcm-gen (`lcmgen.c: lcm_struct_hash`) folds each member's name, its type name when it is a
//! primitive, its number of dimensions and each dimension's mode and size text into a base
//! hash; the generated code then adds the fingerprints of nested struct types (0 for a type
//! already on the recursion path) and rotates left by one bit.

use super::ast::{Dimension, MemberType, Struct, TypeName};

/// One step of lcm-gen's hash: `v = ((v << 8) ^ (v >> 55)) + c` on a *signed* 64-bit value
/// (arithmetic right shift) with `c` a signed char.
fn hash_update(v: i64, c: i8) -> i64 {
    (v.wrapping_shl(8) ^ (v >> 55)).wrapping_add(i64::from(c))
}

/// Hashes a string as lcm-gen does: its length (as a signed char), then each byte.
fn hash_string(mut v: i64, s: &str) -> i64 {
    v = hash_update(v, s.len() as u8 as i8);
    for b in s.bytes() {
        v = hash_update(v, b as i8);
    }
    v
}

/// The base hash of one struct (what lcm-gen writes as the constant in generated code).
/// The struct's name, its package and its constants do not enter it.
pub fn base_hash(s: &Struct) -> u64 {
    let mut v: i64 = 0x1234_5678;
    for m in &s.members {
        v = hash_string(v, &m.name);
        if let MemberType::Primitive(p) = m.ty {
            v = hash_string(v, p.lcm_name());
        }
        v = hash_update(v, m.dims.len() as u8 as i8);
        for d in &m.dims {
            match d {
                Dimension::Const { text, .. } => {
                    v = hash_update(v, 0);
                    v = hash_string(v, text);
                }
                Dimension::Var(name) => {
                    v = hash_update(v, 1);
                    v = hash_string(v, name);
                }
            }
        }
    }
    v as u64
}

/// The fingerprint of `name`: the first 8 bytes (big-endian) of every top-level message.
/// `all` must hold every struct `name` refers to, directly or not.
pub fn fingerprint(all: &[Struct], name: &TypeName) -> u64 {
    recursive_hash(all, name, &mut Vec::new())
}

fn recursive_hash(all: &[Struct], name: &TypeName, parents: &mut Vec<TypeName>) -> u64 {
    if parents.contains(name) {
        return 0;
    }
    let Some(s) = all.iter().find(|s| &s.name == name) else {
        return 0;
    };
    parents.push(name.clone());
    let mut h = base_hash(s);
    for m in &s.members {
        if let MemberType::Struct(t) = &m.ty {
            h = h.wrapping_add(recursive_hash(all, t, parents));
        }
    }
    parents.pop();
    h.rotate_left(1)
}
