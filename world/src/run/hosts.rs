//! Which robots run on which host: the hosts file of `launch run --hosts HOSTS.toml`.
//!
//! ```toml
//! # Where the world listens; every bridge connects here.
//! world = "tls/10.0.0.1:7447"
//!
//! [[host]]
//! name = "alpha"
//! endpoint = "tls/10.0.0.2:7447"   # where this host's bridge listens
//! robots = "1-25"
//!
//! [[host]]
//! name = "beta"
//! endpoint = "tls/10.0.0.3:7447"
//! robots = "26-50"
//! ```
//!
//! Pure data, checked here: the world and every bridge read the same plan from the run's
//! spec, so a robot can never be served twice or by nobody. How the peers prove who they are
//! ([`HostsSecurity`]) is not part of the plan: each machine has its own keys.

use std::io::Read;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Longest host name: it goes into the local run id of the host's agents.
pub const MAX_HOST_NAME: usize = 16;

/// Largest hosts file [`HostsPlan::load`] reads: ten thousand hosts' lines fit.
pub const MAX_HOSTS_FILE_BYTES: u64 = 1 << 20;

/// How the Zenoh sessions of a run across hosts meet. Mutual TLS unless plain TCP is asked
/// for by name: a session on plain TCP takes messages from anyone who reaches its port.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum HostsSecurity {
    /// Mutual TLS with the deployment's keys (`launch hosts-keys`): the folder holding this
    /// peer's certificate and key and the deployment's CA.
    Tls { keys: PathBuf },
    /// Plain TCP (`--hosts-plain-tcp`): no peer authenticated, nothing encrypted.
    PlainTcp,
}

impl HostsSecurity {
    /// The endpoint scheme of this security: `tls` or `tcp`.
    pub fn scheme(&self) -> &'static str {
        match self {
            HostsSecurity::Tls { .. } => "tls",
            HostsSecurity::PlainTcp => "tcp",
        }
    }

    /// Holds endpoint `endpoint` (named `what` in errors) to this security: `tls/` with
    /// keys, `tcp/` only when plain TCP was asked for.
    pub fn check_endpoint(&self, what: &str, endpoint: &str) -> Result<(), String> {
        check_endpoint(what, endpoint)?;
        let scheme = endpoint.split('/').next().unwrap_or_default();
        match (self, scheme) {
            (HostsSecurity::Tls { .. }, "tls") | (HostsSecurity::PlainTcp, "tcp") => Ok(()),
            (HostsSecurity::Tls { .. }, _) => Err(format!(
                "{what} {endpoint:?} is plain TCP: with keys every endpoint is tls/ADDRESS:PORT \
                 (plain TCP only with --hosts-plain-tcp, which authenticates no one)"
            )),
            (HostsSecurity::PlainTcp, _) => Err(format!(
                "{what} {endpoint:?}: plain TCP was asked for (--hosts-plain-tcp), so every \
                 endpoint is tcp/ADDRESS:PORT"
            )),
        }
    }

    /// The warning a plain-TCP session prints: what it gives up.
    pub const PLAIN_TCP_WARNING: &'static str = "PLAIN TCP: no peer is authenticated and \
        nothing is encrypted; anyone who reaches these ports can read the run, join it as a host \
        or feed it messages. Use keys (launch hosts-keys) on any network you do not own alone.";
}

/// One host of a run.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostPlan {
    pub name: String,
    /// The Zenoh endpoint its bridge listens on (`tcp/ADDRESS:PORT`).
    pub endpoint: String,
    /// Its robots' ids, ascending.
    #[serde(with = "robot_ranges")]
    pub robots: Vec<u32>,
}

/// Every host of a run, and where the world listens.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostsPlan {
    /// The world's Zenoh endpoint (`tcp/ADDRESS:PORT`).
    pub world: String,
    #[serde(rename = "host")]
    pub hosts: Vec<HostPlan>,
}

impl HostsPlan {
    /// Reads a hosts file: a regular file of at most [`MAX_HOSTS_FILE_BYTES`], TOML, every
    /// key checked ([`HostsPlan::check`] needs the robot count and comes later).
    pub fn load(path: &Path) -> Result<HostsPlan, String> {
        let named = |e: String| format!("hosts file {}: {e}", path.display());
        let text = read_bounded(path, MAX_HOSTS_FILE_BYTES).map_err(named)?;
        let text = String::from_utf8(text).map_err(|_| named("not UTF-8 text".into()))?;
        HostsPlan::from_toml(&text).map_err(named)
    }

