//! A stable hash of bytes, the same in every build and on every machine (unlike the
//! standard library's), for names and fingerprints that other processes compare.

/// A short hash of a text (64-bit FNV-1a), written `fnv1a64:` + 16 hex digits: enough to
/// tell that a prompt changed, not meant to resist tampering.
pub fn text_hash(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}
