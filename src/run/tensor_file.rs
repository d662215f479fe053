//! Tensor files: the safetensors format, written and read here. Checkpoints and the motor
//! primitive module both store their tensors this way (the `safetensors` crate's dependencies would
//! bring a `-sys` crate): an 8-byte little-endian header length `N`, a JSON header of `N` bytes
//! `{name: {"dtype", "shape", "data_offsets": [begin, end]}, "__metadata__": {str: str}}`, then
//! the raw little-endian tensor bytes, offsets relative to the end of the header. Only F32 tensors.
//!
//! Reading checks everything a damaged file can get wrong: lengths, JSON, dtypes, shapes against
//! byte ranges, ranges inside the data and tiling it without gaps or overlaps; each tensor's CRC-32
//! (written into the metadata as `crc32:<name>`, so a flipped byte anywhere in the data is found);
//! and that every value is finite (no checkpoint or module of ours holds a NaN or an infinity).

use std::collections::BTreeMap;
use std::io::{self, Write};

use serde_json::{Map, Value, json};

use thiserror::Error;

/// What a damaged tensor file can get wrong; the caller adds which file it was.
#[derive(Debug, Error, PartialEq)]
pub enum TensorFileError {
    #[error("tensor file is truncated: {0}")]
    Truncated(String),
    #[error("tensor file is malformed: {0}")]
    Malformed(String),
    #[error("tensor {tensor} fails its checksum (stored {stored}, data {found}): the file is damaged")]
    Checksum { tensor: String, stored: String, found: String },
    #[error("tensor {tensor} holds {value} at index {index}: a damaged or diverged file")]
    NonFinite { tensor: String, index: usize, value: f32 },
}

/// The metadata key of a tensor's checksum, and the marker that a file carries them.
const CRC_PREFIX: &str = "crc32:";
const CRC_MARKER: &str = "checksums";

/// CRC-32 (IEEE 802.3, as zlib), by table.
pub(crate) fn crc32(bytes: impl Iterator<Item = u8>) -> u32 {
    const TABLE: [u32; 256] = {
        let mut table = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
                k += 1;
            }
            table[i] = c;
            i += 1;
        }
        table
    };
    !bytes.fold(!0u32, |c, b| TABLE[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8))
}

fn crc_of(data: &[f32]) -> String {
    format!("{:08x}", crc32(data.iter().flat_map(|v| v.to_le_bytes())))
}

/// Headers beyond this are refused before allocating (a corrupt length field).
const MAX_HEADER: u64 = 100 << 20;

/// One tensor to write: name, shape, values (row-major, `shape` product long).
pub struct TensorRef<'a> {
    pub name: String,
    pub shape: Vec<usize>,
    pub data: &'a [f32],
}

/// A tensor read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Tensor {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

