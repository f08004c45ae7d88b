use flate2::Compression;
use flate2::read::ZlibDecoder;
use flate2::write::ZlibEncoder;
use std::io::{Read, Write};

use super::blocks::ROBOT_BLOCK;
use super::records::{KIND_FRAME, KIND_HEADER, chain, read_payload};
use super::*;
use crate::sim::body::Liveness;
use crate::sim::limits::{MAX_ROBOTS, MAX_TRACE_FRAME_BYTES};
use crate::sim::scenario::Scenario;

fn header(robots: u32) -> TraceHeader {
    TraceHeader {
        chainsim_version: "test".into(),
        protocol_version: protocol::PROTOCOL_VERSION,
        scenario_name: "landmarks".into(),
        scenario_toml: Scenario::default_landmarks().to_toml_string(),
        seed: 7,
        robots,
        trace_every: 1,
        variant: "reference".into(),
        transport: "test".into(),
        links_rule: LINKS_RULE.into(),
    }
}

/// Robots wandering on a deterministic pseudo-random walk, a few of them stopping as
/// beacons and one failing.
pub(crate) fn synthetic(robots: u32, ticks: u64) -> (TraceHeader, Vec<TraceFrame>) {
    let mut frames = Vec::new();
    let mut rs: Vec<RobotRecord> = (0..robots)
        .map(|i| RobotRecord {
            x: -1.5 + 0.3 * (i % 10) as f64,
            y: -4.5 + 0.3 * (i / 10) as f64,
            yaw: 0.1 * i as f64,
            state: 0,
            in_chain: false,
            liveness: Liveness::Alive,
            failed_at: None,
        })
        .collect();
    for tick in 0..=ticks {
        for (i, r) in rs.iter_mut().enumerate() {
            if r.state == 2 || !r.is_alive() {
                continue;
            }
            r.yaw += 0.05 * ((i as f64 + tick as f64 * 0.37).sin());
            r.x += 0.01 * r.yaw.cos();
            r.y += 0.01 * r.yaw.sin();
            if tick > 20 && i % 3 == 0 {
                r.state = 2;
                r.in_chain = true;
            } else if tick > 5 {
                r.state = 7;
            }
            if tick == 30 && i == 1 {
                r.liveness = Liveness::FailedInert;
                r.failed_at = Some(tick);
            }
        }
        let in_chain = rs.iter().filter(|r| r.in_chain).count() as u32;
        frames.push(TraceFrame {
            tick,
            // Any pairs will do here: consecutive chain robots.
            links: {
                let ids: Vec<u32> = (1..=robots)
                    .filter(|&i| rs[i as usize - 1].state == 2)
                    .collect();
                ids.windows(2).map(|w| (w[0], w[1])).collect()
            },
            connected_now: tick > 50,
            chain_broken: false,
            robots: rs.clone(),
            robots_in_chain: in_chain,
            first_target_tick: (tick > 40).then_some(41),
            completion_tick: None,
            connected_completion_tick: None,
            targets_occupied: vec![tick > 40, false, false, false, false],
        });
    }
    (header(robots), frames)
}

fn encode(header: &TraceHeader, frames: &[TraceFrame]) -> Vec<u8> {
    let mut w = TraceWriter::new(Vec::new(), "mem", header).unwrap();
    for f in frames {
        w.write_frame(f).unwrap();
    }
    w.finish("abc").unwrap()
}

fn decode(bytes: &[u8]) -> Result<Trace, TraceError> {
    Ok(Trace::read_all(TraceReader::new(bytes, "mem.trace")?))
}

#[test]
fn round_trip_is_exact() {
    let (h, frames) = synthetic(20, 60);
    let bytes = encode(&h, &frames);
    let t = decode(&bytes).unwrap();
    assert!(t.damage.is_none(), "{:?}", t.damage);
    assert_eq!(t.header, h);
    assert_eq!(t.frames, frames);
    let end = t.end.unwrap();
    assert_eq!(end.final_tick, 60);
    assert_eq!(end.frames, 61);
    assert_eq!(end.digest, "abc");
    assert!(
        frames.iter().any(|f| !f.links.is_empty()),
        "the sample has links"
    );
}

/// A worst case: two thirds of the swarm turn every tick, so their low mantissa bytes
/// are noise. Real runs, where most robots wait or stand in the chain, do much better.
#[test]
fn compact() {
    let (h, frames) = synthetic(50, 400);
    let bytes = encode(&h, &frames);
    let raw = frames.len() * 50 * ROBOT_BLOCK;
    assert!(bytes.len() * 2 < raw, "{} bytes for {raw} raw", bytes.len());
}