    pub fn from_toml(text: &str) -> Result<HostsPlan, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }

    /// The host that serves robot `robot`.
    pub fn host_of(&self, robot: u32) -> Option<&HostPlan> {
        self.hosts
            .iter()
            .find(|h| h.robots.binary_search(&robot).is_ok())
    }

    pub fn host(&self, name: &str) -> Option<&HostPlan> {
        self.hosts.iter().find(|h| h.name == name)
    }

    /// Holds the plan to a run of `robots` robots: valid names and endpoints, every robot on
    /// exactly one host.
    pub fn check(&self, robots: u32) -> Result<(), String> {
        check_endpoint("world", &self.world)?;
        if self.hosts.is_empty() {
            return Err("no [[host]]: a run across hosts needs one at least".into());
        }
        let mut owner = vec![None::<&str>; robots as usize];
        for (i, h) in self.hosts.iter().enumerate() {
            check_name(&h.name)?;
            if self.hosts[..i].iter().any(|o| o.name == h.name) {
                return Err(format!("host {:?} is named twice", h.name));
            }
            check_endpoint(&format!("host {:?}: endpoint", h.name), &h.endpoint)?;
            if h.robots.is_empty() {
                return Err(format!("host {:?} has no robots", h.name));
            }
            for &r in &h.robots {
                let slot = owner.get_mut((r as usize).wrapping_sub(1)).ok_or_else(|| {
                    format!(
                        "host {:?}: robot {r} does not exist (robots are 1..={robots})",
                        h.name
                    )
                })?;
                if let Some(other) = slot {
                    return Err(format!(
                        "robot {r} is on host {other:?} and on {:?}",
                        h.name
                    ));
                }
                *slot = Some(&h.name);
            }
        }
        let missing: Vec<String> = owner
            .iter()
            .enumerate()
            .filter(|(_, o)| o.is_none())
            .map(|(i, _)| (i + 1).to_string())
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "robots {} are on no host: every robot of a run across hosts needs one",
                missing.join(", ")
            ));
        }
        Ok(())
    }
}

/// The bytes of regular file `path`, at most `limit` of them: a device, a FIFO or a file that
/// grows without end is refused, never read without bound.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("cannot open it: {e}"))?;
    let meta = file
        .metadata()
        .map_err(|e| format!("cannot read it: {e}"))?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read it: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!("longer than the limit of {limit} bytes"));
    }
    Ok(bytes)
}

/// A host's name: 1 to [`MAX_HOST_NAME`] ASCII letters, digits, `-` or `_`, since it goes
/// into key expressions, file names and certificates.
pub fn check_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= MAX_HOST_NAME
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(format!(
            "host name {name:?} must be 1 to {MAX_HOST_NAME} ASCII letters, digits, '-' or '_'"
        ))
    }
}

/// `tls/ADDRESS:PORT` or `tcp/ADDRESS:PORT` with a port: the two kinds of endpoint the
/// build has ([`HostsSecurity::check_endpoint`] says which one a run takes).
pub fn check_endpoint(what: &str, endpoint: &str) -> Result<(), String> {
    let refuse = |why: &str| {
        Err(format!(
            "{what} {endpoint:?}: {why} (want tls/ADDRESS:PORT)"
        ))
    };
    let Some(rest) = endpoint
        .strip_prefix("tls/")
        .or_else(|| endpoint.strip_prefix("tcp/"))
    else {
        return refuse("not a TLS or TCP endpoint");
    };
    let Some((addr, port)) = rest.rsplit_once(':') else {
        return refuse("no port");
    };
    if addr.is_empty() || port.parse::<u16>().is_err() {
        return refuse("no address or no valid port");
    }
    if rest.contains(['#', '?', ' ', ',', '"']) {
        return refuse("not a plain address");
    }
    Ok(())
}

/// Whether endpoint `endpoint`'s address resolves, so that a name nobody knows is named at
/// once instead of being retried for ever.
pub fn resolve_endpoint(what: &str, endpoint: &str) -> Result<(), String> {
    use std::net::ToSocketAddrs;
    check_endpoint(what, endpoint)?;
    let address = endpoint.split_once('/').map_or(endpoint, |(_, a)| a);
    match address.to_socket_addrs().map(|mut found| found.next()) {
        Ok(Some(_)) => Ok(()),
        Ok(None) => Err(format!(
            "{what} {endpoint:?}: the address resolves to nothing"
        )),
        Err(e) => Err(format!(
            "{what} {endpoint:?}: cannot resolve the address: {e}"
        )),
    }
}

/// Robot ids as text: `"1-5,9"`.
mod robot_ranges {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(robots: &[u32], out: S) -> Result<S::Ok, S::Error> {
        out.serialize_str(&super::format_ranges(robots))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(input: D) -> Result<Vec<u32>, D::Error> {
        let text = String::deserialize(input)?;
        super::parse_ranges(&text).map_err(serde::de::Error::custom)
    }
}

/// Parses `"1-5,9"` into ascending ids, each once.
pub fn parse_ranges(text: &str) -> Result<Vec<u32>, String> {
    let mut ids = Vec::new();
    for part in text.split(',').map(str::trim) {
        let id = |s: &str| {
            s.trim()
                .parse::<u32>()
                .ok()
                .filter(|&n| (1..=crate::sim::limits::MAX_AGENT_ROBOTS).contains(&n))
                .ok_or_else(|| format!("robots {text:?}: {s:?} is no robot id"))
        };
        let (a, b) = match part.split_once('-') {
            Some((a, b)) => (id(a)?, id(b)?),
            None => (id(part)?, id(part)?),
        };
        if a > b {
            return Err(format!("robots {text:?}: range {part:?} runs backwards"));
        }
        ids.extend(a..=b);
    }
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("robots {text:?}: robot {} twice", w[0]));
    }
    Ok(ids)
}

