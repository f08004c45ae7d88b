//! The Zenoh side of a run across hosts: how a session is opened, who may talk to it, and the
//! key expressions.
//!
//! Peer mode with explicit endpoints only: no multicast scouting and no gossip, so a session
//! meets exactly the endpoints it is given and nothing else on the network. The world
//! listens on its endpoint and connects to every host's; each bridge listens on its own and
//! connects to the world's, so whichever side starts first is found by the other (Zenoh keeps
//! trying in the background). The lease is short, so a peer that went quiet is dropped within
//! seconds rather than Zenoh's default ten.
//!
//! Who takes part is Zenoh's to enforce, not a scheme of ours: every link is TLS 1.3 with
//! mutual authentication (`transport_tls`, rustls), both sides' certificates signed by the
//! deployment's own CA (`launch hosts-keys`), so a peer without the deployment's keys never
//! completes a handshake, and nothing travels in clear. Which peer a certificate is, its
//! common name says ([`Peer::common_name`]), and Zenoh's access control holds each name to
//! its own keys ([`access_control`]): a host's certificate may publish only on that host's
//! keys and only to the world, the world's only on the run's keys, in both directions of
//! every link, whichever side dialled. So a bridge cannot speak for another host, and a
//! bridge takes messages from no one but a world. The names are checked this way rather
//! than by Zenoh's `verify_name_on_connect`, which would hold only the dialled side of a link
//! to an address in its certificate (a bridge may be dialled as well as dial, and a world
//! listening on 0.0.0.0 has no one address), and which proves nothing about which host a
//! peer is.

use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::Sender;
use std::time::Duration;

use base64::Engine;
use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, PrivateKeyDer, ServerName, UnixTime};
use zenoh::Wait;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::{Sample, SampleKind};

use crate::run::hosts::{HostsSecurity, read_bounded};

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

/// Every liveliness token of host `host`, whatever its epoch.
pub fn host_tokens(host: &str) -> String {
    format!("chainsim/alive/host/{host}/*")
}

/// The world's token of any run, as a bridge, which learns the run from its welcome, sees it.
pub const ANY_WORLD_TOKEN: &str = "chainsim/alive/world/*";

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

/// Who a peer of a run is: the world, or one host of its plan.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Peer {
    World,
    Host(String),
}

/// The files of one peer's keys, in the folder `launch hosts-keys` writes for it.
pub const CA_FILE: &str = "ca.pem";
pub const CERT_FILE: &str = "cert.pem";
pub const KEY_FILE: &str = "key.pem";
/// Largest key or certificate file read.
const MAX_PEM_BYTES: u64 = 64 << 10;

impl Peer {
    /// The common name of this peer's certificate. It has spaces, so it is no DNS name: no
    /// public CA signs it, and a certificate of a web server can never pass for a peer.
    pub fn common_name(&self) -> String {
        match self {
            Peer::World => "chainsim world".into(),
            Peer::Host(h) => format!("chainsim host {h}"),
        }
    }

    /// This peer's folder below the one `launch hosts-keys --out DIR` writes.
    pub fn folder(&self) -> PathBuf {
        match self {
            Peer::World => PathBuf::from("world"),
            Peer::Host(h) => Path::new("hosts").join(h),
        }
    }
}

impl std::fmt::Display for Peer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Peer::World => f.write_str("the world"),
            Peer::Host(h) => write!(f, "host {h}"),
        }
    }
}

/// One peer's keys, read and checked before any session opens: the deployment's CA, the
/// peer's certificate (signed by that CA, naming this peer) and its private key.
#[derive(Clone)]
pub struct Credentials {
    pub dir: PathBuf,
    ca: Vec<u8>,
    cert: Vec<u8>,
    key: Vec<u8>,
}

impl std::fmt::Debug for Credentials {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Credentials({})", self.dir.display())
    }
}

