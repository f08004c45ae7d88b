//! The messages between the world and its host bridges, and their encoding.
//!
//! Every message is one Zenoh sample: the magic, then the [`Envelope`] (head and body) in
//! postcard, serde's compact binary format. A frame and a command travel in their serde form,
//! which is every device's reading's and setting's own, so that a device crosses hosts with
//! no codec of its own; numbers arrive bit for bit (the digest depends on it), and a list
//! travels only up to its length (a scanner with two readings sends two). The network is
//! untrusted input: [`decode`] checks the size bound before it decodes anything, and refuses
//! whatever does not decode, or breaks a limit, with an error that names the problem and
//! where it is, never a panic.

use std::sync::LazyLock;

use protocol::{Command, SensorFrame};
use serde::{Deserialize, Serialize};
use zerocopy::FromBytes;

use crate::run::result::LossCause;

/// The first bytes of every message: a sample of anything else on the run's keys is refused
/// at once. Its digit changes with the encoding (4: the envelope in postcard), and
/// [`protocol::LAYOUT`] follows it (the build's devices, which decide what a frame and a
/// command hold), so that a bridge of another build is refused, not misread.
pub const MAGIC: [u8; 8] = {
    let mut m = [0u8; 8];
    let (tag, layout) = (*ENCODING, protocol::LAYOUT.to_le_bytes());
    let mut i = 0;
    while i < 4 {
        (m[i], m[i + 4]) = (tag[i], layout[i]);
        i += 1;
    }
    m
};

/// The encoding's part of [`MAGIC`].
const ENCODING: &[u8; 4] = b"CSH4";

/// Longest run id or host name a head may carry (run ids are at most 48 characters).
const MAX_NAME: usize = 64;
/// Longest free text (a refusal's reason).
const MAX_TEXT: usize = 4096;

/// What a message is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Body {
    /// Host to world: a bridge asks to take its robots; repeated until answered.
    Hello,
    /// World to host: the run's spec (JSON, [`crate::run::RunSpec`]); the head names the run,
    /// echoes the bridge's epoch and gives the world's.
    Welcome { spec: String },
    /// Host to world: every agent of the host has joined.
    Ready,
    /// Either way: the other side is not (or no longer) part of the run, and why.
    Refused { reason: String },
    /// World to host: the frames of one tick for the host's live robots, after the kills
    /// scheduled at that tick. A robot in `respawn` (a kill with `--respawn`) keeps its
    /// frame: the bridge replaces its agent by one resumed from the last committed tick, and
    /// the new agent answers.
    Frames {
        kill: Vec<u32>,
        respawn: Vec<u32>,
        frames: Vec<SensorFrame>,
    },
    /// Host to world: the answers of the robots of one tick's frames, with the bridge's own
    /// receive and send times (its clock), which tell the network's share of the tick.
    Commands {
        received_ns: u64,
        sent_ns: u64,
        answers: Vec<Answer>,
    },
    /// World to host: the run is over.
    End,
}

/// One robot's outcome of a tick on a host.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Answer {
    /// The command robot `robot`'s agent sent (which may itself claim another robot: the
    /// world counts that).
    Command { robot: u32, command: Command },
    /// The host lost the robot during the tick.
    Lost {
        robot: u32,
        cause: LossCause,
        detection_ms: Option<f64>,
    },
    /// A new agent took over robot `robot` (asked for in [`Body::Frames`]'s `respawn`) and
    /// sent `command`; the old one took `detection_ms` to go.
    Respawned {
        robot: u32,
        command: Command,
        detection_ms: Option<f64>,
    },
}

impl Answer {
    pub fn robot(&self) -> u32 {
        match self {
            Answer::Command { robot, .. }
            | Answer::Lost { robot, .. }
            | Answer::Respawned { robot, .. } => *robot,
        }
    }
}

