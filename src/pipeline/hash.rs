//! Content hashing: sha256 as lowercase hex, and the canonical JSON serialisation that
//! cache keys are computed over.
//!
//! Canonical JSON is serde_json's output of a `Value`: object keys are sorted (serde_json's
//! default `Map` is a `BTreeMap`), floats print as the shortest string that round-trips, and
//! there is no whitespace. So equal values always give equal bytes, whatever built them.

use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

/// Lowercase hex of a byte slice (sha2 0.11 digests have no `{:x}`).
pub fn hex(bytes: &[u8]) -> String {
    const HEX: &[u8; 16] = b"0123456789abcdef";
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        s.push(HEX[(b >> 4) as usize] as char);
        s.push(HEX[(b & 15) as usize] as char);
    }
    s
}

/// sha256 of bytes, as hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// sha256 of a file's contents, as hex, streamed.
pub fn sha256_file(path: &Path) -> std::io::Result<(String, u64)> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n_total = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        n_total += n as u64;
        h.update(&buf[..n]);
    }
    Ok((hex(&h.finalize()), n_total))
}

/// sha256 of a data file, remembered under `memo_dir` (one small JSON file per data file) with
/// the file's size, modification and status-change times and inode: an unchanged file is not
/// read again, a changed one (any of the four differ) is re-hashed. Without a memo folder, or
/// where the memo cannot be written, it hashes as [`sha256_file`] does.
pub fn sha256_file_memo(path: &Path, memo_dir: Option<&Path>) -> std::io::Result<(String, u64)> {
    let stamp = |m: &std::fs::Metadata| -> serde_json::Value {
        use std::os::unix::fs::MetadataExt;
        serde_json::json!([m.len(), m.mtime(), m.mtime_nsec(), m.ctime(), m.ctime_nsec(), m.ino()])
    };
    let Some(dir) = memo_dir else { return sha256_file(path) };
    let meta = std::fs::metadata(path)?;
    let abs = std::fs::canonicalize(path)?;
    let memo = dir.join(format!("{}.json", sha256_hex(abs.display().to_string().as_bytes())));
    if let Ok(bytes) = std::fs::read(&memo) {
        if let Ok(v) = serde_json::from_slice::<serde_json::Value>(&bytes) {
            if v["stamp"] == stamp(&meta) && v["path"] == abs.display().to_string() {
                if let Some(h) = v["sha256"].as_str() {
                    return Ok((h.to_string(), meta.len()));
                }
            }
        }
    }
    let (h, n) = sha256_file(path)?;
    // the stamp after reading: a file written while it was read gets re-hashed next time
    let after = std::fs::metadata(path)?;
    if stamp(&after) == stamp(&meta) && std::fs::create_dir_all(dir).is_ok() {
        let v = serde_json::json!({"path": abs.display().to_string(), "stamp": stamp(&meta), "sha256": h});
        let _ = crate::pipeline::store::write_atomic(&memo, &canonical_json(&v));
    }
    Ok((h, n))
}

/// The canonical bytes of a JSON value (sorted keys, no whitespace).
pub fn canonical_json(v: &serde_json::Value) -> Vec<u8> {
    serde_json::to_vec(v).expect("serialising a serde_json::Value cannot fail")
}

/// Flatten a JSON value into `dotted.path -> leaf` pairs, for field-by-field diffs.
pub fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, serde_json::Value)>) {
    match v {
        serde_json::Value::Object(m) if !m.is_empty() => {
            for (k, x) in m {
                let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                flatten(&p, x, out);
            }
        }
        _ => out.push((prefix.to_string(), v.clone())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn known_digest() {
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }
    #[test]
    fn a_remembered_hash_follows_the_file() {
        let d = tempfile::tempdir().unwrap();
        let (f, memo) = (d.path().join("data.csv"), d.path().join("memo"));
        std::fs::write(&f, b"abc").unwrap();
        let first = sha256_file_memo(&f, Some(&memo)).unwrap().0;
        assert_eq!(first, sha256_hex(b"abc"));
        assert_eq!(std::fs::read_dir(&memo).unwrap().count(), 1);
        // remembered: a forged memo with the same stamp is believed (the fast path is real)
        let entry = std::fs::read_dir(&memo).unwrap().next().unwrap().unwrap().path();
        let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&entry).unwrap()).unwrap();
        v["sha256"] = "forged".into();
        std::fs::write(&entry, serde_json::to_vec(&v).unwrap()).unwrap();
        assert_eq!(sha256_file_memo(&f, Some(&memo)).unwrap().0, "forged");
        // a change of the file (same size) is seen and re-hashed
        std::fs::write(&f, b"abd").unwrap();
        assert_eq!(sha256_file_memo(&f, Some(&memo)).unwrap().0, sha256_hex(b"abd"));
    }
    #[test]
    fn canonical_is_key_order_independent() {
        let a: serde_json::Value = serde_json::from_str(r#"{"b":1,"a":[1.5,2]}"#).unwrap();
        let b: serde_json::Value = serde_json::from_str(r#"{ "a":[1.5, 2], "b":1 }"#).unwrap();
        assert_eq!(canonical_json(&a), canonical_json(&b));
    }
}