#[test]
fn foreign_file_is_refused_by_name() {
    let e = decode(b"PK\x03\x04 not a trace at all").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, TraceError::BadMagic { .. }), "{msg}");
    assert!(
        msg.contains("mem.trace") && msg.contains("not a chainsim trace"),
        "{msg}"
    );
    assert!(matches!(
        decode(b"").unwrap_err(),
        TraceError::BadMagic { .. }
    ));
}

#[test]
fn other_version_is_refused() {
    let (h, frames) = synthetic(3, 3);
    let mut bytes = encode(&h, &frames);
    bytes[8] = 9;
    let msg = decode(&bytes).unwrap_err().to_string();
    assert!(
        msg.contains("format version 9") && msg.contains("reads version 2"),
        "{msg}"
    );
}

#[test]
fn every_truncation_reads_up_to_the_last_complete_frame() {
    let (h, frames) = synthetic(10, 300);
    let bytes = encode(&h, &frames);
    for cut in (0..bytes.len()).step_by(97).chain([bytes.len() - 1]) {
        match decode(&bytes[..cut]) {
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains("mem.trace"), "{msg}");
            }
            Ok(t) => {
                let damage = t.damage.expect("a cut file is never whole");
                assert!(
                    matches!(
                        damage,
                        TraceError::Truncated { .. } | TraceError::Corrupt { .. }
                    ),
                    "{damage}"
                );
                assert_eq!(&frames[..t.frames.len()], &t.frames[..]);
                let msg = damage.to_string();
                match t.frames.last() {
                    Some(f) => {
                        assert!(msg.contains(&format!("after tick {}", f.tick)), "{msg}")
                    }
                    None => assert!(msg.contains("before the first frame"), "{msg}"),
                }
            }
        }
    }
}

#[test]
fn flushes_make_a_killed_writer_readable() {
    let (h, frames) = synthetic(10, 200);
    let mut w = TraceWriter::new(Vec::new(), "mem", &h).unwrap();
    for f in &frames {
        w.write_frame(f).unwrap();
    }
    // The writer is never finished: what reached the sink is what a killed process
    // leaves behind.
    let bytes = w.out.get_ref().clone();
    let t = decode(&bytes).unwrap();
    assert!(t.frames.len() as u64 >= (201 / FLUSH_EVERY) * FLUSH_EVERY);
    assert_eq!(&frames[..t.frames.len()], &t.frames[..]);
    let msg = t.damage.unwrap().to_string();
    assert!(
        msg.contains("truncated after tick") && msg.contains("end record"),
        "{msg}"
    );
}

#[test]
fn corrupt_bytes_never_panic() {
    let (h, frames) = synthetic(6, 100);
    let bytes = encode(&h, &frames);
    let mut state = 12345u64;
    for _ in 0..300 {
        let mut b = bytes.clone();
        for _ in 0..3 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let i = 12 + (state >> 33) as usize % (b.len() - 12);
            b[i] ^= (state >> 20) as u8 | 1;
        }
        if let Ok(t) = decode(&b) {
            for (f, g) in t.frames.iter().zip(&frames) {
                assert_eq!(f.robots.len(), g.robots.len());
            }
        }
    }
}

/// The zlib stream of a trace, decompressed.
fn content(bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    ZlibDecoder::new(&bytes[12..])
        .read_to_end(&mut out)
        .unwrap();
    out
}

/// A trace file around `content`, compressed afresh: what someone who altered a trace
/// and recompressed it would write.
fn recompressed(content: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&[0, 0]);
    let mut z = ZlibEncoder::new(out, Compression::fast());
    z.write_all(content).unwrap();
    z.finish().unwrap()
}

/// A trace made of these records, each with a correct checksum.
fn raw_trace(records: &[(u8, Vec<u8>)]) -> Vec<u8> {
    let mut hasher = blake3::Hasher::new();
    let mut content = Vec::new();
    for (kind, payload) in records {
        let mut head = [*kind, 0, 0, 0, 0];
        head[1..].copy_from_slice(&(payload.len() as u32).to_le_bytes());
        let check = chain(&mut hasher, &head, payload);
        content.extend_from_slice(&head);
        content.extend_from_slice(payload);
        content.extend_from_slice(&check);
    }
    recompressed(&content)
}

