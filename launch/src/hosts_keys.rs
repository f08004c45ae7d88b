//! The keys of a run across hosts: `launch hosts-keys` writes them, and the flags every peer
//! takes to use them (`--hosts-keys DIR`, or plain TCP asked for by name).
//!
//! One run of `hosts-keys` is one deployment: a new CA whose private key is never written
//! (it lives only while the command runs, so no file anywhere can sign another peer), and,
//! signed by it, one certificate and key for the world and for each host of the hosts file,
//! in a folder per peer to copy to that peer's machine. A peer's certificate names it
//! (`world::server::hosts::link::Peer::common_name`), which is what Zenoh's access control
//! holds it to; a peer with the keys of another run of `hosts-keys` fails every handshake.

use std::fs;
use std::io::Write;
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa,
    Issuer, KeyPair, KeyUsagePurpose,
};
use world::run::hosts::{HostsPlan, HostsSecurity};
use world::server::hosts::link::{CA_FILE, CERT_FILE, KEY_FILE, Peer};

/// How long the certificates are valid: two years from the day they are made.
const VALID_DAYS: i64 = 730;

/// How this peer's Zenoh session meets the others in a run across hosts.
#[derive(Args, Clone, Debug, Default)]
pub struct LinkArgs {
    /// This machine's keys for a run across hosts: its folder of `launch hosts-keys --out`'s
    /// (`world/` on the world's machine, `hosts/NAME/` on host NAME's). Every link is then
    /// TLS with mutual authentication, and endpoints are `tls/ADDRESS:PORT`.
    #[arg(long, value_name = "DIR", conflicts_with = "hosts_plain_tcp")]
    pub hosts_keys: Option<PathBuf>,
    /// Plain TCP instead (`tcp/ADDRESS:PORT` endpoints): no peer is authenticated and nothing
    /// is encrypted, so anyone who reaches the ports can read the run, take a host's place or
    /// run programs on a host. Only on a network nobody else can reach.
    #[arg(long)]
    pub hosts_plain_tcp: bool,
}

impl LinkArgs {
    /// The security these flags ask for, or what to give: keys unless plain TCP is asked for.
    pub fn security(&self) -> Result<HostsSecurity, String> {
        match (&self.hosts_keys, self.hosts_plain_tcp) {
            (Some(dir), _) => Ok(HostsSecurity::Tls {
                keys: std::path::absolute(dir)
                    .map_err(|e| format!("--hosts-keys {}: {e}", dir.display()))?,
            }),
            (None, true) => Ok(HostsSecurity::PlainTcp),
            (None, false) => Err(
                "a run across hosts needs this machine's keys: --hosts-keys DIR \
                 (`launch hosts-keys` writes them; docs/hosts.md), or, authenticating no one, \
                 --hosts-plain-tcp"
                    .into(),
            ),
        }
    }

    /// Whether either flag is given.
    pub fn given(&self) -> bool {
        self.hosts_keys.is_some() || self.hosts_plain_tcp
    }
}

#[derive(Args, Debug)]
pub struct HostsKeysArgs {
    /// The run's hosts file: a key for each of its hosts, and one for the world.
    #[arg(long, value_name = "HOSTS.toml")]
    pub hosts: PathBuf,
    /// The folder to write (new or empty): `world/` and `hosts/NAME/`, each with ca.pem,
    /// cert.pem and key.pem.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

pub fn main(args: HostsKeysArgs) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let plan = HostsPlan::load(&args.hosts)?;
    for h in &plan.hosts {
        world::run::hosts::check_name(&h.name)
            .map_err(|e| format!("hosts file {}: {e}", args.hosts.display()))?;
    }
    let peers: Vec<Peer> = std::iter::once(Peer::World)
        .chain(plan.hosts.iter().map(|h| Peer::Host(h.name.clone())))
        .collect();
    write_keys(&args.out, &peers)?;
    println!(
        "keys for the world and {} hosts in {}: copy {} to the world's machine and {} to each \
         host's (the key files only to their own machine)",
        plan.hosts.len(),
        args.out.display(),
        args.out.join(Peer::World.folder()).display(),
        args.out.join("hosts/NAME").display(),
    );
    Ok(ExitCode::SUCCESS)
}

/// `now + days`, for a certificate's validity.
fn days_from_now(days: i64) -> Result<time::OffsetDateTime, String> {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_err(|e| format!("the clock is before 1970: {e}"))?
        .as_secs() as i64;
    time::OffsetDateTime::from_unix_timestamp(now + days * 86_400).map_err(|e| e.to_string())
}

fn named(cn: &str) -> DistinguishedName {
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, cn);
    dn
}