/// The crypto provider of Zenoh's TLS links, rustls on ring: the probe and the checks of the
/// keys use the same. rustls deprecates it for having no post-quantum key exchange, which
/// Zenoh's links (X25519 and the NIST curves, TLS 1.3) have none of either.
#[allow(deprecated)]
fn ring() -> rustls::crypto::CryptoProvider {
    rustls::crypto::ring::default_provider()
}

/// The common name of a DER certificate.
fn common_name_of(der: &[u8]) -> Option<String> {
    let (_, cert) = x509_parser::parse_x509_certificate(der).ok()?;
    let cn = cert.subject().iter_common_name().next()?;
    cn.as_str().ok().map(str::to_string)
}

/// The roots a peer trusts: the deployment's CA alone (no public CA).
fn roots(ca: &[CertificateDer<'static>]) -> Result<rustls::RootCertStore, String> {
    let mut roots = rustls::RootCertStore::empty();
    for c in ca {
        roots
            .add(c.clone())
            .map_err(|e| format!("not a CA certificate: {e}"))?;
    }
    Ok(roots)
}

fn certificates(bytes: &[u8]) -> Result<Vec<CertificateDer<'static>>, String> {
    let certs = CertificateDer::pem_slice_iter(bytes)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| format!("not PEM certificates: {e}"))?;
    if certs.is_empty() {
        return Err("holds no certificate (-----BEGIN CERTIFICATE-----)".into());
    }
    Ok(certs)
}

/// Whether `cert` chains to `roots` (now, for TLS use).
fn signed_by(
    cert: &CertificateDer<'_>,
    roots: &rustls::RootCertStore,
) -> Result<(), rustls::Error> {
    let parsed = rustls::server::ParsedCertificate::try_from(cert)?;
    rustls::client::verify_server_cert_signed_by_trust_anchor(
        &parsed,
        roots,
        &[],
        UnixTime::now(),
        ring().signature_verification_algorithms.all,
    )
}

impl Credentials {
    /// Reads `dir`'s [`CA_FILE`], [`CERT_FILE`] and [`KEY_FILE`] for peer `me`: each a
    /// regular file of bounded size, the certificate signed by the CA and naming `me`, the
    /// key the certificate's. Every error names the file.
    pub fn load(dir: &Path, me: &Peer) -> Result<Credentials, String> {
        let read = |name: &str| {
            let path = dir.join(name);
            read_bounded(&path, MAX_PEM_BYTES)
                .map(|b| (path.clone(), b))
                .map_err(|e| format!("keys of {me}: {}: {e}", path.display()))
        };
        let (ca_path, ca) = read(CA_FILE)?;
        let (cert_path, cert) = read(CERT_FILE)?;
        let (key_path, key) = read(KEY_FILE)?;
        let named = |path: &Path, e: String| format!("keys of {me}: {}: {e}", path.display());
        let ca_certs = certificates(&ca).map_err(|e| named(&ca_path, e))?;
        let roots = roots(&ca_certs).map_err(|e| named(&ca_path, e))?;
        let certs = certificates(&cert).map_err(|e| named(&cert_path, e))?;
        let private = PrivateKeyDer::from_pem_slice(&key)
            .map_err(|e| named(&key_path, format!("no private key in it: {e}")))?;
        let want = me.common_name();
        match common_name_of(&certs[0]) {
            Some(cn) if cn == want => {}
            Some(cn) => {
                return Err(named(
                    &cert_path,
                    format!(
                        "the certificate is {cn:?}'s, not {want:?}'s: the keys of another peer"
                    ),
                ));
            }
            None => {
                return Err(named(
                    &cert_path,
                    "the certificate has no common name".into(),
                ));
            }
        }
        signed_by(&certs[0], &roots).map_err(|e| {
            named(
                &cert_path,
                format!(
                    "not valid under {}: {e} (the keys of two deployments mixed, or expired?)",
                    ca_path.display()
                ),
            )
        })?;
        let signer = rustls::crypto::ring::sign::any_supported_type(&private)
            .map_err(|e| named(&key_path, format!("an unusable private key: {e}")))?;
        rustls::sign::CertifiedKey::new(certs, signer)
            .keys_match()
            .map_err(|e| {
                named(
                    &key_path,
                    format!("not the key of {}: {e}", cert_path.display()),
                )
            })?;
        Ok(Credentials {
            dir: dir.to_path_buf(),
            ca,
            cert,
            key,
        })
    }
}