/// One message with its head.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// Empty in a [`Body::Hello`]: a bridge learns the run id from its welcome.
    pub run: String,
    pub host: String,
    /// The bridge's random number for this process's life: a bridge that restarts is another
    /// epoch, which the world never takes for the one it admitted.
    pub epoch: u64,
    /// The world's random number for this run, learnt by a bridge from its welcome: a bridge
    /// takes messages only from the world that welcomed it, which no other peer can forge,
    /// since the number travels only on that world's link to the bridge (a host's messages,
    /// which any world of the deployment may see, carry 0).
    pub world_epoch: u64,
    pub tick: u64,
    pub body: Body,
}

/// The most bytes of a `u32` in postcard (a varint of 7 bits a byte).
const MAX_U32_BYTES: usize = 5;

/// The value whose every byte is 0xff: every integer at its largest (the longest varint) and
/// every list at its capacity (a list's length is clamped to it), so that its encoding is the
/// longest any value of the type has.
fn largest<T: FromBytes>() -> T {
    T::read_from_bytes(&vec![0xff; size_of::<T>()]).expect("a buffer of the type's size")
}

fn encoded_len<T: Serialize>(v: &T) -> usize {
    postcard::to_allocvec(v)
        .expect("a value of the protocol serializes")
        .len()
}

/// Bytes of one robot's share of a frames message at its largest: its frame, and its entries
/// in the kill and respawn lists; for size limits.
pub fn max_frame_bytes() -> usize {
    static BYTES: LazyLock<usize> =
        LazyLock::new(|| encoded_len(&largest::<SensorFrame>()) + 2 * MAX_U32_BYTES);
    *BYTES
}

/// Bytes of one encoded answer at its largest.
pub fn max_answer_bytes() -> usize {
    static BYTES: LazyLock<usize> = LazyLock::new(|| {
        encoded_len(&Answer::Respawned {
            robot: u32::MAX,
            command: largest::<Command>(),
            detection_ms: Some(f64::MAX),
        })
    });
    *BYTES
}

/// Bytes of the magic and a head at their largest, with a refusal's text at its longest (more
/// than any body adds beside its frames or answers).
pub fn max_head_bytes() -> usize {
    static BYTES: LazyLock<usize> = LazyLock::new(|| {
        MAGIC.len()
            + encoded_len(&Envelope {
                run: "r".repeat(MAX_NAME),
                host: "h".repeat(MAX_NAME),
                epoch: u64::MAX,
                world_epoch: u64::MAX,
                tick: u64::MAX,
                body: Body::Refused {
                    reason: "x".repeat(MAX_TEXT),
                },
            })
    });
    *BYTES
}

/// A random epoch for a bridge's life or a world's run: a restarted bridge, or another run's
/// world, is never taken for the one admitted.
pub fn fresh_epoch() -> u64 {
    let mut b = [0u8; 8];
    if let Ok(mut f) = std::fs::File::open("/dev/urandom") {
        let _ = std::io::Read::read_exact(&mut f, &mut b);
    }
    let mixed =
        u64::from_le_bytes(b) ^ protocol::monotonic_ns() ^ (u64::from(std::process::id()) << 32);
    mixed.max(1)
}

/// Why bytes are no message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct WireError(pub String);

fn bad(what: impl Into<String>) -> WireError {
    WireError(what.into())
}

/// The message as bytes. Every type of a message has a known length and the bytes go to a
/// `Vec`, so the encoding cannot fail.
pub fn encode(m: &Envelope) -> Vec<u8> {
    postcard::to_extend(m, MAGIC.to_vec()).expect("a message of the protocol serializes")
}

/// What a postcard error means for a message read from the network.
fn what_failed(e: &postcard::Error) -> String {
    match e {
        postcard::Error::DeserializeUnexpectedEnd => "truncated".into(),
        postcard::Error::SerdeDeCustom => {
            "a value of no kind the protocol has, or a list longer than its capacity".into()
        }
        other => other.to_string(),
    }
}