#[test]
fn altered_and_recompressed_content_is_caught_by_the_checksum() {
    let (h, frames) = synthetic(6, 100);
    let plain = content(&encode(&h, &frames));
    // A byte in the middle (a frame), then one in the header.
    for at in [plain.len() / 2, 20] {
        let mut altered = plain.clone();
        altered[at] ^= 0x10;
        let bytes = recompressed(&altered);
        let (t, e) = match decode(&bytes) {
            Ok(mut t) => {
                let e = t.damage.take().expect("an altered trace is damaged");
                (Some(t), e)
            }
            Err(e) => (None, e),
        };
        let msg = e.to_string();
        assert!(matches!(e, TraceError::Checksum { .. }), "{msg}");
        assert!(
            msg.starts_with("trace mem.trace: content checksum mismatch in the "),
            "{msg}"
        );
        if let Some(t) = t {
            // Only the frames before the altered one come back, and they are intact.
            assert!(t.frames.len() < frames.len() && !t.frames.is_empty());
            assert_eq!(&frames[..t.frames.len()], &t.frames[..]);
            let last = t.frames.last().unwrap().tick;
            assert!(
                msg.contains(&format!("frame record after tick {last}")),
                "{msg}"
            );
        } else {
            assert!(
                msg.contains("header record before the first frame"),
                "{msg}"
            );
        }
    }
}

