//! The messages between the world and its host bridges, and their encoding.
//!
//! Every message is one Zenoh sample: a fixed head (magic, kind, run id, host, the two
//! sides' epochs, tick) and a body. The encoding is explicit, field by field, little-endian, so that a frame's
//! numbers arrive bit for bit (the digest depends on it) and a decoder can check every length
//! before it allocates: the network is untrusted input, and [`decode`] refuses whatever does
//! not decode with an error that names the problem, never a panic. Fixed arrays travel only
//! up to their length (a scanner with two readings sends two), since a frame's tails beyond
//! its lengths are never read.

use protocol::devices::{distance_scanner, motor_ground, proximity, range_and_bearing};
use protocol::{Command, SensorFrame, SnapshotRef};

use crate::run::result::LossCause;

/// The first bytes of every message: a sample of anything else on the run's keys is refused
/// at once. Its digit changes with the encoding (3: a command's answer carries the
/// experiment's report slots), so that a bridge of another build is refused, not misread.
pub const MAGIC: [u8; 4] = *b"CSH3";

/// Longest run id or host name a head may carry (run ids are at most 48 characters).
const MAX_NAME: usize = 64;
/// Longest free text (a refusal's reason).
const MAX_TEXT: usize = 4096;

/// What a message is.
#[derive(Clone, Debug, PartialEq)]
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
#[derive(Clone, Debug, PartialEq)]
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
#[derive(Clone, Debug, PartialEq)]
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

const KIND_HELLO: u8 = 1;
const KIND_WELCOME: u8 = 2;
const KIND_READY: u8 = 3;
const KIND_REFUSED: u8 = 4;
const KIND_FRAMES: u8 = 5;
const KIND_COMMANDS: u8 = 6;
const KIND_END: u8 = 7;

const ANSWER_COMMAND: u8 = 1;
const ANSWER_LOST: u8 = 2;
const ANSWER_RESPAWNED: u8 = 3;

/// Bytes of one encoded frame at its largest, for size limits.
pub const MAX_FRAME_BYTES: usize = 8 * 4
    + 4 * 6
    + proximity::SENSORS * 16
    + motor_ground::SENSORS * 8
    + 2 * distance_scanner::CAPACITY * 16
    + range_and_bearing::CAPACITY * (16 + range_and_bearing::PAYLOAD_BYTES)
    + 8;
/// Bytes of one encoded answer at its largest.
pub const MAX_ANSWER_BYTES: usize = 1
    + 4
    + 8
    + 4
    + 4
    + 16
    + range_and_bearing::PAYLOAD_BYTES
    + 8
    + 8
    + 24
    + 8
    + 8 * protocol::REPORT_SLOTS;
/// Bytes of a head at its largest, plus room for a refusal's text.
pub const MAX_HEAD_BYTES: usize = 4 + 1 + 2 * (4 + MAX_NAME) + 24 + 4 + MAX_TEXT;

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

struct Writer(Vec<u8>);

impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn bytes(&mut self, v: &[u8]) {
        self.0.extend_from_slice(v);
    }
    fn text(&mut self, v: &str) {
        self.u32(v.len() as u32);
        self.bytes(v.as_bytes());
    }
    fn len(&mut self, n: usize) {
        self.u32(n as u32);
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], WireError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.buf.len())
            .ok_or_else(|| bad(format!("truncated in {what} at byte {}", self.at)))?;
        let s = &self.buf[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self, what: &str) -> Result<u8, WireError> {
        Ok(self.take(1, what)?[0])
    }
    fn u32(&mut self, what: &str) -> Result<u32, WireError> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self, what: &str) -> Result<u64, WireError> {
        let mut a = [0u8; 8];
        a.copy_from_slice(self.take(8, what)?);
        Ok(u64::from_le_bytes(a))
    }
    fn f64(&mut self, what: &str) -> Result<f64, WireError> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], WireError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, what)?);
        Ok(a)
    }
    /// A count of items of at least `item_bytes` each, at most `max`: checked against what
    /// is left before anything is allocated.
    fn count(&mut self, what: &str, max: usize, item_bytes: usize) -> Result<usize, WireError> {
        let n = self.u32(what)? as usize;
        if n > max {
            return Err(bad(format!("{what}: {n} is more than the limit of {max}")));
        }
        if n.saturating_mul(item_bytes) > self.buf.len() - self.at {
            return Err(bad(format!(
                "{what}: {n} items cannot fit in the {} bytes left",
                self.buf.len() - self.at
            )));
        }
        Ok(n)
    }
    fn text(&mut self, what: &str, max: usize) -> Result<String, WireError> {
        let n = self.count(what, max, 1)?;
        let b = self.take(n, what)?;
        String::from_utf8(b.to_vec()).map_err(|_| bad(format!("{what} is not UTF-8")))
    }
}

