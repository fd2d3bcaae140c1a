//! The CRC-32 a checkpoint records of itself, so that a damaged file (a flipped bit in a
//! weight still reads as a weight) is refused instead of loaded.
//!
//! The checksum is the last entry, `"checksum": "8 hex digits"`, of a JSON object the
//! checkpoint holds (a training checkpoint's header, a policy's description); it covers the
//! checkpoint's other bytes and that object as written without the entry, so [`unsealed`]
//! gives back exactly the text it was computed over.
//!
//! Rationale: CRC-32 by the `crc32fast` crate, already in the dependency tree (through `png`):
//! it detects every burst of up to 32 flipped bits and runs at gigabytes a second, and a
//! checkpoint guards against damage, not against forgery (which would need a keyed or
//! cryptographic hash such as `sha2`).

/// The entry's key.
pub const KEY: &str = "checksum";

/// The CRC-32 of `parts` in order, as the entry records it.
pub fn crc32<'a>(parts: impl IntoIterator<Item = &'a [u8]>) -> String {
    let mut hasher = crc32fast::Hasher::new();
    for part in parts {
        hasher.update(part);
    }
    format!("{:08x}", hasher.finalize())
}

/// `json` without its last entry `checksum` of value `checksum`, as serde_json wrote the object
/// without it (compact or pretty); `None` if that entry is not its last.
pub fn unsealed(json: &str, checksum: &str) -> Option<String> {
    let compact = (format!(",\"{KEY}\":\"{checksum}\""), "}");
    let pretty = (format!(",\n  \"{KEY}\": \"{checksum}\""), "\n}");
    [compact, pretty].into_iter().find_map(|(entry, end)| {
        let head = json.strip_suffix(end)?.strip_suffix(entry.as_str())?;
        Some(format!("{head}{end}"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Serialize)]
    struct Object {
        a: u32,
        inner: [u8; 2],
        #[serde(skip_serializing_if = "Option::is_none")]
        checksum: Option<String>,
    }

    /// Both ways serde_json writes an object give back the text without the entry; an entry
    /// elsewhere or of another value gives nothing.
    #[test]
    fn the_entry_comes_off_as_it_went_on() {
        let plain = Object {
            a: 7,
            inner: [1, 2],
            checksum: None,
        };
        let sealed = Object {
            checksum: Some(crc32([&b"data"[..]])),
            ..plain
        };
        let c = sealed.checksum.clone().unwrap();
        let write = [serde_json::to_string, serde_json::to_string_pretty];
        for write in write {
            let (without, with) = (write(&plain).unwrap(), write(&sealed).unwrap());
            assert_eq!(unsealed(&with, &c), Some(without.clone()), "{with}");
            assert_eq!(unsealed(&with, "00000000"), None);
            assert_eq!(unsealed(&without, &c), None);
        }
        assert_eq!(crc32([&b"123456789"[..]]), "cbf43926");
        assert_eq!(crc32([&b"1234"[..], &b"56789"[..]]), "cbf43926");
    }
}