/// Decodes one message of at most `max_bytes` carrying at most `max_robots` frames or
/// answers. Checks the encoding and its limits only; whether the message belongs to the run
/// is the receiver's to decide.
pub fn decode(bytes: &[u8], max_bytes: usize, max_robots: usize) -> Result<Envelope, WireError> {
    if bytes.len() > max_bytes {
        return Err(bad(format!(
            "{} bytes, more than the limit of {max_bytes}",
            bytes.len()
        )));
    }
    let Some(rest) = bytes.strip_prefix(&MAGIC) else {
        if let Some(layout) = bytes
            .strip_prefix(ENCODING)
            .and_then(|r| r.first_chunk::<4>())
        {
            return Err(bad(format!(
                "a host message of a build with other devices (layout {:#010x}, this build \
                 {:#010x}): build the world and the bridges from one source, with one set of \
                 features",
                u32::from_le_bytes(*layout),
                protocol::LAYOUT
            )));
        }
        return Err(bad("no chainsim host message (wrong magic)"));
    };
    let mut de = postcard::Deserializer::from_bytes(rest);
    // postcard has no field names: the path counts fields (in declaration order, skipped
    // ones aside), variants and list entries by position, from the envelope down.
    let mut m: Envelope = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        bad(format!(
            "{} at {} (fields, variants and entries by position)",
            what_failed(e.inner()),
            e.path()
        ))
    })?;
    let left = de
        .finalize()
        .map_err(|e| bad(format!("{} after the message", what_failed(&e))))?;
    if !left.is_empty() {
        return Err(bad(format!(
            "{} bytes left over after the message",
            left.len()
        )));
    }
    m.check(max_robots)?;
    // A detection time that is no time is none.
    if let Body::Commands { answers, .. } = &mut m.body {
        for a in answers {
            if let Answer::Lost { detection_ms, .. } | Answer::Respawned { detection_ms, .. } = a {
                *detection_ms = detection_ms.filter(|ms| ms.is_finite());
            }
        }
    }
    Ok(m)
}