fn put_frame(w: &mut Writer, f: &SensorFrame) {
    w.u64(f.tick);
    w.u32(f.robot_id);
    w.u32(f.range_and_bearing.overflow);
    for p in &f.proximity.sensors {
        w.f64(p.value);
        w.f64(p.angle);
    }
    for g in &f.motor_ground.values {
        w.f64(*g);
    }
    for list in [f.distance_scanner.short(), f.distance_scanner.long()] {
        w.len(list.len());
        for s in list {
            w.f64(s.angle);
            w.f64(s.distance_cm);
        }
    }
    w.len(f.range_and_bearing.messages().len());
    for r in f.range_and_bearing.messages() {
        w.f64(r.range_cm);
        w.f64(r.bearing);
        w.bytes(&r.data);
    }
    w.u64(f.timing.world_publish_ns);
}

fn get_frame(r: &mut Reader) -> Result<SensorFrame, WireError> {
    let mut f = SensorFrame::EMPTY;
    f.tick = r.u64("frame tick")?;
    f.robot_id = r.u32("frame robot")?;
    f.range_and_bearing.overflow = r.u32("frame rab overflow")?;
    for p in &mut f.proximity.sensors {
        *p = proximity::Sensor {
            value: r.f64("proximity")?,
            angle: r.f64("proximity")?,
        };
    }
    for g in &mut f.motor_ground.values {
        *g = r.f64("ground")?;
    }
    for short in [true, false] {
        let n = r.count("scanner readings", distance_scanner::CAPACITY, 16)?;
        let list = if short {
            f.distance_scanner.short_len = n as u32;
            &mut f.distance_scanner.short
        } else {
            f.distance_scanner.long_len = n as u32;
            &mut f.distance_scanner.long
        };
        for s in &mut list[..n] {
            *s = distance_scanner::Ray {
                angle: r.f64("scanner")?,
                distance_cm: r.f64("scanner")?,
            };
        }
    }
    let n = r.count(
        "rab messages",
        range_and_bearing::CAPACITY,
        16 + range_and_bearing::PAYLOAD_BYTES,
    )?;
    f.range_and_bearing.len = n as u32;
    for m in &mut f.range_and_bearing.messages[..n] {
        *m = range_and_bearing::Message {
            range_cm: r.f64("rab")?,
            bearing: r.f64("rab")?,
            data: r.array("rab payload")?,
            _reserved: [0; 6],
        };
    }
    f.timing.world_publish_ns = r.u64("frame timing")?;
    Ok(f)
}

fn put_command(w: &mut Writer, c: &Command) {
    w.u64(c.tick);
    w.u32(c.robot_id);
    for v in c.report.values {
        w.f64(v);
    }
    w.f64(c.wheels.left_cm_s);
    w.f64(c.wheels.right_cm_s);
    w.bytes(&c.range_and_bearing.payload);
    w.u8(c.distance_scanner.drive);
    w.f64(c.distance_scanner.value);
    w.u32(c.snapshot.len);
    w.u64(c.snapshot.checksum);
    w.u64(c.timing.frame_received_ns);
    w.u64(c.timing.compute_ns);
    w.u64(c.timing.command_published_ns);
}

fn get_command(r: &mut Reader) -> Result<Command, WireError> {
    let tick = r.u64("command tick")?;
    let mut c = Command::idle(r.u32("command robot")?);
    c.tick = tick;
    for v in &mut c.report.values {
        *v = r.f64("command report")?;
    }
    c.wheels.left_cm_s = r.f64("command wheels")?;
    c.wheels.right_cm_s = r.f64("command wheels")?;
    c.range_and_bearing.payload = r.array("command rab payload")?;
    c.distance_scanner.drive = r.u8("command scanner drive")?;
    c.distance_scanner.value = r.f64("command scanner value")?;
    c.snapshot = SnapshotRef {
        len: r.u32("command snapshot")?,
        _reserved: 0,
        checksum: r.u64("command snapshot")?,
    };
    c.timing.frame_received_ns = r.u64("command timing")?;
    c.timing.compute_ns = r.u64("command timing")?;
    c.timing.command_published_ns = r.u64("command timing")?;
    Ok(c)
}