/// One deployment's keys for `peers` in `out` (see the module documentation).
pub fn write_keys(out: &Path, peers: &[Peer]) -> Result<(), String> {
    if out.exists() {
        let empty = fs::read_dir(out)
            .map_err(|e| format!("--out {}: {e}", out.display()))?
            .next()
            .is_none();
        if !empty {
            return Err(format!(
                "--out {}: not empty; keys are never written over (a new folder makes a new \
                 deployment)",
                out.display()
            ));
        }
    }
    let err = |e: rcgen::Error| format!("cannot make the keys: {e}");
    let not_before = days_from_now(-1)?;
    let not_after = days_from_now(VALID_DAYS)?;
    let ca_key = KeyPair::generate().map_err(err)?;
    let mut ca = CertificateParams::new(Vec::<String>::new()).map_err(err)?;
    // Named by its own key, so that a certificate of another deployment is one of an issuer
    // this one does not know, and a handshake says so.
    let id = blake3::hash(ca_key.public_key_raw()).to_hex();
    ca.distinguished_name = named(&format!("chainsim deployment CA {}", &id[..16]));
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    ca.not_before = not_before;
    ca.not_after = not_after;
    let ca_pem = ca.self_signed(&ca_key).map_err(err)?.pem();
    let issuer = Issuer::new(ca, ca_key);
    for peer in peers {
        let key = KeyPair::generate().map_err(err)?;
        let mut p = CertificateParams::new(Vec::<String>::new()).map_err(err)?;
        p.distinguished_name = named(&peer.common_name());
        p.is_ca = IsCa::ExplicitNoCa;
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        // Every peer both listens and dials.
        p.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        p.not_before = not_before;
        p.not_after = not_after;
        let cert = p.signed_by(&key, &issuer).map_err(err)?;
        let dir = out.join(peer.folder());
        fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(&dir)
            .map_err(|e| format!("cannot make {}: {e}", dir.display()))?;
        write_new(&dir.join(CA_FILE), ca_pem.as_bytes(), 0o644)?;
        write_new(&dir.join(CERT_FILE), cert.pem().as_bytes(), 0o644)?;
        write_new(&dir.join(KEY_FILE), key.serialize_pem().as_bytes(), 0o600)?;
    }
    Ok(())
}

/// Writes a new file (never one that exists) with permissions `mode`.
fn write_new(path: &Path, bytes: &[u8], mode: u32) -> Result<(), String> {
    fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .open(path)
        .and_then(|mut f| f.write_all(bytes).and_then(|()| f.sync_all()))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use world::server::hosts::link::Credentials;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("chainsim-keys-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn every_peer_gets_keys_that_load_and_name_it() {
        let out = scratch("load");
        let other = scratch("other");
        let peers = [Peer::World, Peer::Host("alpha".into())];
        write_keys(&out, &peers).unwrap();
        write_keys(&other, &peers).unwrap();
        for p in &peers {
            Credentials::load(&out.join(p.folder()), p).unwrap();
        }
        // Alpha's keys are not the world's.
        let alpha = out.join(Peer::Host("alpha".into()).folder());
        let e = Credentials::load(&alpha, &Peer::World).unwrap_err();
        assert!(e.contains("cert.pem") && e.contains("another peer"), "{e}");
        // Another deployment's CA does not sign this one's certificates.
        fs::copy(other.join("world/ca.pem"), out.join("world/ca.pem")).unwrap();
        let e = Credentials::load(&out.join("world"), &Peer::World).unwrap_err();
        assert!(
            e.contains("cert.pem") && e.contains("not valid under"),
            "{e}"
        );
        // Keys are never written over.
        let e = write_keys(&out, &peers).unwrap_err();
        assert!(e.contains("not empty"), "{e}");
        let mode = fs::metadata(alpha.join(KEY_FILE)).unwrap().permissions();
        assert_eq!(
            std::os::unix::fs::PermissionsExt::mode(&mode) & 0o777,
            0o600
        );
        fs::remove_file(alpha.join(KEY_FILE)).unwrap();
        let e = Credentials::load(&alpha, &Peer::Host("alpha".into())).unwrap_err();
        assert!(e.contains("key.pem") && e.contains("No such file"), "{e}");
        // A key that is not the certificate's.
        fs::copy(other.join("hosts/alpha/key.pem"), alpha.join(KEY_FILE)).unwrap();
        let e = Credentials::load(&alpha, &Peer::Host("alpha".into())).unwrap_err();
        assert!(e.contains("key.pem") && e.contains("not the key of"), "{e}");
        fs::remove_dir_all(&out).unwrap();
        fs::remove_dir_all(&other).unwrap();
    }
}
