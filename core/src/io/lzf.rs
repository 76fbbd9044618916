//! LZF (liblzf) compression as used by PCD `binary_compressed`.
//!
//! The decoder never writes past the declared output size and rejects back references before the
//! start of the output, so corrupt or hostile input yields an error, never a panic.

/// Largest back-reference distance LZF can encode.
const MAX_OFFSET: usize = 1 << 13;
/// Longest literal run.
const MAX_LITERAL: usize = 32;
/// Longest match: 2 + 7 + 255.
const MAX_MATCH: usize = 264;
const HASH_BITS: u32 = 14;

/// Decompresses `input` into exactly `expected_len` bytes.
pub fn decompress(input: &[u8], expected_len: usize) -> Result<Vec<u8>, String> {
    let mut out: Vec<u8> = Vec::with_capacity(expected_len);
    let mut i = 0usize;
    while i < input.len() {
        let ctrl = usize::from(input[i]);
        i += 1;
        if ctrl < 32 {
            let len = ctrl + 1;
            let Some(lit) = input.get(i..i + len) else {
                return Err(format!(
                    "literal run of {len} bytes at offset {} passes the end",
                    i - 1
                ));
            };
            if out.len() + len > expected_len {
                return Err(format!("output exceeds the declared {expected_len} bytes"));
            }
            out.extend_from_slice(lit);
            i += len;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                let Some(&extra) = input.get(i) else {
                    return Err("back reference cut short at the end of the data".into());
                };
                len += usize::from(extra);
                i += 1;
            }
            len += 2;
            let Some(&low) = input.get(i) else {
                return Err("back reference cut short at the end of the data".into());
            };
            i += 1;
            let offset = ((ctrl & 0x1f) << 8) + usize::from(low) + 1;
            if offset > out.len() {
                return Err(format!(
                    "back reference {offset} bytes before output position {}",
                    out.len()
                ));
            }
            if out.len() + len > expected_len {
                return Err(format!("output exceeds the declared {expected_len} bytes"));
            }
            let start = out.len() - offset;
            // Overlapping copies are the point of LZF (runs), so copy byte by byte.
            for k in 0..len {
                let b = out[start + k];
                out.push(b);
            }
        }
    }
    if out.len() != expected_len {
        return Err(format!(
            "decompressed to {} bytes, header declares {expected_len}",
            out.len()
        ));
    }
    Ok(out)
}

fn hash(data: &[u8], i: usize) -> usize {
    let v = (u32::from(data[i]) << 16) | (u32::from(data[i + 1]) << 8) | u32::from(data[i + 2]);
    (v.wrapping_mul(2_654_435_761) >> (32 - HASH_BITS)) as usize
}

/// Compresses `input` with LZF. The output always decompresses to `input`.
pub fn compress(input: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(input.len() / 2 + 16);
    let mut table = vec![usize::MAX; 1 << HASH_BITS];
    let mut literal_start = 0usize;
    let mut i = 0usize;
    let flush_literals = |out: &mut Vec<u8>, from: usize, to: usize| {
        let mut s = from;
        while s < to {
            let n = (to - s).min(MAX_LITERAL);
            out.push((n - 1) as u8);
            out.extend_from_slice(&input[s..s + n]);
            s += n;
        }
    };
    while i + 2 < input.len() {
        let h = hash(input, i);
        let candidate = table[h];
        table[h] = i;
        if candidate != usize::MAX
            && i - candidate <= MAX_OFFSET
            && input[candidate..candidate + 3] == input[i..i + 3]
        {
            let max_len = (input.len() - i).min(MAX_MATCH);
            let mut len = 3;
            while len < max_len && input[candidate + len] == input[i + len] {
                len += 1;
            }
            flush_literals(&mut out, literal_start, i);
            let offset = i - candidate - 1;
            let l = len - 2;
            if l < 7 {
                out.push(((l << 5) | (offset >> 8)) as u8);
            } else {
                out.push(((7 << 5) | (offset >> 8)) as u8);
                out.push((l - 7) as u8);
            }
            out.push((offset & 0xff) as u8);
            i += len;
            literal_start = i;
        } else {
            i += 1;
        }
    }
    flush_literals(&mut out, literal_start, input.len());
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn round_trip_runs_and_text() {
        let mut data = vec![0u8; 10_000];
        data.extend(b"the quick brown fox jumps over the lazy dog ".repeat(50));
        data.extend((0..5000u32).map(|v| (v * 7 % 251) as u8));
        let c = compress(&data);
        assert!(c.len() < data.len() / 2, "{} vs {}", c.len(), data.len());
        assert_eq!(decompress(&c, data.len()).unwrap(), data);
    }

    #[test]
    fn rejects_corrupt_streams() {
        assert!(decompress(&[5, 1, 2], 6).is_err(), "literal past end");
        assert!(
            decompress(&[0x20, 0x00], 3).is_err(),
            "reference before start"
        );
        assert!(decompress(&[0, 1], 5).is_err(), "short output");
        assert!(decompress(&[3, 1, 2, 3, 4], 2).is_err(), "output overflow");
        assert!(decompress(&[0, 1, 0xE0], 10).is_err(), "cut long reference");
    }

    proptest! {
        #[test]
        fn round_trip_random(data in proptest::collection::vec(0u8..4, 0..3000)) {
            let c = compress(&data);
            prop_assert_eq!(decompress(&c, data.len()).unwrap(), data);
        }

        #[test]
        fn never_panics_on_garbage(data in proptest::collection::vec(any::<u8>(), 0..200), n in 0usize..1000) {
            let _ = decompress(&data, n);
        }
    }
}