#[test]
fn version_1_traces_are_refused_by_name() {
    let (h, frames) = synthetic(2, 2);
    let mut bytes = encode(&h, &frames);
    bytes[8..10].copy_from_slice(&1u16.to_le_bytes());
    let e = decode(&bytes).unwrap_err();
    assert!(matches!(e, TraceError::Version { found: 1, .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("mem.trace") && msg.contains("format version 1") && msg.contains("re-record"),
        "{msg}"
    );
}

/// A header claiming a billion robots is refused before anything is allocated for them
/// (34 GB).
#[test]
fn a_header_over_the_robot_limit_is_refused() {
    let mut h = header(1);
    h.robots = 1_000_000_000;
    let bytes = raw_trace(&[(KIND_HEADER, serde_json::to_vec(&h).unwrap())]);
    let msg = decode(&bytes).unwrap_err().to_string();
    assert!(
        msg.contains("mem.trace")
            && msg.contains("claims 1000000000 robots")
            && msg.contains(&format!("limit of {MAX_ROBOTS}")),
        "{msg}"
    );
    // The writer refuses it too, before allocating.
    let e = TraceWriter::new(Vec::new(), "mem", &h).err().unwrap();
    assert!(e.to_string().contains("exceed the limit"), "{e}");
}

/// A header within the limit but a file that cannot hold its robots: nothing is allocated
/// for them, and the short frame is reported.
#[test]
fn a_header_the_file_cannot_back_allocates_nothing() {
    let h = header(MAX_ROBOTS);
    let mut frame = 5u64.to_le_bytes().to_vec();
    frame.extend_from_slice(&[0; 100]);
    let bytes = raw_trace(&[
        (KIND_HEADER, serde_json::to_vec(&h).unwrap()),
        (KIND_FRAME, frame),
    ]);
    let reader = TraceReader::new(&bytes[..], "mem.trace").unwrap();
    assert!(reader.previous.is_empty());
    let t = Trace::read_all(reader);
    let msg = t.damage.unwrap().to_string();
    assert!(msg.contains("too short for the robots"), "{msg}");
    // A record that claims more bytes than the file holds gets only what arrives.
    let mut head = vec![KIND_FRAME];
    head.extend_from_slice(&(MAX_TRACE_FRAME_BYTES).to_le_bytes());
    let payload = read_payload(&mut &[7u8; 10][..], MAX_TRACE_FRAME_BYTES as usize).unwrap();
    assert_eq!(payload.len(), 10);
    assert!(payload.capacity() <= 64 << 10);
}

#[test]
fn a_trace_too_large_for_memory_gives_its_first_frames() {
    let (h, frames) = synthetic(10, 30);
    let bytes = encode(&h, &frames);
    // Each frame holds 10 robots, 5 target flags and a few links.
    let t = Trace::read_at_most(TraceReader::new(&bytes[..], "mem.trace").unwrap(), 100);
    assert!(
        !t.frames.is_empty() && t.frames.len() < 8,
        "{}",
        t.frames.len()
    );
    assert_eq!(&frames[..t.frames.len()], &t.frames[..]);
    let msg = t.damage.unwrap().to_string();
    let last = t.frames.last().unwrap().tick;
    assert!(
        msg.contains("mem.trace: too large to read whole")
            && msg.contains(&format!("after tick {last}"))
            && msg.contains("MAX_TRACE_ENTRIES"),
        "{msg}"
    );
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    fn small_trace() -> (Vec<TraceFrame>, Vec<u8>) {
        static TRACE: std::sync::OnceLock<(Vec<TraceFrame>, Vec<u8>)> = std::sync::OnceLock::new();
        TRACE
            .get_or_init(|| {
                let (h, frames) = synthetic(4, 12);
                let bytes = encode(&h, &frames);
                (frames, bytes)
            })
            .clone()
    }

    /// Whatever a reader gives back is a prefix of what was written.
    fn only_a_prefix(bytes: &[u8], frames: &[TraceFrame]) {
        if let Ok(t) = decode(bytes) {
            assert!(t.frames.len() <= frames.len());
            assert_eq!(&frames[..t.frames.len()], &t.frames[..]);
            if t.damage.is_none() {
                assert_eq!(t.frames.len(), frames.len());
            }
        }
    }

    #[derive(Clone, Debug)]
    enum Edit {
        Flip(usize, u8),
        Insert(usize, u8),
        Delete(usize),
        Cut(usize),
    }

    fn edit() -> impl Strategy<Value = Edit> {
        prop_oneof![
            (any::<usize>(), 1u8..).prop_map(|(i, x)| Edit::Flip(i, x)),
            (any::<usize>(), any::<u8>()).prop_map(|(i, x)| Edit::Insert(i, x)),
            any::<usize>().prop_map(Edit::Delete),
            any::<usize>().prop_map(Edit::Cut),
        ]
    }

    fn apply(bytes: &mut Vec<u8>, edits: &[Edit]) {
        for e in edits {
            if bytes.is_empty() {
                return;
            }
            match *e {
                Edit::Flip(i, x) => {
                    let i = i % bytes.len();
                    bytes[i] ^= x;
                }
                Edit::Insert(i, x) => bytes.insert(i % (bytes.len() + 1), x),
                Edit::Delete(i) => {
                    bytes.remove(i % bytes.len());
                }
                Edit::Cut(i) => bytes.truncate(i % bytes.len()),
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn arbitrary_bytes_never_panic(mut bytes in proptest::collection::vec(any::<u8>(), 0..512),
                                       with_prefix in any::<bool>()) {
            if with_prefix {
                let mut b = MAGIC.to_vec();
                b.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
                b.extend_from_slice(&[0, 0]);
                b.append(&mut bytes);
                bytes = b;
            }
            let _ = decode(&bytes);
        }

        #[test]
        fn arbitrary_content_never_panics(content in proptest::collection::vec(any::<u8>(), 0..512)) {
            let _ = decode(&recompressed(&content));
        }

        /// Edits of the compressed file: zlib or the checksums catch them, and nothing
        /// altered is ever given back.
        #[test]
        fn edited_files_give_back_only_what_was_written(edits in proptest::collection::vec(edit(), 1..4)) {
            let (frames, mut bytes) = small_trace();
            let keep = bytes[..12].to_vec();
            apply(&mut bytes, &edits);
            only_a_prefix(&bytes, &frames);
            // The same edits past the prefix, so that they reach the compressed data.
            let mut tail = small_trace().1[12..].to_vec();
            apply(&mut tail, &edits);
            let mut b = keep;
            b.extend_from_slice(&tail);
            only_a_prefix(&b, &frames);
        }

        /// Edits of the decompressed content, recompressed: only the checksums stand
        /// between them and the reader.
        #[test]
        fn edited_content_gives_back_only_what_was_written(edits in proptest::collection::vec(edit(), 1..4)) {
            let (frames, bytes) = small_trace();
            let mut plain = content(&bytes);
            apply(&mut plain, &edits);
            only_a_prefix(&recompressed(&plain), &frames);
        }
    }
}

#[test]
fn frame_at_picks_the_last_frame_not_after() {
    let (h, mut frames) = synthetic(2, 30);
    frames.retain(|f| f.tick % 10 == 0);
    let t = decode(&encode(&h, &frames)).unwrap();
    assert_eq!(t.frame_at(10).unwrap().tick, 10);
    assert_eq!(t.frame_at(19).unwrap().tick, 10);
    assert_eq!(t.frame_at(99).unwrap().tick, 30);
}
