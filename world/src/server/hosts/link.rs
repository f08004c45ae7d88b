//! The Zenoh side of a run across hosts: how a session is opened, and the key expressions.
//!
//! Peer mode with explicit TCP endpoints only: no multicast scouting and no gossip, so a
//! session meets exactly the endpoints it is given and nothing else on the network. The world
//! listens on its endpoint and connects to every host's; each bridge listens on its own and
//! connects to the world's, so whichever side starts first is found by the other (Zenoh keeps
//! trying in the background). The lease is short, so a peer that went quiet is dropped within
//! seconds rather than Zenoh's default ten.

use std::sync::mpsc::Sender;
use std::time::Duration;

use zenoh::Wait;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::{Sample, SampleKind};

/// A peer that sends nothing (not even Zenoh's keep-alives) for this long is gone.
pub const LEASE: Duration = Duration::from_millis(3000);

/// What a session's subscribers pass to the thread that waits.
#[derive(Debug)]
pub enum Incoming {
    /// A message on a run's key, with the host its key names.
    Message { host: String, bytes: Vec<u8> },
    /// A liveliness token was withdrawn: its owner's session ended.
    Gone { key: String },
}

/// A host's messages to the world.
pub fn up_key(host: &str) -> String {
    format!("chainsim/hosts/{host}/up")
}

/// The world's messages to a host.
pub fn down_key(host: &str) -> String {
    format!("chainsim/hosts/{host}/down")
}

/// A bridge's liveliness token for one epoch.
pub fn host_token(host: &str, epoch: u64) -> String {
    format!("chainsim/alive/host/{host}/{epoch:016x}")
}

/// The world's liveliness token for run `run`.
pub fn world_token(run: &str) -> String {
    format!("chainsim/alive/world/{run}")
}

/// The host a key of [`up_key`], [`down_key`] or [`host_token`]'s form names.
pub fn host_of_key(key: &str) -> Option<&str> {
    let rest = key
        .strip_prefix("chainsim/hosts/")
        .or_else(|| key.strip_prefix("chainsim/alive/host/"))?;
    rest.split('/').next()
}

/// The epoch in a key of [`host_token`]'s form.
pub fn epoch_of_token(key: &str) -> Option<u64> {
    let rest = key.strip_prefix("chainsim/alive/host/")?;
    let (_, epoch) = rest.split_once('/')?;
    u64::from_str_radix(epoch, 16).ok()
}

fn json_list(items: &[String]) -> String {
    serde_json::to_string(items).unwrap_or_else(|_| "[]".into())
}

/// Opens a peer session that listens on `listen` and connects to `connect`.
pub fn open(listen: &str, connect: &[String]) -> Result<zenoh::Session, String> {
    zenoh::open(config(listen, connect)?)
        .wait()
        .map_err(|e| format!("cannot open a Zenoh session listening on {listen}: {e}"))
}

/// The session's configuration (see the module documentation).
fn config(listen: &str, connect: &[String]) -> Result<zenoh::Config, String> {
    let mut c = zenoh::Config::default();
    let lease = LEASE.as_millis().to_string();
    let settings = [
        ("mode", r#""peer""#.to_string()),
        ("listen/endpoints", json_list(&[listen.to_string()])),
        ("connect/endpoints", json_list(connect)),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
        (
            "connect/retry",
            r#"{"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}"#.into(),
        ),
        ("transport/link/tx/lease", lease),
    ];
    for (key, value) in settings {
        c.insert_json5(key, &value)
            .map_err(|e| format!("Zenoh setting {key} = {value}: {e}"))?;
    }
    Ok(c)
}

/// A publisher for the lockstep: never drops a message under load (it waits), and sends each
/// at once rather than batching it with the next.
pub fn publisher(session: &zenoh::Session, key: String) -> Result<Publisher<'static>, String> {
    session
        .declare_publisher(key.clone())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(|e| format!("cannot publish on {key}: {e}"))
}

/// Passes every message on `key` (which may hold wildcards) to `to`.
pub fn subscribe(
    session: &zenoh::Session,
    key: &str,
    to: Sender<Incoming>,
) -> Result<Subscriber<()>, String> {
    session
        .declare_subscriber(key.to_string())
        .callback(move |s: Sample| {
            let host = host_of_key(s.key_expr().as_str())
                .unwrap_or_default()
                .to_string();
            let bytes = s.payload().to_bytes().into_owned();
            let _ = to.send(Incoming::Message { host, bytes });
        })
        .wait()
        .map_err(|e| format!("cannot subscribe to {key}: {e}"))
}

/// Passes every withdrawal of a liveliness token on `key` to `to`.
pub fn watch_tokens(
    session: &zenoh::Session,
    key: &str,
    to: Sender<Incoming>,
) -> Result<Subscriber<()>, String> {
    session
        .liveliness()
        .declare_subscriber(key.to_string())
        .callback(move |s: Sample| {
            if s.kind() == SampleKind::Delete {
                let _ = to.send(Incoming::Gone {
                    key: s.key_expr().as_str().to_string(),
                });
            }
        })
        .wait()
        .map_err(|e| format!("cannot watch liveliness on {key}: {e}"))
}

/// Publishes `bytes`, naming `what` in the error.
pub fn put(p: &Publisher<'static>, bytes: Vec<u8>, what: &str) -> Result<(), String> {
    p.put(bytes)
        .wait()
        .map_err(|e| format!("cannot send {what}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_configuration_takes_every_setting() {
        config("tcp/127.0.0.1:7447", &["tcp/10.0.0.1:7447".into()]).unwrap();
    }

    #[test]
    fn keys_name_their_host_and_epoch() {
        assert_eq!(host_of_key(&up_key("alpha")), Some("alpha"));
        assert_eq!(host_of_key(&down_key("b-2")), Some("b-2"));
        let t = host_token("alpha", 0xdead);
        assert_eq!(host_of_key(&t), Some("alpha"));
        assert_eq!(epoch_of_token(&t), Some(0xdead));
        assert_eq!(epoch_of_token(&world_token("r")), None);
        assert_eq!(host_of_key("other/key"), None);
    }
}