/// Writes tensors and string metadata in the safetensors format to `w`, streaming the values.
pub fn write(w: &mut impl Write, tensors: &[TensorRef<'_>], metadata: &BTreeMap<String, String>) -> io::Result<()> {
    let mut header = Map::new();
    let mut metadata = metadata.clone();
    metadata.insert(CRC_MARKER.into(), "crc32".into());
    for t in tensors {
        metadata.insert(format!("{CRC_PREFIX}{}", t.name), crc_of(t.data));
    }
    header.insert("__metadata__".into(), json!(metadata));
    let mut at = 0usize;
    for t in tensors {
        debug_assert_eq!(t.shape.iter().product::<usize>(), t.data.len(), "{}", t.name);
        let end = at + 4 * t.data.len();
        header.insert(t.name.clone(), json!({"dtype": "F32", "shape": t.shape, "data_offsets": [at, end]}));
        at = end;
    }
    let mut head = serde_json::to_vec(&Value::Object(header)).expect("JSON of strings and numbers");
    // Pad with spaces so the data starts 8-byte aligned, as the reference writer does.
    while !(8 + head.len()).is_multiple_of(8) {
        head.push(b' ');
    }
    w.write_all(&(head.len() as u64).to_le_bytes())?;
    w.write_all(&head)?;
    let mut chunk = Vec::with_capacity(1 << 16);
    for t in tensors {
        for block in t.data.chunks(1 << 14) {
            chunk.clear();
            chunk.extend(block.iter().flat_map(|v| v.to_le_bytes()));
            w.write_all(&chunk)?;
        }
    }
    Ok(())
}

/// The safetensors bytes of `tensors` in memory.
#[cfg(test)]
pub fn encode(tensors: &[TensorRef<'_>], metadata: &BTreeMap<String, String>) -> Vec<u8> {
    let mut out = Vec::new();
    write(&mut out, tensors, metadata).expect("writing to memory");
    out
}

/// A decoded file: tensors by name, and the metadata.
pub type Decoded = (BTreeMap<String, Tensor>, BTreeMap<String, String>);

/// Decodes safetensors bytes into tensors by name and the metadata.
pub fn decode(bytes: &[u8]) -> Result<Decoded, TensorFileError> {
    let bad = |why: String| TensorFileError::Malformed(why);
    if bytes.len() < 8 {
        return Err(TensorFileError::Truncated(format!(
            "{} bytes, shorter than the 8-byte header length",
            bytes.len()
        )));
    }
    let n = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes"));
    if n > MAX_HEADER {
        return Err(bad(format!("header length {n} is implausible")));
    }
    let n = n as usize;
    if bytes.len() < 8 + n {
        return Err(TensorFileError::Truncated(format!("header needs {n} bytes, file has {}", bytes.len() - 8)));
    }
    let header: Map<String, Value> =
        serde_json::from_slice(&bytes[8..8 + n]).map_err(|e| bad(format!("header JSON: {e}")))?;
    let data = &bytes[8 + n..];
    let mut metadata = BTreeMap::new();
    // (begin, end, name, shape) of every tensor, checked to tile the data section before any is
    // copied: a hostile header naming one large range many times must not allocate many copies.
    let mut entries = Vec::new();
    for (name, entry) in &header {
        if name == "__metadata__" {
            let m = entry.as_object().ok_or_else(|| bad("__metadata__ is not an object".into()))?;
            for (k, v) in m {
                let v = v.as_str().ok_or_else(|| bad(format!("metadata {k} is not a string")))?;
                metadata.insert(k.clone(), v.to_string());
            }
            continue;
        }
        let field = |key: &str| entry.get(key).ok_or_else(|| bad(format!("tensor {name}: no {key}")));
        let dtype = field("dtype")?.as_str().unwrap_or("?");
        if dtype != "F32" {
            return Err(bad(format!("tensor {name}: dtype {dtype}, only F32 is supported")));
        }
        let as_usizes = |v: &Value, what: &str| -> Result<Vec<usize>, TensorFileError> {
            v.as_array()
                .and_then(|a| a.iter().map(|x| x.as_u64().map(|x| x as usize)).collect::<Option<Vec<_>>>())
                .ok_or_else(|| bad(format!("tensor {name}: {what} is not a list of integers")))
        };
        let shape = as_usizes(field("shape")?, "shape")?;
        let offsets = as_usizes(field("data_offsets")?, "data_offsets")?;
        let [begin, end] = offsets[..] else {
            return Err(bad(format!("tensor {name}: data_offsets needs two entries")));
        };
        let count = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
        if begin > end || count.and_then(|c| c.checked_mul(4)) != Some(end - begin) {
            return Err(bad(format!("tensor {name}: shape {shape:?} does not match bytes {begin}..{end}")));
        }
        if end > data.len() {
            return Err(TensorFileError::Truncated(format!(
                "tensor {name} ends at byte {end}, data has {}",
                data.len()
            )));
        }
        entries.push((begin, end, name.clone(), shape));
    }
    entries.sort();
    let mut at = 0;
    for (begin, end, name, _) in &entries {
        if *begin != at {
            return Err(bad(format!("tensor {name} starts at {begin}, expected {at} (gap or overlap)")));
        }
        at = *end;
    }
    if at != data.len() {
        return Err(bad(format!("{} trailing bytes after the last tensor", data.len() - at)));
    }
    let tensors: BTreeMap<String, Tensor> = entries
        .into_iter()
        .map(|(begin, end, name, shape)| {
            let values =
                data[begin..end].chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes"))).collect();
            (name, Tensor { shape, data: values })
        })
        .collect();
    // Files of this version carry a checksum per tensor; older ones (no marker) are read as they are.
    let checked = metadata.contains_key(CRC_MARKER);
    for (name, t) in &tensors {
        match metadata.get(&format!("{CRC_PREFIX}{name}")) {
            Some(stored) => {
                let found = crc_of(&t.data);
                if *stored != found {
                    return Err(TensorFileError::Checksum { tensor: name.clone(), stored: stored.clone(), found });
                }
            }
            None if checked => return Err(bad(format!("tensor {name} has no checksum"))),
            None => {}
        }
        if let Some((index, &value)) = t.data.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(TensorFileError::NonFinite { tensor: name.clone(), index, value });
        }
    }
    metadata.retain(|k, _| !k.starts_with(CRC_PREFIX) && k != CRC_MARKER);
    Ok((tensors, metadata))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_bits_and_metadata() {
        let a = [1.5f32, -0.0, f32::MIN_POSITIVE, 3.0e38];
        let b = [7.0f32];
        let meta = BTreeMap::from([("step".to_string(), "42".to_string())]);
        let bytes = encode(
            &[
                TensorRef { name: "a".into(), shape: vec![2, 2], data: &a },
                TensorRef { name: "b".into(), shape: vec![1], data: &b },
            ],
            &meta,
        );
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        assert_eq!((8 + n) % 8, 0);
        let (t, m) = decode(&bytes).unwrap();
        assert_eq!(m, meta);
        assert_eq!(t["a"].shape, vec![2, 2]);
        assert!(t["a"].data.iter().zip(&a).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_eq!(t["b"].data, vec![7.0]);
    }

    #[test]
    fn crc32_is_zlibs() {
        // The check value of CRC-32/ISO-HDLC.
        assert_eq!(crc32(b"123456789".iter().copied()), 0xCBF4_3926);
    }

    #[test]
    fn a_flipped_byte_or_a_nan_is_an_error_naming_the_tensor() {
        let d = [1.0f32, 2.0, 3.0];
        let good = encode(&[TensorRef { name: "w".into(), shape: vec![3], data: &d }], &BTreeMap::new());
        let mut flipped = good.clone();
        let last = flipped.len() - 2;
        flipped[last] ^= 0x01;
        let err = decode(&flipped).unwrap_err();
        assert!(matches!(&err, TensorFileError::Checksum { tensor, .. } if tensor == "w"), "{err}");
        let nan = [1.0f32, f32::NAN, 3.0];
        let bytes = encode(&[TensorRef { name: "w".into(), shape: vec![3], data: &nan }], &BTreeMap::new());
        let err = decode(&bytes).unwrap_err();
        assert!(matches!(&err, TensorFileError::NonFinite { tensor, index: 1, .. } if tensor == "w"), "{err}");
    }

    #[test]
    fn a_header_naming_one_range_many_times_is_refused_as_an_overlap() {
        // Many tensors over the same bytes: refused on the header alone, before any is copied.
        let data_len = 4 * 1024;
        let entries: Vec<String> = (0..1000)
            .map(|i| format!("\"t{i}\":{{\"dtype\":\"F32\",\"shape\":[1024],\"data_offsets\":[0,{data_len}]}}"))
            .collect();
        let header = format!("{{{}}}", entries.join(","));
        let mut bytes = (header.len() as u64).to_le_bytes().to_vec();
        bytes.extend_from_slice(header.as_bytes());
        bytes.resize(bytes.len() + data_len, 0);
        let err = decode(&bytes).unwrap_err();
        assert!(matches!(&err, TensorFileError::Malformed(why) if why.contains("overlap")), "{err}");
    }

    #[test]
    fn damage_is_reported() {
        let d = [1.0f32, 2.0];
        let bytes = encode(&[TensorRef { name: "a".into(), shape: vec![2], data: &d }], &BTreeMap::new());
        assert!(matches!(decode(&bytes[..bytes.len() - 1]), Err(TensorFileError::Truncated(_))));
        assert!(matches!(decode(&bytes[..4]), Err(TensorFileError::Truncated(_))));
        let mut junk = bytes.clone();
        junk[9] = b'#';
        assert!(matches!(decode(&junk), Err(TensorFileError::Malformed(_))));
        let mut long = bytes.clone();
        long.push(0);
        assert!(matches!(decode(&long), Err(TensorFileError::Malformed(_))));
    }
}