/// How a session meets its peers, loaded.
#[derive(Clone, Debug)]
pub enum Security {
    /// Mutual TLS with these keys, each peer held to its own keys by access control.
    Tls(Credentials),
    /// Plain TCP: anyone who reaches the port is a peer ([`HostsSecurity::PLAIN_TCP_WARNING`]).
    PlainTcp,
}

impl Security {
    /// Loads `setting`'s keys for peer `me`.
    pub fn load(setting: &HostsSecurity, me: &Peer) -> Result<Security, String> {
        match setting {
            HostsSecurity::Tls { keys } => Credentials::load(keys, me).map(Security::Tls),
            HostsSecurity::PlainTcp => Ok(Security::PlainTcp),
        }
    }
}

/// What a session is: which peer, and which peers it talks to (for a bridge, the world; for
/// the world, its plan's hosts, in run `run`).
#[derive(Clone, Debug)]
pub struct Role {
    pub me: Peer,
    /// The hosts whose messages count: a bridge's own, or every host of the world's plan.
    pub hosts: Vec<String>,
    /// The run, when the session knows it (the world's); a bridge takes any run's world.
    pub run: Option<String>,
}

/// What may pass between the world and host `host`, as (message kind, key expression): what
/// the host sends, and what the world sends. A subscriber's or a liveliness subscriber's
/// declaration travels to the peer that publishes, so it is on the subscriber's side.
fn exchanges(host: &str, world_token: &str) -> [Vec<(&'static str, String)>; 2] {
    let from_host = vec![
        ("put", up_key(host)),
        ("liveliness_token", host_tokens(host)),
        ("declare_subscriber", down_key(host)),
        ("declare_liveliness_subscriber", world_token.to_string()),
        ("liveliness_query", world_token.to_string()),
    ];
    let from_world = vec![
        ("put", down_key(host)),
        ("liveliness_token", world_token.to_string()),
        ("declare_subscriber", up_key(host)),
        ("declare_liveliness_subscriber", host_tokens(host)),
        ("liveliness_query", host_tokens(host)),
    ];
    [from_host, from_world]
}

/// Zenoh's access control for `role` (see the module documentation): everything denied but
/// what each peer's certificate name may exchange with this session, in each direction.
pub fn access_control(role: &Role) -> serde_json::Value {
    let world_token = role
        .run
        .as_deref()
        .map_or_else(|| ANY_WORLD_TOKEN.to_string(), world_token);
    let mut rules = Vec::new();
    let mut subjects = Vec::new();
    let mut policies = Vec::new();
    for host in &role.hosts {
        let [from_host, from_world] = exchanges(host, &world_token);
        let (peer, ingress, egress) = match role.me {
            Peer::World => (Peer::Host(host.clone()), from_host, from_world),
            Peer::Host(_) => (Peer::World, from_world, from_host),
        };
        let subject = format!("peer-{host}");
        let mut ids = Vec::new();
        for (flow, list) in [("ingress", ingress), ("egress", egress)] {
            for (message, key) in list {
                let id = format!("{host}-{flow}-{message}");
                rules.push(serde_json::json!({
                    "id": id,
                    "permission": "allow",
                    "flows": [flow],
                    "messages": [message],
                    "key_exprs": [key],
                }));
                ids.push(id);
            }
        }
        subjects.push(serde_json::json!({
            "id": subject,
            "cert_common_names": [peer.common_name()],
        }));
        policies.push(serde_json::json!({ "rules": ids, "subjects": [subject] }));
    }
    serde_json::json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

/// Opens a peer session for `role` that listens on `listen` and connects to `connect`.
pub fn open(
    listen: &str,
    connect: &[String],
    security: &Security,
    role: &Role,
) -> Result<zenoh::Session, String> {
    if matches!(security, Security::PlainTcp) {
        tracing::warn!("{}", HostsSecurity::PLAIN_TCP_WARNING);
    }
    zenoh::open(config(listen, connect, security, role)?)
        .wait()
        .map_err(|e| format!("cannot open a Zenoh session listening on {listen}: {e}"))
}

/// The session's configuration (see the module documentation).
fn config(
    listen: &str,
    connect: &[String],
    security: &Security,
    role: &Role,
) -> Result<zenoh::Config, String> {
    let mut c = zenoh::Config::default();
    let lease = LEASE.as_millis().to_string();
    let mut settings: Vec<(String, String)> = [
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
    ]
    .map(|(k, v)| (k.to_string(), v))
    .to_vec();
    if let Security::Tls(keys) = security {
        // The keys go in as the bytes checked, so Zenoh never reads a file itself.
        let b64 = |bytes: &[u8]| {
            serde_json::to_string(&base64::engine::general_purpose::STANDARD.encode(bytes))
                .unwrap_or_default()
        };
        let tls = "transport/link/tls";
        settings.extend([
            (format!("{tls}/root_ca_certificate_base64"), b64(&keys.ca)),
            (format!("{tls}/listen_certificate_base64"), b64(&keys.cert)),
            (format!("{tls}/listen_private_key_base64"), b64(&keys.key)),
            (format!("{tls}/connect_certificate_base64"), b64(&keys.cert)),
            (format!("{tls}/connect_private_key_base64"), b64(&keys.key)),
            (format!("{tls}/enable_mtls"), "true".into()),
            (format!("{tls}/verify_name_on_connect"), "false".into()),
        ]);
        settings.push(("access_control".into(), access_control(role).to_string()));
    }
    for (key, value) in settings {
        c.insert_json5(&key, &value).map_err(|e| {
            let shown = if key.contains("tls/") {
                "(keys)"
            } else {
                &value
            };
            format!("Zenoh setting {key} = {shown}: {e}")
        })?;
    }
    Ok(c)
}

/// How long a [`probe`] waits for a connection, for the handshake, and for the peer's verdict
/// on this side's certificate.
const PROBE_WAIT: Duration = Duration::from_millis(1500);

/// A server certificate check for [`probe`]: signed by the deployment's CA and naming the
/// peer expected, as the session's own links and access control would hold it.
#[derive(Debug)]
struct ExpectPeer {
    roots: rustls::RootCertStore,
    name: String,
}

impl rustls::client::danger::ServerCertVerifier for ExpectPeer {
    fn verify_server_cert(
        &self,
        end_entity: &CertificateDer<'_>,
        _intermediates: &[CertificateDer<'_>],
        _server_name: &ServerName<'_>,
        _ocsp: &[u8],
        _now: UnixTime,
    ) -> Result<rustls::client::danger::ServerCertVerified, rustls::Error> {
        signed_by(end_entity, &self.roots)?;
        match common_name_of(end_entity) {
            Some(cn) if cn == self.name => {
                Ok(rustls::client::danger::ServerCertVerified::assertion())
            }
            cn => Err(rustls::Error::General(format!(
                "its certificate is {:?}'s, not {:?}'s",
                cn.unwrap_or_default(),
                self.name
            ))),
        }
    }

    fn verify_tls12_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &rustls::DigitallySignedStruct,
    ) -> Result<rustls::client::danger::HandshakeSignatureValid, rustls::Error> {
        rustls::crypto::verify_tls12_signature(
            message,
            cert,
            dss,
            &ring().signature_verification_algorithms,
        )
    }

    fn verify_tls13_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &rustls::DigitallySignedStruct,
    ) -> Result<rustls::client::danger::HandshakeSignatureValid, rustls::Error> {
        rustls::crypto::verify_tls13_signature(
            message,
            cert,
            dss,
            &ring().signature_verification_algorithms,
        )
    }

    fn supported_verify_schemes(&self) -> Vec<rustls::SignatureScheme> {
        ring().signature_verification_algorithms.supported_schemes()
    }
}

/// Dials `endpoint` as a session with `security` would, and says what stands in the way of
/// a link to `expect` there: nothing answers, the TLS handshake fails (and why: another
/// deployment's CA, another peer's certificate, an expired one), or the peer refuses this
/// side's certificate. `Ok`, saying what answered, when a link could form. For the errors at
/// a join timeout, which Zenoh, retrying in the background, never reports.
pub fn probe(endpoint: &str, security: &Security, expect: &Peer) -> Result<String, String> {
    let address = endpoint.split_once('/').map_or(endpoint, |(_, a)| a);
    let to = address
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve {endpoint}: {e}"))?
        .next()
        .ok_or_else(|| format!("{endpoint} resolves to nothing"))?;
    let mut socket = TcpStream::connect_timeout(&to, PROBE_WAIT)
        .map_err(|e| format!("nothing answers at {endpoint}: {e}"))?;
    let Security::Tls(keys) = security else {
        return Ok(format!(
            "a TCP port answers at {endpoint} (plain TCP tells no more; a bridge or world with \
             keys takes no plain TCP)"
        ));
    };
    let refused = |e: String| {
        let hint = if e.contains("UnknownIssuer") || e.contains("BadSignature") {
            " (its keys are another deployment's)"
        } else if e.contains("Expired") {
            " (run launch hosts-keys again)"
        } else {
            ""
        };
        format!("{endpoint}: the TLS handshake with {expect} failed: {e}{hint}")
    };
    let certs = certificates(&keys.cert).map_err(refused)?;
    let key = PrivateKeyDer::from_pem_slice(&keys.key).map_err(|e| refused(e.to_string()))?;
    let roots = roots(&certificates(&keys.ca).map_err(refused)?).map_err(refused)?;
    let verifier = ExpectPeer {
        roots,
        name: expect.common_name(),
    };
    let config = rustls::ClientConfig::builder_with_provider(Arc::new(ring()))
        .with_protocol_versions(&[&rustls::version::TLS13])
        .map_err(|e| refused(e.to_string()))?
        .dangerous()
        .with_custom_certificate_verifier(Arc::new(verifier))
        .with_client_auth_cert(certs, key)
        .map_err(|e| refused(e.to_string()))?;
    let name = ServerName::try_from("chainsim-peer").map_err(|e| refused(e.to_string()))?;
    let mut tls = rustls::ClientConnection::new(Arc::new(config), name)
        .map_err(|e| refused(e.to_string()))?;
    let _ = socket.set_read_timeout(Some(PROBE_WAIT));
    let _ = socket.set_write_timeout(Some(PROBE_WAIT));
    while tls.is_handshaking() {
        tls.complete_io(&mut socket)
            .map_err(|e| refused(e.to_string()))?;
    }
    // TLS 1.3 gives the server's verdict on the client's certificate after the handshake:
    // an alert, or (accepted) silence until the client speaks Zenoh.
    let verdict = rustls::Stream::new(&mut tls, &mut socket).read(&mut [0u8; 1]);
    let outcome = match verdict {
        Ok(0) => Err(format!(
            "{endpoint}: {expect} closed the connection after the handshake (it refused this \
             side's certificate?)"
        )),
        Ok(_) => Ok(format!("{expect} answers at {endpoint} with its keys")),
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
            ) =>
        {
            Ok(format!("{expect} answers at {endpoint} with its keys"))
        }
        Err(e) => Err(format!(
            "{endpoint}: {expect} refused this side's certificate: {e} (this side's keys are \
             not its deployment's?)"
        )),
    };
    tls.send_close_notify();
    let _ = tls.complete_io(&mut socket);
    let _ = socket.flush();
    outcome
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

    fn role(me: Peer, hosts: &[&str], run: Option<&str>) -> Role {
        Role {
            me,
            hosts: hosts.iter().map(|h| h.to_string()).collect(),
            run: run.map(str::to_string),
        }
    }

    #[test]
    fn the_configuration_takes_every_setting() {
        let world = role(Peer::World, &["a", "b"], Some("r1"));
        config(
            "tcp/127.0.0.1:7447",
            &["tcp/10.0.0.1:7447".into()],
            &Security::PlainTcp,
            &world,
        )
        .unwrap();
        // Zenoh checks the keys' settings and the access control's shape as it takes them.
        let keys = Security::Tls(Credentials {
            dir: "k".into(),
            ca: b"ca".to_vec(),
            cert: b"cert".to_vec(),
            key: b"key".to_vec(),
        });
        config(
            "tls/127.0.0.1:7447",
            &["tls/10.0.0.1:7447".into()],
            &keys,
            &world,
        )
        .unwrap();
        let bridge = role(Peer::Host("a".into()), &["a"], None);
        config(
            "tls/127.0.0.1:7448",
            &["tls/10.0.0.1:7447".into()],
            &keys,
            &bridge,
        )
        .unwrap();
    }

    #[test]
    fn each_peer_may_send_only_on_its_own_keys() {
        let acl = access_control(&role(Peer::World, &["a", "b"], Some("r1")));
        assert_eq!(acl["default_permission"], "deny");
        let subjects = acl["subjects"].as_array().unwrap();
        assert_eq!(subjects[1]["cert_common_names"][0], "chainsim host b");
        let allowed = |flow: &str, message: &str| -> Vec<String> {
            acl["rules"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|r| r["flows"][0] == flow && r["messages"][0] == message)
                .map(|r| r["key_exprs"][0].as_str().unwrap().to_string())
                .collect()
        };
        // The world takes from each host its own messages and token, and sends each its own.
        assert_eq!(allowed("ingress", "put"), [up_key("a"), up_key("b")]);
        assert_eq!(allowed("egress", "put"), [down_key("a"), down_key("b")]);
        assert_eq!(
            allowed("ingress", "liveliness_token"),
            [host_tokens("a"), host_tokens("b")]
        );
        assert_eq!(
            allowed("egress", "liveliness_token"),
            vec![world_token("r1"); 2]
        );
        let policy_b = &acl["policies"][1];
        assert_eq!(policy_b["subjects"][0], "peer-b");
        assert!(
            policy_b["rules"]
                .as_array()
                .unwrap()
                .iter()
                .all(|r| r.as_str().unwrap().starts_with("b-"))
        );
        // A bridge takes from the world alone, of any run, what is for it.
        let acl = access_control(&role(Peer::Host("a".into()), &["a"], None));
        assert_eq!(acl["subjects"][0]["cert_common_names"][0], "chainsim world");
        let rules = acl["rules"].as_array().unwrap();
        let ingress_put: Vec<_> = rules
            .iter()
            .filter(|r| r["flows"][0] == "ingress" && r["messages"][0] == "put")
            .collect();
        assert_eq!(ingress_put.len(), 1);
        assert_eq!(ingress_put[0]["key_exprs"][0], down_key("a"));
        assert!(
            rules
                .iter()
                .any(|r| r["flows"][0] == "ingress" && r["key_exprs"][0] == ANY_WORLD_TOKEN)
        );
    }

    #[test]
    fn a_probe_names_what_stands_in_the_way() {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .unwrap()
            .port();
        let e = probe(
            &format!("tls/127.0.0.1:{port}"),
            &Security::PlainTcp,
            &Peer::World,
        )
        .unwrap_err();
        assert!(
            e.contains("nothing answers") && e.contains(&port.to_string()),
            "{e}"
        );
        let e = probe(
            "tls/no-such-host.invalid:1",
            &Security::PlainTcp,
            &Peer::World,
        )
        .unwrap_err();
        assert!(e.contains("cannot resolve"), "{e}");
        assert_eq!(Peer::Host("a".into()).common_name(), "chainsim host a");
        assert_eq!(Peer::Host("a".into()).folder(), Path::new("hosts/a"));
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