fn cause_code(c: LossCause) -> u8 {
    match c {
        LossCause::Died => 1,
        LossCause::Unresponsive => 2,
        LossCause::Killed => 3,
        LossCause::Respawned => 4,
        LossCause::CorruptSlot => 5,
        LossCause::HostLost => 6,
    }
}

fn cause_of(code: u8) -> Result<LossCause, WireError> {
    Ok(match code {
        1 => LossCause::Died,
        2 => LossCause::Unresponsive,
        3 => LossCause::Killed,
        4 => LossCause::Respawned,
        5 => LossCause::CorruptSlot,
        6 => LossCause::HostLost,
        other => return Err(bad(format!("loss cause {other} is none of the protocol's"))),
    })
}

/// The message as bytes.
pub fn encode(m: &Envelope) -> Vec<u8> {
    let mut w = Writer(Vec::with_capacity(256));
    w.bytes(&MAGIC);
    let kind = match &m.body {
        Body::Hello => KIND_HELLO,
        Body::Welcome { .. } => KIND_WELCOME,
        Body::Ready => KIND_READY,
        Body::Refused { .. } => KIND_REFUSED,
        Body::Frames { .. } => KIND_FRAMES,
        Body::Commands { .. } => KIND_COMMANDS,
        Body::End => KIND_END,
    };
    w.u8(kind);
    w.text(&m.run);
    w.text(&m.host);
    w.u64(m.epoch);
    w.u64(m.world_epoch);
    w.u64(m.tick);
    match &m.body {
        Body::Hello | Body::Ready | Body::End => {}
        Body::Welcome { spec } => w.text(spec),
        Body::Refused { reason } => w.text(reason),
        Body::Frames {
            kill,
            respawn,
            frames,
        } => {
            for list in [kill, respawn] {
                w.len(list.len());
                for r in list {
                    w.u32(*r);
                }
            }
            w.len(frames.len());
            for f in frames {
                put_frame(&mut w, f);
            }
        }
        Body::Commands {
            received_ns,
            sent_ns,
            answers,
        } => {
            w.u64(*received_ns);
            w.u64(*sent_ns);
            w.len(answers.len());
            for a in answers {
                match a {
                    Answer::Command { robot, command } => {
                        w.u8(ANSWER_COMMAND);
                        w.u32(*robot);
                        put_command(&mut w, command);
                    }
                    Answer::Lost {
                        robot,
                        cause,
                        detection_ms,
                    } => {
                        w.u8(ANSWER_LOST);
                        w.u32(*robot);
                        w.u8(cause_code(*cause));
                        w.f64(detection_ms.unwrap_or(f64::NAN));
                    }
                    Answer::Respawned {
                        robot,
                        command,
                        detection_ms,
                    } => {
                        w.u8(ANSWER_RESPAWNED);
                        w.u32(*robot);
                        put_command(&mut w, command);
                        w.f64(detection_ms.unwrap_or(f64::NAN));
                    }
                }
            }
        }
    }
    w.0
}

