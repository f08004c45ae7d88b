//! Runs across hosts: a world (`launch run --hosts`) and one bridge per host (`launch host`),
//! with the keys of `launch hosts-keys`; what the tests of hosts and of devices share.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

use serde_json::Value;

use crate::{bin, scratch_dir, text};

/// Kills its processes however the test ends.
pub struct Reaper(pub Vec<Child>);

impl Drop for Reaper {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A port nobody listens on now (the kernel's pick), for loopback runs.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port()
}

pub struct Host {
    pub name: &'static str,
    /// `IP:port` the bridge listens on.
    pub address: String,
    /// The robots it runs, as a hosts file says them (`1-5`).
    pub robots: &'static str,
}

/// Two bridges on loopback, `a` with robots 1-5 and `b` with 6-10, each on a free port.
pub fn loopback_pair() -> [Host; 2] {
    [
        Host {
            name: "a",
            address: format!("127.0.0.1:{}", free_port()),
            robots: "1-5",
        },
        Host {
            name: "b",
            address: format!("127.0.0.1:{}", free_port()),
            robots: "6-10",
        },
    ]
}

pub fn hosts_file(run: &str, world: &str, hosts: &[Host]) -> PathBuf {
    let mut text = format!("world = \"tls/{world}\"\n");
    for h in hosts {
        text += &format!(
            "[[host]]\nname = \"{}\"\nendpoint = \"tls/{}\"\nrobots = \"{}\"\n",
            h.name, h.address, h.robots
        );
    }
    let path = scratch_dir("hosts").join(format!("{run}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The keys of one deployment for the hosts of `file` (`launch hosts-keys`), in a folder
/// named `tag`.
pub fn keys(run: &str, file: &Path, tag: &str) -> PathBuf {
    let out = scratch_dir("hosts").join(format!("{run}-{tag}-keys"));
    let _ = std::fs::remove_dir_all(&out);
    let made = Command::new(bin("launch"))
        .args(["hosts-keys", "--hosts"])
        .arg(file)
        .arg("--out")
        .arg(&out)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(made.status.success(), "launch hosts-keys:\n{}", text(&made));
    out
}

/// The `launch run` flags of the world's keys.
pub fn world_keys(keys: &Path) -> Vec<String> {
    vec![
        "--hosts-keys".into(),
        keys.join("world").display().to_string(),
    ]
}

/// The world's result once every bridge has left; a failed world or bridge panics with what
/// all of them said, since a bridge's output tells why a world gave up on its host.
pub fn result_with_bridges(world: &Output, json: &Path, bridges: Vec<Child>) -> Value {
    let bridges: Vec<Output> = bridges
        .into_iter()
        .map(|b| bridge_output(b, Duration::from_secs(30)))
        .collect();
    let all = || {
        let mut t = format!("world:\n{}", text(world));
        for (i, b) in bridges.iter().enumerate() {
            t += &format!("\nbridge {i} ({}):\n{}", b.status, text(b));
        }
        t
    };
    assert!(world.status.success(), "launch run failed:\n{}", all());
    assert!(
        bridges.iter().all(|b| b.status.success()),
        "a bridge failed:\n{}",
        all()
    );
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}

/// `launch host` for `host` with the keys in `keys`, under `wrap` (a command prefix: a
/// namespace to run in), and `extra` flags.
pub fn start_bridge(
    wrap: &[String],
    host: &Host,
    world: &str,
    keys: &Path,
    extra: &[&str],
) -> Child {
    let launch = bin("launch");
    let mut argv: Vec<String> = wrap.to_vec();
    argv.push(launch.display().to_string());
    argv.extend(
        [
            "host",
            "--name",
            host.name,
            "--listen",
            &format!("tls/{}", host.address),
            "--world",
            &format!("tls/{world}"),
            "--join-timeout",
            "30",
            "--hosts-keys",
            &keys.join("hosts").join(host.name).display().to_string(),
        ]
        .map(String::from),
    );
    argv.extend(extra.iter().map(|e| e.to_string()));
    Command::new(&argv[0])
        .args(&argv[1..])
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("a bridge starts")
}

/// Waits for a bridge to exit; its output.
pub fn bridge_output(child: Child, within: Duration) -> Output {
    let pid = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(within) {
        Ok(out) => out.expect("the bridge's output"),
        Err(_) => {
            let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
            panic!("bridge {pid} did not exit within {within:?}");
        }
    }
}