/// The inverse of [`parse_ranges`].
pub fn format_ranges(ids: &[u32]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            ids[i].to_string()
        } else {
            format!("{}-{}", ids[i], ids[j])
        });
        i = j + 1;
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO: &str = r#"
        world = "tcp/127.0.0.1:7447"
        [[host]]
        name = "alpha"
        endpoint = "tcp/127.0.0.1:7448"
        robots = "1-3,7"
        [[host]]
        name = "beta"
        endpoint = "tcp/127.0.0.1:7449"
        robots = "4-6"
    "#;

    #[test]
    fn a_plan_reads_and_checks() {
        let p = HostsPlan::from_toml(TWO).unwrap();
        assert_eq!(p.hosts[0].robots, [1, 2, 3, 7]);
        p.check(7).unwrap();
        assert_eq!(p.host_of(7).unwrap().name, "alpha");
        assert_eq!(p.host_of(5).unwrap().name, "beta");
        let back: HostsPlan = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
        assert_eq!(format_ranges(&[1, 2, 3, 5, 7, 8]), "1-3,5,7-8");
    }

    #[test]
    fn bad_plans_are_named() {
        let p = HostsPlan::from_toml(TWO).unwrap();
        let e = p.check(8).unwrap_err();
        assert!(e.contains("robots 8 are on no host"), "{e}");
        let e = p.check(6).unwrap_err();
        assert!(e.contains("robot 7 does not exist"), "{e}");
        for (from, to, want) in [
            (
                "\"4-6\"",
                "\"3-6\"",
                "robot 3 is on host \"alpha\" and on \"beta\"",
            ),
            ("beta", "alpha", "named twice"),
            ("7449", "x", "no valid port"),
            ("tcp/127.0.0.1:7447", "udp/1:2", "not a TLS or TCP endpoint"),
            ("\"beta\"", "\"no good\"", "host name"),
        ] {
            let p = HostsPlan::from_toml(&TWO.replacen(from, to, 1)).unwrap();
            let e = p.check(7).unwrap_err();
            assert!(e.contains(want), "{from} -> {to}: {e}");
        }
        for (text, want) in [("5-2", "backwards"), ("1,1", "twice"), ("0", "no robot id")] {
            assert!(parse_ranges(text).unwrap_err().contains(want), "{text}");
        }
        let e =
            HostsPlan::from_toml(&TWO.replace("robots = \"4-6\"", "robots = \"x\"")).unwrap_err();
        assert!(e.contains("\"x\" is no robot id"), "{e}");
        let e = HostsPlan::from_toml(&format!("{TWO}\nport = 1")).unwrap_err();
        assert!(e.contains("unknown field"), "{e}");
    }

    #[test]
    fn an_endpoint_matches_the_security() {
        let tls = HostsSecurity::Tls { keys: "k".into() };
        tls.check_endpoint("world", "tls/10.0.0.1:7447").unwrap();
        let e = tls
            .check_endpoint("world", "tcp/10.0.0.1:7447")
            .unwrap_err();
        assert!(
            e.contains("is plain TCP") && e.contains("--hosts-plain-tcp"),
            "{e}"
        );
        let plain = HostsSecurity::PlainTcp;
        plain.check_endpoint("world", "tcp/10.0.0.1:7447").unwrap();
        let e = plain
            .check_endpoint("world", "tls/10.0.0.1:7447")
            .unwrap_err();
        assert!(e.contains("tcp/ADDRESS:PORT"), "{e}");
        resolve_endpoint("--world", "tls/127.0.0.1:7447").unwrap();
        let e = resolve_endpoint("--world", "tls/no-such-host.invalid:7447").unwrap_err();
        assert!(
            e.contains("--world") && e.contains("no-such-host.invalid") && e.contains("resolve"),
            "{e}"
        );
        for bad in ["a b", "", "seventeen-letters", "a/b", "é"] {
            assert!(check_name(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn a_hosts_file_is_read_with_a_bound() {
        let e = HostsPlan::load(Path::new("/dev/zero")).unwrap_err();
        assert!(
            e.contains("/dev/zero") && e.contains("not a regular file"),
            "{e}"
        );
        let dir = std::env::temp_dir().join(format!("chainsim-hosts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let link = dir.join("zero.toml");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let through_link = HostsPlan::load(&link).unwrap_err();
        let big = dir.join("big.toml");
        std::fs::write(&big, vec![b'#'; MAX_HOSTS_FILE_BYTES as usize + 1]).unwrap();
        let too_big = HostsPlan::load(&big).unwrap_err();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(
            through_link.contains("not a regular file"),
            "{through_link}"
        );
        assert!(too_big.contains("longer than the limit"), "{too_big}");
    }
}