/// Decodes one message of at most `max_bytes` carrying at most `max_robots` frames or
/// answers. Checks the encoding only; whether the message belongs to the run is the
/// receiver's to decide.
pub fn decode(bytes: &[u8], max_bytes: usize, max_robots: usize) -> Result<Envelope, WireError> {
    if bytes.len() > max_bytes {
        return Err(bad(format!(
            "{} bytes, more than the limit of {max_bytes}",
            bytes.len()
        )));
    }
    let r = &mut Reader { buf: bytes, at: 0 };
    if r.take(4, "magic")? != MAGIC {
        return Err(bad("no chainsim host message (wrong magic)"));
    }
    let kind = r.u8("kind")?;
    let run = r.text("run id", MAX_NAME)?;
    let host = r.text("host", MAX_NAME)?;
    let epoch = r.u64("epoch")?;
    let world_epoch = r.u64("world epoch")?;
    let tick = r.u64("tick")?;
    let body = match kind {
        KIND_HELLO => Body::Hello,
        KIND_READY => Body::Ready,
        KIND_END => Body::End,
        KIND_WELCOME => Body::Welcome {
            spec: r.text("spec", crate::run::MAX_SPEC_BYTES)?,
        },
        KIND_REFUSED => Body::Refused {
            reason: r.text("reason", MAX_TEXT)?,
        },
        KIND_FRAMES => {
            let n = r.count("kills", max_robots, 4)?;
            let kill = (0..n)
                .map(|_| r.u32("kill"))
                .collect::<Result<Vec<_>, _>>()?;
            let n = r.count("respawns", max_robots, 4)?;
            let respawn = (0..n)
                .map(|_| r.u32("respawn"))
                .collect::<Result<Vec<_>, _>>()?;
            let n = r.count("frames", max_robots, 8)?;
            let frames = (0..n)
                .map(|_| get_frame(r))
                .collect::<Result<Vec<_>, _>>()?;
            Body::Frames {
                kill,
                respawn,
                frames,
            }
        }
        KIND_COMMANDS => {
            let received_ns = r.u64("received time")?;
            let sent_ns = r.u64("sent time")?;
            let n = r.count("answers", max_robots, 5)?;
            let mut answers = Vec::with_capacity(n);
            for _ in 0..n {
                let tag = r.u8("answer")?;
                let robot = r.u32("answer robot")?;
                answers.push(match tag {
                    ANSWER_COMMAND => Answer::Command {
                        robot,
                        command: get_command(r)?,
                    },
                    ANSWER_LOST => {
                        let cause = cause_of(r.u8("loss cause")?)?;
                        let ms = r.f64("detection time")?;
                        Answer::Lost {
                            robot,
                            cause,
                            detection_ms: ms.is_finite().then_some(ms),
                        }
                    }
                    ANSWER_RESPAWNED => {
                        let command = get_command(r)?;
                        let ms = r.f64("detection time")?;
                        Answer::Respawned {
                            robot,
                            command,
                            detection_ms: ms.is_finite().then_some(ms),
                        }
                    }
                    other => {
                        return Err(bad(format!(
                            "answer kind {other} is none of the protocol's"
                        )));
                    }
                });
            }
            Body::Commands {
                received_ns,
                sent_ns,
                answers,
            }
        }
        other => {
            return Err(bad(format!(
                "message kind {other} is none of the protocol's"
            )));
        }
    };
    if r.at != bytes.len() {
        return Err(bad(format!(
            "{} bytes left over after the message",
            bytes.len() - r.at
        )));
    }
    Ok(Envelope {
        run,
        host,
        epoch,
        world_epoch,
        tick,
        body,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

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
        assert!(bytes.len() < 2 * MAX_FRAME_BYTES);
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
            (good[..good.len() - 1].to_vec(), "truncated"),
            ([good.clone(), vec![0]].concat(), "left over"),
        ] {
            let e = decode(&bytes, 1 << 20, 10).unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
        let e = decode(&good, 10, 10).unwrap_err().to_string();
        assert!(e.contains("more than the limit of 10"), "{e}");
        let e = decode(&good, 1 << 20, 2).unwrap_err().to_string();
        assert!(e.contains("answers: 4 is more than the limit of 2"), "{e}");
        let mut m = encode(&Envelope {
            run: "r".into(),
            host: "h".into(),
            epoch: 1,
            world_epoch: 3,
            tick: 1,
            body: Body::Frames {
                kill: vec![],
                respawn: vec![],
                frames: vec![frame(1, 1)],
            },
        });
        // The short scanner's count, just after the ground sensors.
        let at = 4 + 1 + 5 + 5 + 24 + 4 + 4 + 4 + 8 + 4 + 4 + 24 * 16 + 4 * 8;
        m[at..at + 4].copy_from_slice(&13u32.to_le_bytes());
        let e = decode(&m, 1 << 20, 10).unwrap_err().to_string();
        assert!(
            e.contains("scanner readings: 13 is more than the limit of 12"),
            "{e}"
        );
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
    }
}
