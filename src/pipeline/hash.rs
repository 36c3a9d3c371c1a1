//! Content hashing: sha256 as lowercase hex, and the canonical JSON serialisation that
//! cache keys are computed over.
//!
//! Canonical JSON is a byte format this module owns ([`canonical_json`]), written by hand so that
//! no upgrade of serde_json (its float printer changed from ryu to zmij within 1.0) or a feature
//! switched on by another crate (`preserve_order`) can change a key. It is the layout serde_json
//! 1.0.157 printed when the cache's keys were first made, so the keys stayed as they were.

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
    // remembered only inside a cache that exists: a read-only command (`list`, `gc -n`)
    // creates no cache folder
    let cache_exists = dir.parent().is_some_and(|c| c.is_dir());
    if stamp(&after) == stamp(&meta) && cache_exists && std::fs::create_dir_all(dir).is_ok() {
        let v = serde_json::json!({"path": abs.display().to_string(), "stamp": stamp(&meta), "sha256": h});
        let _ = super::atomic::write_atomic(&memo, &canonical_json(&v));
    }
    Ok((h, n))
}

/// The canonical bytes of a JSON value: no whitespace; object members sorted by the bytes of
/// their names; strings as UTF-8 with `"` `\\` and the control characters escaped (`\b \f \n
/// \r \t`, others as `\u00XX`); integers in decimal; a float as its shortest round-trip digits
/// `d.ddd` and decimal exponent `e` (Rust core's `{:e}`: Grisu with a Dragon fallback, unchanged
/// since Rust 1.0; it matches serde_json 1.0.157 except on exact 17-digit decimal ties, which
/// occur only for values above about 1e9 with a fractional part, none in any key), laid out positionally for -5 <= e < 16
/// (`0.00123`, `1500.0`: an integral value keeps `.0`) and as `d.ddde-N` / `d.ddde+N`
/// otherwise (`1e-7`, `1.5e+16`). JSON has no NaN or infinity (a `Value` cannot hold one).
pub fn canonical_json(v: &serde_json::Value) -> Vec<u8> {
    let mut out = Vec::with_capacity(256);
    write_canonical(v, &mut out);
    out
}

fn write_canonical(v: &serde_json::Value, out: &mut Vec<u8>) {
    use serde_json::Value;
    match v {
        Value::Null => out.extend_from_slice(b"null"),
        Value::Bool(b) => out.extend_from_slice(if *b { b"true" } else { b"false" }),
        Value::Number(n) => {
            if let Some(i) = n.as_u64() {
                out.extend_from_slice(i.to_string().as_bytes());
            } else if let Some(i) = n.as_i64() {
                out.extend_from_slice(i.to_string().as_bytes());
            } else {
                out.extend_from_slice(canonical_float(n.as_f64().unwrap_or(f64::NAN)).as_bytes());
            }
        }
        Value::String(s) => write_string(s, out),
        Value::Array(a) => {
            out.push(b'[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push(b',');
                }
                write_canonical(x, out);
            }
            out.push(b']');
        }
        Value::Object(m) => {
            let mut members: Vec<(&String, &Value)> = m.iter().collect();
            members.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
            out.push(b'{');
            for (i, (k, x)) in members.into_iter().enumerate() {
                if i > 0 {
                    out.push(b',');
                }
                write_string(k, out);
                out.push(b':');
                write_canonical(x, out);
            }
            out.push(b'}');
        }
    }
}

fn write_string(s: &str, out: &mut Vec<u8>) {
    out.push(b'"');
    for c in s.chars() {
        match c {
            '"' => out.extend_from_slice(b"\\\""),
            '\\' => out.extend_from_slice(b"\\\\"),
            '\u{8}' => out.extend_from_slice(b"\\b"),
            '\u{c}' => out.extend_from_slice(b"\\f"),
            '\n' => out.extend_from_slice(b"\\n"),
            '\r' => out.extend_from_slice(b"\\r"),
            '\t' => out.extend_from_slice(b"\\t"),
            c if (c as u32) < 0x20 => out.extend_from_slice(format!("\\u{:04x}", c as u32).as_bytes()),
            c => {
                let mut b = [0u8; 4];
                out.extend_from_slice(c.encode_utf8(&mut b).as_bytes());
            }
        }
    }
    out.push(b'"');
}

/// A finite float in the canonical layout (see [`canonical_json`]).
pub fn canonical_float(x: f64) -> String {
    let sci = format!("{x:e}"); // shortest round-trip digits: "-1.234e-5"
    let (mantissa, exp) = sci.split_once('e').expect("`{:e}` always writes an exponent");
    let exp: i32 = exp.parse().expect("`{:e}` writes a decimal exponent");
    let (sign, mantissa) = mantissa.strip_prefix('-').map_or(("", mantissa), |m| ("-", m));
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    if !(-5..16).contains(&exp) {
        let tail = if exp < 0 { format!("e{exp}") } else { format!("e+{exp}") };
        return format!("{sign}{mantissa}{tail}");
    }
    let point = exp + 1; // digits before the decimal point
    if point <= 0 {
        format!("{sign}0.{}{digits}", "0".repeat((-point) as usize))
    } else if point as usize >= digits.len() {
        format!("{sign}{digits}{}.0", "0".repeat(point as usize - digits.len()))
    } else {
        let (a, b) = digits.split_at(point as usize);
        format!("{sign}{a}.{b}")
    }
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
    fn canonical_floats_have_the_owned_layout() {
        let cases = [
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (1.0, "1.0"),
            (-2.5, "-2.5"),
            (100.0, "100.0"),
            (0.1 + 0.2, "0.30000000000000004"),
            (1.2e-3, "0.0012"),
            (1e-5, "0.00001"),
            (1.5000000000000002e-5, "0.000015000000000000002"),
            (1e-6, "1e-6"),
            (1.5e-7, "1.5e-7"),
            (1234567.0, "1234567.0"),
            (1.234567e15, "1234567000000000.0"),
            (1e16, "1e+16"),
            (1.234567e16, "1.234567e+16"),
            (5e-324, "5e-324"),
            (f64::MAX, "1.7976931348623157e+308"),
            // an exact decimal tie at 17 digits: core's flt2dec rounds it up (zmij, which
            // serde_json uses now, writes ...562): pinned, so a change of std's digits shows here
            (3766170841.4101563, "3766170841.4101563"),
        ];
        for (x, want) in cases {
            assert_eq!(canonical_float(x), want, "{x:e}");
            assert_eq!(canonical_float(want.parse().unwrap()).parse::<f64>().unwrap().to_bits(), x.to_bits());
        }
    }
    #[test]
    fn canonical_bytes_of_a_key_preimage() {
        let v = serde_json::json!({"z": [1, -2, 2.5e-6], "a": {"s": "q\"\\\n\u{1}é", "t": true, "n": null}});
        assert_eq!(
            String::from_utf8(canonical_json(&v)).unwrap(),
            r#"{"a":{"n":null,"s":"q\"\\\n\u0001é","t":true},"z":[1,-2,2.5e-6]}"#
        );
    }
    #[test]
    fn canonical_is_key_order_independent() {
        let a: serde_json::Value = serde_json::from_str(r#"{"b":1,"a":[1.5,2]}"#).unwrap();
        let b: serde_json::Value = serde_json::from_str(r#"{ "a":[1.5, 2], "b":1 }"#).unwrap();
        assert_eq!(canonical_json(&a), canonical_json(&b));
    }
}
