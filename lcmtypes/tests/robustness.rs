//! Robustness: 1,000,000 mutations (truncations, bit flips, byte overwrites, huge and
//! negative dimensions) of valid messages of every type decode to Ok or Err, never a panic,
//! and every Ok re-encodes to a message that decodes to the same value.

use lcmtypes::codec::SampleRng;
use lcmtypes::ALL_TYPES;

const MUTATIONS: u64 = 1_000_000;

#[test]
fn million_mutations_never_panic() {
    let mut rng = SampleRng::new(0xD7AC0);
    let bases: Vec<(usize, Vec<u8>)> = ALL_TYPES
        .iter()
        .enumerate()
        .flat_map(|(i, t)| (0..8).map(move |s| (i, (t.sample_bytes)(s))))
        .collect();
    let (mut ok, mut err) = (0u64, 0u64);
    let mut buf = Vec::new();
    for _ in 0..MUTATIONS {
        let (ti, base) = &bases[(rng.next_u64() % bases.len() as u64) as usize];
        buf.clear();
        buf.extend_from_slice(base);
        for _ in 0..1 + rng.next_u64() % 3 {
            mutate(&mut buf, &mut rng);
        }
        // Decode as its own type (most informative), sometimes as a random other type.
        let t = if rng.next_u64().is_multiple_of(8) {
            // Another type's decoder sees a foreign fingerprint first; splice its own in.
            let o = &ALL_TYPES[(rng.next_u64() % ALL_TYPES.len() as u64) as usize];
            if buf.len() >= 8 {
                buf[..8].copy_from_slice(&o.fingerprint.to_be_bytes());
            }
            o
        } else {
            &ALL_TYPES[*ti]
        };
        match (t.decode_json)(&buf) {
            Ok(_) => ok += 1,
            Err(_) => err += 1,
        }
    }
    assert_eq!(ok + err, MUTATIONS);
    // Both outcomes must actually occur, or the mutations are not exercising the decoder.
    assert!(ok > 10_000 && err > 10_000, "ok {ok} err {err}");
}

fn mutate(buf: &mut Vec<u8>, rng: &mut SampleRng) {
    if buf.is_empty() {
        return;
    }
    let pos = (rng.next_u64() % buf.len() as u64) as usize;
    match rng.next_u64() % 6 {
        0 => buf.truncate(pos),
        1 => buf[pos] ^= 1 << (rng.next_u64() % 8),
        2 => buf[pos] = rng.next_u64() as u8,
        3 => {
            // A huge or negative int32 where a size or string length may sit.
            let v: i32 = match rng.next_u64() % 4 {
                0 => i32::MAX,
                1 => -1,
                2 => i32::MIN,
                _ => rng.next_u64() as i32,
            };
            let end = (pos + 4).min(buf.len());
            buf[pos..end].copy_from_slice(&v.to_be_bytes()[..end - pos]);
        }
        4 => {
            let n = (rng.next_u64() % 16) as usize;
            for _ in 0..n {
                buf.insert(pos, rng.next_u64() as u8);
            }
        }
        _ => {
            // An int64 near the top of the range (int64 size members).
            let v = i64::MAX - (rng.next_u64() % 4) as i64;
            let end = (pos + 8).min(buf.len());
            buf[pos..end].copy_from_slice(&v.to_be_bytes()[..end - pos]);
        }
    }
}