impl Envelope {
    /// The limits a decoded message must keep, each refusal naming the field.
    fn check(&self, max_robots: usize) -> Result<(), WireError> {
        let within = |what: &str, n: usize, max: usize| {
            if n > max {
                Err(bad(format!("{what}: {n} is more than the limit of {max}")))
            } else {
                Ok(())
            }
        };
        within("run id bytes", self.run.len(), MAX_NAME)?;
        within("host bytes", self.host.len(), MAX_NAME)?;
        match &self.body {
            Body::Hello | Body::Ready | Body::End => Ok(()),
            Body::Welcome { spec } => within("spec bytes", spec.len(), crate::run::MAX_SPEC_BYTES),
            Body::Refused { reason } => within("reason bytes", reason.len(), MAX_TEXT),
            Body::Frames {
                kill,
                respawn,
                frames,
            } => {
                within("kills", kill.len(), max_robots)?;
                within("respawns", respawn.len(), max_robots)?;
                within("frames", frames.len(), max_robots)
            }
            Body::Commands { answers, .. } => within("answers", answers.len(), max_robots),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use protocol::devices::{distance_scanner, range_and_bearing};

    fn frame(robot: u32, tick: u64) -> SensorFrame {
        let mut f = SensorFrame::EMPTY;
        f.tick = tick;
        f.robot_id = robot;
        f.proximity.sensors[3].value = 0.1 + 0.2;
        f.proximity.sensors[5].angle = -f64::MIN_POSITIVE;
        f.motor_ground.values[2] = 0.25;
        f.distance_scanner.long_len = 2;
        f.distance_scanner.long[1].distance_cm = 17.000000000000004;
        f.range_and_bearing.push(range_and_bearing::Message {
            range_cm: 33.3,
            bearing: -1.0,
            data: [9; range_and_bearing::PAYLOAD_BYTES],
            _reserved: [0; 6],
        });
        f.range_and_bearing.overflow = 3;
        f.timing.world_publish_ns = 77;
        f
    }

    fn commands() -> Envelope {
        let mut c = Command::idle(4);
        c.tick = 9;
        c.wheels.left_cm_s = f64::NAN;
        c.wheels.right_cm_s = -3.5;
        c.report.values = [200.0, 1.0, -0.5, 1e300];
        c.snapshot.len = 70_000;
        c.distance_scanner = distance_scanner::Setting::new(protocol::ScannerDrive::Angle(-0.25));
        Envelope {
            run: "r1".into(),
            host: "alpha".into(),
            epoch: u64::MAX,
            world_epoch: 3,
            tick: 9,
            body: Body::Commands {
                received_ns: 1,
                sent_ns: 2,
                answers: vec![
                    Answer::Command {
                        robot: 3,
                        command: c,
                    },
                    Answer::Lost {
                        robot: 5,
                        cause: LossCause::Died,
                        detection_ms: Some(12.5),
                    },
                    Answer::Lost {
                        robot: 6,
                        cause: LossCause::Unresponsive,
                        detection_ms: None,
                    },
                    Answer::Respawned {
                        robot: 7,
                        command: Command::idle(7),
                        detection_ms: Some(0.25),
                    },
                ],
            },
        }
    }

    #[test]
    fn frames_and_commands_arrive_bit_for_bit() {
        let m = Envelope {
            run: "r1".into(),
            host: "alpha".into(),
            epoch: 5,
            world_epoch: 3,
            tick: 9,
            body: Body::Frames {
                kill: vec![2],
                respawn: vec![1],
                frames: vec![frame(1, 9), frame(2, 9)],
            },
        };
        let bytes = encode(&m);
        assert!(bytes.len() < 2 * max_frame_bytes());
        assert_eq!(decode(&bytes, 1 << 20, 10).unwrap(), m);
        let m = commands();
        let back = decode(&encode(&m), 1 << 20, 10).unwrap();
        // NaN is not equal to itself: compare the bits.
        let (Body::Commands { answers: a, .. }, Body::Commands { answers: b, .. }) =
            (&m.body, &back.body)
        else {
            panic!("not commands")
        };
        let (Answer::Command { command: ca, .. }, Answer::Command { command: cb, .. }) =
            (&a[0], &b[0])
        else {
            panic!("not a command")
        };
        assert_eq!(ca.wheels.left_cm_s.to_bits(), cb.wheels.left_cm_s.to_bits());
        assert_eq!(a[1..], b[1..]);
        for body in [
            Body::Hello,
            Body::Ready,
            Body::End,
            Body::Welcome { spec: "{}".into() },
            Body::Refused {
                reason: "no".into(),
            },
        ] {
            let m = Envelope {
                run: String::new(),
                host: "h".into(),
                epoch: 1,
                world_epoch: 3,
                tick: 0,
                body,
            };
            assert_eq!(decode(&encode(&m), 1 << 20, 10).unwrap(), m);
        }
    }

    #[test]
    fn bad_bytes_are_named() {
        let good = encode(&commands());
        for (bytes, want) in [
            (b"XXXX".to_vec(), "wrong magic"),
            (b"CS".to_vec(), "wrong magic"),
            (MAGIC.to_vec(), "truncated"),
            (
                [
                    &ENCODING[..],
                    &(protocol::LAYOUT ^ 1).to_le_bytes(),
                    &good[8..],
                ]
                .concat(),
                "a build with other devices",
            ),
            (good[..good.len() - 1].to_vec(), "truncated"),
            ([good.clone(), vec![0]].concat(), "1 bytes left over"),
        ] {
            let e = decode(&bytes, 1 << 20, 10).unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
        let e = decode(&good, 10, 10).unwrap_err().to_string();
        assert!(e.contains("more than the limit of 10"), "{e}");
        let e = decode(&good, 1 << 20, 2).unwrap_err().to_string();
        assert!(e.contains("answers: 4 is more than the limit of 2"), "{e}");
        let long = Envelope {
            host: "h".repeat(MAX_NAME + 1),
            ..commands()
        };
        let e = decode(&encode(&long), 1 << 20, 10).unwrap_err().to_string();
        assert!(
            e.contains("host bytes: 65 is more than the limit of 64"),
            "{e}"
        );
    }

    /// A scanner list one longer than its capacity is refused where it is.
    #[test]
    fn an_overlong_list_is_refused_and_located() {
        let mut f = frame(1, 1);
        f.distance_scanner.short_len = distance_scanner::CAPACITY as u32;
        f.distance_scanner.short[0].angle = 1234.5;
        let mut m = encode(&Envelope {
            run: "r".into(),
            host: "h".into(),
            epoch: 1,
            world_epoch: 3,
            tick: 1,
            body: Body::Frames {
                kill: vec![],
                respawn: vec![],
                frames: vec![f],
            },
        });
        // The short list's length (a one-byte varint), then its first ray.
        let head = [
            &[distance_scanner::CAPACITY as u8][..],
            &1234.5f64.to_le_bytes(),
        ]
        .concat();
        let at = m
            .windows(head.len())
            .position(|w| w == head)
            .expect("the short list in the message");
        m[at] += 1;
        let end = at + 1 + 16 * distance_scanner::CAPACITY;
        m.splice(end..end, [0u8; 16]);
        let e = decode(&m, 1 << 20, 10).unwrap_err().to_string();
        // The envelope's body (field 5), a frames message (variant 4), its frames (field 2),
        // the first, its distance scanner (field 3: `_reserved` does not travel), the short
        // list.
        assert!(
            e.contains("longer than its capacity at [5].4[2][0][3][0] (fields"),
            "{e}"
        );
    }

    /// The largest frame and answer the bounds are computed from reach them, and a
    /// frame's share of a message is more than its frame alone.
    #[test]
    fn the_bounds_hold_the_largest_values() {
        let f = largest::<SensorFrame>();
        assert_eq!(f.distance_scanner.short().len(), distance_scanner::CAPACITY);
        assert_eq!(
            f.range_and_bearing.messages().len(),
            range_and_bearing::CAPACITY
        );
        assert!(encoded_len(&f) < max_frame_bytes());
        assert!(encoded_len(&frame(1, 9)) < encoded_len(&f));
        let Body::Commands { answers, .. } = commands().body else {
            panic!("not commands")
        };
        for a in &answers {
            assert!(encoded_len(a) <= max_answer_bytes(), "{a:?}");
        }
        assert!(encode(&commands()).len() < 4 * max_answer_bytes() + max_head_bytes());
    }

    /// The test device crosses hosts with its reading, through no code of its own.
    #[cfg(feature = "test-devices")]
    #[test]
    fn the_compass_crosses_hosts() {
        let mut f = frame(1, 9);
        f.compass.value = -2.5;
        let m = Envelope {
            run: "r".into(),
            host: "h".into(),
            epoch: 1,
            world_epoch: 3,
            tick: 9,
            body: Body::Frames {
                kill: vec![],
                respawn: vec![],
                frames: vec![f],
            },
        };
        let Body::Frames { frames, .. } = decode(&encode(&m), 1 << 20, 10).unwrap().body else {
            panic!("not frames")
        };
        assert_eq!(frames[0].compass.value, -2.5);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

        /// Any bytes: an error or a message, never a panic.
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            let _ = decode(&bytes, 1 << 20, 64);
        }

        /// A real message with bytes flipped: an error or a message, never a panic.
        #[test]
        fn damaged_messages_never_panic(at in 0usize..400, v in any::<u8>()) {
            let mut bytes = encode(&commands());
            let i = at % bytes.len();
            bytes[i] = v;
            let _ = decode(&bytes, 1 << 20, 64);
        }

        /// Any frame shared memory could hold (any bytes are one) crosses within its bound,
        /// and what arrives encodes to the same bytes: every value a reader reads arrives.
        #[test]
        fn any_frame_crosses_within_its_bound(
            bytes in proptest::collection::vec(any::<u8>(), size_of::<SensorFrame>()),
        ) {
            let f = SensorFrame::read_from_bytes(&bytes).unwrap();
            let m = Envelope {
                run: "r".into(),
                host: "h".into(),
                epoch: 1,
                world_epoch: 3,
                tick: 1,
                body: Body::Frames { kill: vec![], respawn: vec![], frames: vec![f] },
            };
            let sent = encode(&m);
            prop_assert!(sent.len() <= max_frame_bytes() + max_head_bytes());
            let back = decode(&sent, 1 << 20, 1).unwrap();
            prop_assert_eq!(encode(&back), sent);
        }
    }
}
