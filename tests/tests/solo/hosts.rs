//! Runs across hosts end to end: a world (`launch run --hosts`) and one bridge per host
//! (`launch host`), each with its agents, over Zenoh with the keys of `launch hosts-keys`.
//! The digest must equal the in-process run's; a host's faults must cost that host's robots
//! and nothing else; a peer without the run's keys, or with another deployment's, or with a
//! key of the deployment used for what it is not, changes nothing.
//!
//! The simulated hosts are network namespaces made by the test (veth pairs with addresses of
//! the test's own namespaces only), each bridge in a private mount namespace with its own
//! /dev/shm and /tmp/iceoryx2, so that nothing but the network is shared. The namespaces are
//! named with the run id and removed however the test ends.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::serial;
use chainsim_tests::hosts::{
    Host, Reaper, bridge_output, free_port, hosts_file, keys, loopback_pair, result_with_bridges,
    start_bridge, world_keys,
};
use chainsim_tests::{bin, leftover_files, leftover_processes, run_id, scratch_dir, text};
use serde_json::Value;
use world::server::hosts::link;
use world::server::hosts::wire::{self, Body, Envelope};

fn run_flags(run: &str, robots: u32, ticks: u64, seed: u64) -> Vec<String> {
    [
        "run",
        "--until",
        "never",
        "--quiet",
        "--robots",
        &robots.to_string(),
        "--max-ticks",
        &ticks.to_string(),
        "--seed",
        &seed.to_string(),
        "--run-id",
        run,
    ]
    .map(String::from)
    .to_vec()
}

fn json_of(out: &Output, json: &PathBuf) -> Value {
    assert!(out.status.success(), "launch run failed:\n{}", text(out));
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}

/// The in-process oracle's result for the same run.
fn oracle(run: &str, robots: u32, ticks: u64, seed: u64) -> Value {
    let json = scratch_dir("hosts").join(format!("{run}-inproc.json"));
    let out = Command::new(bin("launch"))
        .args(run_flags(run, robots, ticks, seed))
        .args(["--transport", "inproc", "--json"])
        .arg(&json)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    json_of(&out, &json)
}

/// Nothing of `run` (its hosts' local runs included: their ids contain it) may remain.
fn assert_clean(run: &str) {
    let until = Instant::now() + Duration::from_secs(5);
    loop {
        let files = leftover_files(run);
        let procs = leftover_processes(run);
        if files.is_empty() && procs.is_empty() {
            return;
        }
        if Instant::now() >= until {
            panic!("run {run} left files {files:?} and processes {procs:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn two_hosts_on_loopback_give_the_in_process_digest() {
    let _serial = serial();
    let run = run_id("hostsloop");
    let world = format!("127.0.0.1:{}", free_port());
    let hosts = loopback_pair();
    let file = hosts_file(&run, &world, &hosts);
    let keys = keys(&run, &file, "own");
    let expected = oracle(&run, 10, 300, 7);
    let mut bridges = Reaper(
        hosts
            .iter()
            .map(|h| start_bridge(&[], h, &world, &keys, &[]))
            .collect(),
    );
    let json = scratch_dir("hosts").join(format!("{run}-hosts.json"));
    let out = Command::new(bin("launch"))
        .args(run_flags(&run, 10, 300, 7))
        .arg("--hosts")
        .arg(&file)
        .args(world_keys(&keys))
        .arg("--json")
        .arg(&json)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let result = result_with_bridges(&out, &json, bridges.0.drain(..).collect());
    assert_eq!(result["transport"], "hosts");
    assert_eq!(result["ticks"], 300);
    assert_eq!(result["faults"], serde_json::json!([]));
    assert_eq!(result["digest"], expected["digest"], "hosts vs in process");
    let issues = &result["network_issues"];
    assert!(issues.is_object(), "{result}");
    assert!(
        issues.as_object().unwrap().values().all(|v| v == 0),
        "{issues}"
    );
    assert_clean(&run);
}

/// The test's network: a namespace for the world and one per host, each host joined to the
/// world's by a veth pair with a /30 of its own. Everything is made inside the namespaces
/// (`ip -n`), so nothing appears in the machine's own; dropping it removes every namespace,
/// whatever the test did.
struct Net {
    world_ns: String,
    hosts: Vec<String>,
}

fn ip(args: &[&str]) {
    let out = Command::new("ip")
        .args(args)
        .output()
        .expect("iproute2's `ip` runs (.ci/run installs it)");
    assert!(out.status.success(), "ip {args:?}:\n{}", text(&out));
}

impl Net {
    /// Namespaces named after `run` (so parallel tests never share one): `{run}w`, and
    /// `{run}h0`, `{run}h1`, ... for `hosts` hosts. Host `i` is 10.213.i.2, the world is
    /// 10.213.i.1 on its side of host `i`'s pair.
    fn new(run: &str, hosts: usize) -> Net {
        let net = Net {
            world_ns: format!("{run}w"),
            hosts: (0..hosts).map(|i| format!("{run}h{i}")).collect(),
        };
        for ns in std::iter::once(&net.world_ns).chain(&net.hosts) {
            ip(&["netns", "add", ns]);
            ip(&["-n", ns, "link", "set", "lo", "up"]);
        }
        for (i, ns) in net.hosts.iter().enumerate() {
            let side = format!("v{i}");
            ip(&[
                "-n",
                &net.world_ns,
                "link",
                "add",
                &side,
                "type",
                "veth",
                "peer",
                "name",
                "eth0",
                "netns",
                ns,
            ]);
            ip(&[
                "-n",
                &net.world_ns,
                "addr",
                "add",
                &format!("10.213.{i}.1/30"),
                "dev",
                &side,
            ]);
            ip(&[
                "-n",
                ns,
                "addr",
                "add",
                &format!("10.213.{i}.2/30"),
                "dev",
                "eth0",
            ]);
            ip(&["-n", &net.world_ns, "link", "set", &side, "up"]);
            ip(&["-n", ns, "link", "set", "eth0", "up"]);
        }
        net
    }

    fn world_address(&self, host: usize) -> String {
        format!("10.213.{host}.1")
    }

    /// Runs a command in the world's namespace.
    fn in_world(&self) -> Vec<String> {
        ["ip", "netns", "exec", &self.world_ns]
            .map(String::from)
            .to_vec()
    }

    /// Runs a command in host `i`'s namespace with a private /dev/shm and /tmp/iceoryx2: the
    /// host shares nothing with the others but the network.
    fn on_host(&self, i: usize) -> Vec<String> {
        [
            "ip",
            "netns",
            "exec",
            &self.hosts[i],
            "unshare",
            "-m",
            "sh",
            "-c",
            "mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /dev/shm && \
             mount -t tmpfs tmpfs /tmp/iceoryx2 && exec \"$0\" \"$@\"",
        ]
        .map(String::from)
        .to_vec()
    }

    /// Takes host `i`'s link down (`up` false) or back up, on the world's side.
    fn link(&self, i: usize, up: bool) {
        ip(&[
            "-n",
            &self.world_ns,
            "link",
            "set",
            &format!("v{i}"),
            if up { "up" } else { "down" },
        ]);
    }
}

impl Drop for Net {
    fn drop(&mut self) {
        for ns in std::iter::once(&self.world_ns).chain(&self.hosts) {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}

/// A run of `robots` robots on simulated hosts, the world in its own namespace: the hosts'
/// endpoints and the file that names them.
struct Cluster {
    hosts: Vec<Host>,
    file: PathBuf,
    keys: PathBuf,
}

fn cluster(run: &str, robots: &[&'static str]) -> Cluster {
    let hosts: Vec<Host> = robots
        .iter()
        .enumerate()
        .map(|(i, r)| Host {
            name: ["a", "b", "c", "d"][i],
            address: format!("10.213.{i}.2:7447"),
            robots: r,
        })
        .collect();
    // The world listens on every address it has; each host connects to its own side.
    let file = hosts_file(run, "0.0.0.0:7447", &hosts);
    let keys = keys(run, &file, "own");
    Cluster { hosts, file, keys }
}

/// `launch run --hosts` in the world's namespace, its output piped.
fn start_world_run(net: &Net, c: &Cluster, flags: &[String], json: &Path) -> Child {
    let mut argv = net.in_world();
    argv.push(bin("launch").display().to_string());
    argv.extend(flags.iter().cloned());
    argv.extend(["--hosts".into(), c.file.display().to_string()]);
    argv.extend(world_keys(&c.keys));
    argv.extend(["--json".into(), json.display().to_string()]);
    Command::new(&argv[0])
        .args(&argv[1..])
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the world starts")
}

fn start_bridges(net: &Net, c: &Cluster) -> Vec<Child> {
    c.hosts
        .iter()
        .enumerate()
        .map(|(i, h)| {
            start_bridge(
                &net.on_host(i),
                h,
                &format!("{}:7447", net.world_address(i)),
                &c.keys,
                &[],
            )
        })
        .collect()
}

#[test]
fn simulated_hosts_give_the_in_process_digest() {
    let _serial = serial();
    let run = run_id("hostsns");
    let expected = oracle(&run, 10, 300, 5);
    let net = Net::new(&run, 2);
    let c = cluster(&run, &["1-4", "5-10"]);
    let json = scratch_dir("hosts").join(format!("{run}-hosts.json"));
    let mut procs = Reaper(start_bridges(&net, &c));
    procs.0.push(start_world_run(
        &net,
        &c,
        &run_flags(&run, 10, 300, 5),
        &json,
    ));
    let world = procs.0.pop().unwrap();
    let out = bridge_output(world, Duration::from_secs(60));
    let result = result_with_bridges(&out, &json, procs.0.drain(..).collect());
    assert_eq!(result["transport"], "hosts");
    assert_eq!(result["ticks"], 300);
    assert_eq!(
        result["digest"], expected["digest"],
        "simulated hosts vs in process"
    );
    assert_eq!(result["faults"], serde_json::json!([]));
    drop(net);
    assert_clean(&run);
}

#[test]
fn respawns_on_simulated_hosts_give_the_fault_free_digest() {
    let _serial = serial();
    let run = run_id("hostsrespawn");
    let expected = oracle(&run, 10, 300, 5);
    let net = Net::new(&run, 2);
    let c = cluster(&run, &["1-4", "5-10"]);
    let json = scratch_dir("hosts").join(format!("{run}-hosts.json"));
    let mut flags = run_flags(&run, 10, 300, 5);
    flags.extend(["--kill", "2@100", "--kill", "7@200", "--respawn"].map(String::from));
    let mut procs = Reaper(start_bridges(&net, &c));
    procs.0.push(start_world_run(&net, &c, &flags, &json));
    let world = procs.0.pop().unwrap();
    let out = bridge_output(world, Duration::from_secs(60));
    let result = result_with_bridges(&out, &json, procs.0.drain(..).collect());
    assert_eq!(
        faults_of(&result),
        [(2, "respawned".to_string()), (7, "respawned".to_string())],
        "{result}"
    );
    assert_eq!(result["failed_robots"], 0, "{result}");
    assert_eq!(
        result["digest"], expected["digest"],
        "respawned agents on hosts vs a fault-free run in process"
    );
    drop(net);
    assert_clean(&run);
}

/// The world's stderr, line by line, from a thread.
fn lines_of(child: &mut Child) -> std::sync::mpsc::Receiver<String> {
    use std::io::BufRead;
    let stderr = child.stderr.take().expect("a piped stderr");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr).lines() {
            let Ok(line) = line else { return };
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    rx
}

/// Waits for the world's first progress line (`[RUN] tick ...`, once a second while the run
/// goes): the lockstep is under way.
fn await_progress(lines: &std::sync::mpsc::Receiver<String>, run: &str, seen: &mut Vec<String>) {
    let until = Instant::now() + Duration::from_secs(60);
    while Instant::now() < until {
        if let Ok(line) = lines.recv_timeout(Duration::from_millis(200)) {
            let progress = line.starts_with(&format!("[{run}]"));
            seen.push(line);
            if progress {
                return;
            }
        }
    }
    panic!(
        "no progress line from the world within a minute:\n{}",
        seen.join("\n")
    );
}

/// Stops the run in order (as Ctrl-C does) and returns its result, which it writes anyway.
fn stop_and_read(mut world: Child, json: &PathBuf, seen: &[String]) -> Value {
    let _ = Command::new("kill")
        .args(["-TERM", &world.id().to_string()])
        .status();
    let until = Instant::now() + Duration::from_secs(30);
    while Instant::now() < until && matches!(world.try_wait(), Ok(None)) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = world.kill();
    let _ = world.wait();
    let text = std::fs::read_to_string(json)
        .unwrap_or_else(|e| panic!("no result {}: {e}\n{}", json.display(), seen.join("\n")));
    serde_json::from_str(&text).unwrap()
}

fn faults_of(result: &Value) -> Vec<(u64, String)> {
    result["faults"]
        .as_array()
        .expect("a fault log")
        .iter()
        .map(|f| {
            (
                f["robot"].as_u64().unwrap(),
                f["kind"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// A long run that the test stops itself, with progress lines and a short deadline.
fn long_run_flags(run: &str, robots: u32) -> Vec<String> {
    let mut f = run_flags(run, robots, 1_000_000, 3);
    f.retain(|a| a != "--quiet");
    f.extend(["--deadline".into(), "0.5".into()]);
    f
}

#[test]
fn a_killed_host_fails_its_robots_and_cannot_rejoin() {
    let _serial = serial();
    let run = run_id("hostskill");
    let net = Net::new(&run, 2);
    let c = cluster(&run, &["1-4", "5-8"]);
    let json = scratch_dir("hosts").join(format!("{run}-hosts.json"));
    let mut bridges = Reaper(start_bridges(&net, &c));
    let mut world = start_world_run(&net, &c, &long_run_flags(&run, 8), &json);
    let lines = lines_of(&mut world);
    let mut seen = Vec::new();
    await_progress(&lines, &run, &mut seen);
    let mut b = bridges.0.pop().unwrap();
    b.kill().unwrap();
    b.wait().unwrap();
    // The same host comes back with a new bridge: refused, it exits with the reason.
    let again = Host {
        name: "b",
        address: "10.213.1.2:7448".into(),
        robots: "5-8",
    };
    let back = start_bridge(
        &net.on_host(1),
        &again,
        &format!("{}:7447", net.world_address(1)),
        &c.keys,
        &[],
    );
    let back = bridge_output(back, Duration::from_secs(30));
    assert!(
        !back.status.success(),
        "a lost host rejoined:\n{}",
        text(&back)
    );
    assert!(
        text(&back).contains("cannot join or rejoin"),
        "{}",
        text(&back)
    );
    std::thread::sleep(Duration::from_millis(500));
    let result = stop_and_read(world, &json, &seen);
    let a = bridge_output(bridges.0.pop().unwrap(), Duration::from_secs(10));
    assert!(a.status.success(), "host a failed:\n{}", text(&a));
    let faults = faults_of(&result);
    let want: Vec<(u64, String)> = (5..=8).map(|r| (r, "host_lost".to_string())).collect();
    assert_eq!(faults, want, "{result}");
    let ticks: Vec<u64> = result["faults"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["tick"].as_u64().unwrap())
        .collect();
    assert!(
        ticks.windows(2).all(|w| w[0] == w[1]),
        "one tick for the whole host: {ticks:?}"
    );
    assert!(
        result["network_issues"]["from_lost_host"].as_u64().unwrap() >= 1,
        "{result}"
    );
    assert_eq!(result["failed_robots"], 4);
    drop(net);
    assert_clean(&run);
}

#[test]
fn a_link_down_is_found_by_the_deadline() {
    let _serial = serial();
    let run = run_id("hostslink");
    let net = Net::new(&run, 2);
    let c = cluster(&run, &["1-4", "5-8"]);
    let json = scratch_dir("hosts").join(format!("{run}-hosts.json"));
    let mut bridges = Reaper(start_bridges(&net, &c));
    let mut world = start_world_run(&net, &c, &long_run_flags(&run, 8), &json);
    let lines = lines_of(&mut world);
    let mut seen = Vec::new();
    await_progress(&lines, &run, &mut seen);
    net.link(0, false);
    std::thread::sleep(Duration::from_millis(1500));
    net.link(0, true);
    std::thread::sleep(Duration::from_millis(500));
    let result = stop_and_read(world, &json, &seen);
    for b in bridges.0.drain(..) {
        // Host a may have been told the end, or have seen the world go: either way it leaves.
        let _ = bridge_output(b, Duration::from_secs(15));
    }
    let faults = faults_of(&result);
    let want: Vec<(u64, String)> = (1..=4).map(|r| (r, "unresponsive".to_string())).collect();
    assert_eq!(faults, want, "{result}");
    for f in result["faults"].as_array().unwrap() {
        let ms = f["detection_ms"].as_f64().unwrap();
        assert!((450.0..1500.0).contains(&ms), "detected after {ms} ms: {f}");
    }
    assert_eq!(result["failed_robots"], 4);
    drop(net);
    assert_clean(&run);
}

/// A Zenoh peer of the test's own, with no access control of its own: what someone else on
/// the network runs. It dials `connect` and listens nowhere; over TLS it trusts the CA file
/// `trust` and shows the certificate and key of the peer folder `identity`, if any.
fn intruder(connect: &[String], trust: Option<&Path>, identity: Option<&Path>) -> zenoh::Session {
    use zenoh::Wait;
    let mut c = zenoh::Config::default();
    let json = |v: &str| serde_json::to_string(v).unwrap();
    let mut settings = vec![
        ("mode".to_string(), json("peer")),
        ("listen/endpoints".into(), "[]".into()),
        (
            "connect/endpoints".into(),
            serde_json::to_string(connect).unwrap(),
        ),
        ("scouting/multicast/enabled".into(), "false".into()),
        ("scouting/gossip/enabled".into(), "false".into()),
        (
            "connect/retry".into(),
            r#"{"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 2}"#.into(),
        ),
    ];
    let tls = "transport/link/tls";
    if let Some(ca) = trust {
        settings.push((
            format!("{tls}/root_ca_certificate"),
            json(&ca.display().to_string()),
        ));
        settings.push((format!("{tls}/verify_name_on_connect"), "false".into()));
    }
    if let Some(dir) = identity {
        for (key, file) in [
            ("connect_certificate", "cert.pem"),
            ("connect_private_key", "key.pem"),
        ] {
            settings.push((
                format!("{tls}/{key}"),
                json(&dir.join(file).display().to_string()),
            ));
        }
        settings.push((format!("{tls}/enable_mtls"), "true".into()));
    }
    for (k, v) in settings {
        c.insert_json5(&k, &v)
            .unwrap_or_else(|e| panic!("{k} = {v}: {e}"));
    }
    zenoh::open(c).wait().expect("the intruder's session opens")
}

/// Every message `session` receives on `key`, decoded.
fn overhear(
    session: &zenoh::Session,
    key: &str,
) -> (
    zenoh::pubsub::Subscriber<()>,
    std::sync::mpsc::Receiver<Envelope>,
) {
    use zenoh::Wait;
    let (tx, rx) = std::sync::mpsc::channel();
    let sub = session
        .declare_subscriber(key.to_string())
        .callback(move |s| {
            if let Ok(m) = wire::decode(&s.payload().to_bytes(), 1 << 24, 10_000) {
                let _ = tx.send(m);
            }
        })
        .wait()
        .unwrap();
    (sub, rx)
}

/// Publishes `m` on `key` from `session`.
fn say(session: &zenoh::Session, key: &str, m: &Envelope) {
    use zenoh::Wait;
    session
        .put(key.to_string(), wire::encode(m))
        .wait()
        .unwrap();
}

/// The first message from `rx` for which `wanted` holds, within a minute.
fn await_message(
    rx: &std::sync::mpsc::Receiver<Envelope>,
    what: &str,
    wanted: impl Fn(&Envelope) -> bool,
) -> Envelope {
    let until = Instant::now() + Duration::from_secs(60);
    while Instant::now() < until {
        if let Ok(m) = rx.recv_timeout(Duration::from_millis(100))
            && wanted(&m)
        {
            return m;
        }
    }
    panic!("no {what} within a minute");
}

fn envelope(
    run: &str,
    host: &str,
    epoch: u64,
    world_epoch: u64,
    tick: u64,
    body: Body,
) -> Envelope {
    Envelope {
        run: run.into(),
        host: host.into(),
        epoch,
        world_epoch,
        tick,
        body,
    }
}

/// An agent program of someone else's choice: it leaves a mark if it ever runs.
fn marking_program(run: &str) -> (PathBuf, PathBuf) {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch_dir("hosts");
    let mark = dir.join(format!("{run}-ran"));
    let _ = std::fs::remove_file(&mark);
    let program = dir.join(format!("{run}-theirs.sh"));
    std::fs::write(&program, format!("#!/bin/sh\ntouch {}\n", mark.display())).unwrap();
    std::fs::set_permissions(&program, std::fs::Permissions::from_mode(0o755)).unwrap();
    (program, mark)
}

/// `launch run --hosts FILE` with `flags` on loopback, piped, naming its program.
fn launch_world(run: &str, file: &Path, flags: &[String]) -> Child {
    Command::new(bin("launch"))
        .args(run_flags(run, 10, 300, 7))
        .arg("--hosts")
        .arg(file)
        .args(flags)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The attack that found the hole: a world of someone else's, naming the bridges' endpoints
/// in a hosts file of its own and an agent program of its choice. Without the run's keys
/// (plain TCP, or another deployment's CA) it never reaches a bridge and its error names the
/// handshake; with the deployment's own world key it reaches them, and each bridge refuses
/// the program, tells it why and waits on. Peers without the keys that dial the bridges hear
/// nothing and are heard by no one; the real run then gives the in-process digest with no
/// message refused, and the program never ran.
#[test]
fn a_world_without_the_keys_or_with_a_program_of_its_own_runs_nothing() {
    let _serial = serial();
    let run = run_id("hoststrust");
    let world = format!("127.0.0.1:{}", free_port());
    let hosts = loopback_pair();
    let file = hosts_file(&run, &world, &hosts);
    let own = keys(&run, &file, "own");
    let other = keys(&run, &file, "other");
    let (program, mark) = marking_program(&run);
    let expected = oracle(&run, 10, 300, 7);
    let mut bridges = Reaper(
        hosts
            .iter()
            .map(|h| start_bridge(&[], h, &world, &own, &[]))
            .collect(),
    );
    let endpoint = |h: &Host| format!("tls/{}", h.address);
    // Peers of someone else's dialling the bridges: no keys at all (plain TCP; TLS without a
    // certificate), another deployment's, and (to show the bridges answer) the run's own.
    let plain = intruder(&[format!("tcp/{}", hosts[0].address)], None, None);
    let no_cert = intruder(
        &[endpoint(&hosts[0])],
        Some(&own.join("world/ca.pem")),
        None,
    );
    let foreign = intruder(
        &[endpoint(&hosts[0]), endpoint(&hosts[1])],
        Some(&own.join("world/ca.pem")),
        Some(&other.join("world")),
    );
    let keyed = intruder(
        &[endpoint(&hosts[0])],
        Some(&own.join("world/ca.pem")),
        Some(&own.join("world")),
    );
    let heard: Vec<_> = [&plain, &no_cert, &foreign]
        .iter()
        .map(|s| overhear(s, "chainsim/**"))
        .collect();
    let (_control, control) = overhear(&keyed, &link::up_key("a"));
    let hello = await_message(&control, "hello from bridge a to a keyed peer", |m| {
        m.body == Body::Hello
    });
    // What they say: a welcome with a spec naming their program, frames, an end, a hello.
    let mut theirs = world::run::RunSpec::default();
    theirs.scenario.robots.count = 10;
    theirs.agents.kind = world::run::AgentKind::Program {
        path: program.clone(),
        args: vec![],
    };
    theirs.hosts = Some(
        world::run::hosts::HostsPlan::from_toml(&std::fs::read_to_string(&file).unwrap()).unwrap(),
    );
    let spec = theirs.to_json().unwrap();
    for s in [&plain, &no_cert, &foreign] {
        for (key, body) in [
            (link::down_key("a"), Body::Welcome { spec: spec.clone() }),
            (link::down_key("a"), Body::End),
            (link::up_key("a"), Body::Hello),
        ] {
            say(s, &key, &envelope("theirs", "a", hello.epoch, 1, 0, body));
        }
    }
    // Their worlds: plain TCP, and another deployment's keys, each with a hosts file of its
    // own naming the bridges' endpoints.
    let theirs_file = |scheme: &str| {
        let path = scratch_dir("hosts").join(format!("{run}-theirs-{scheme}.toml"));
        let text = std::fs::read_to_string(&file)
            .unwrap()
            .replace("tls/", &format!("{scheme}/"))
            .replace(&world, &format!("127.0.0.1:{}", free_port()));
        std::fs::write(&path, text).unwrap();
        path
    };
    let their_flags = |keys: Vec<String>| {
        let mut f = keys;
        f.extend(
            [
                "--agent-bin",
                &program.display().to_string(),
                "--join-timeout",
                "3",
            ]
            .map(String::from),
        );
        f
    };
    let over_tcp = launch_world(
        &format!("{run}p"),
        &theirs_file("tcp"),
        &their_flags(vec!["--hosts-plain-tcp".into()]),
    );
    let over_tls = launch_world(
        &format!("{run}f"),
        &theirs_file("tls"),
        &their_flags(world_keys(&other)),
    );
    let over_tcp = over_tcp.wait_with_output().unwrap();
    let over_tls = over_tls.wait_with_output().unwrap();
    assert!(!over_tcp.status.success(), "{}", text(&over_tcp));
    assert!(
        text(&over_tcp).contains("hosts not ready: a (never said hello"),
        "{}",
        text(&over_tcp)
    );
    assert!(!over_tls.status.success(), "{}", text(&over_tls));
    assert!(
        text(&over_tls).contains("the TLS handshake with host a failed")
            && text(&over_tls).contains("UnknownIssuer")
            && text(&over_tls).contains("another deployment's"),
        "another deployment's world must be told the handshake failed:\n{}",
        text(&over_tls)
    );
    // A world with the deployment's own key, and a program of its choice: refused by every
    // bridge, with the reason, at once.
    let insider = launch_world(
        &format!("{run}i"),
        &theirs_file("tls"),
        &their_flags(world_keys(&own)),
    )
    .wait_with_output()
    .unwrap();
    assert!(!insider.status.success(), "{}", text(&insider));
    assert!(
        text(&insider)
            .contains("cannot take part: the run asks this host to start the agent program")
            && text(&insider).contains("--allow-agent-bin"),
        "{}",
        text(&insider)
    );
    // The bridges waited on: the run itself.
    let json = scratch_dir("hosts").join(format!("{run}-hosts.json"));
    let out = Command::new(bin("launch"))
        .args(run_flags(&run, 10, 300, 7))
        .arg("--hosts")
        .arg(&file)
        .args(world_keys(&own))
        .arg("--json")
        .arg(&json)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let result = result_with_bridges(&out, &json, bridges.0.drain(..).collect());
    assert_eq!(result["digest"], expected["digest"], "hosts vs in process");
    assert!(
        result["network_issues"]
            .as_object()
            .unwrap()
            .values()
            .all(|v| v == 0),
        "nothing of theirs reached the world: {}",
        result["network_issues"]
    );
    for (i, (_, rx)) in heard.iter().enumerate() {
        // A session hears its own messages; anything else came over a link.
        let others: Vec<Envelope> = rx.try_iter().filter(|m| m.run != "theirs").collect();
        assert!(
            others.is_empty(),
            "intruder {i} without the run's keys heard {others:?}"
        );
    }
    assert!(!mark.exists(), "their program ran: {}", mark.display());
    for s in [plain, no_cert, foreign, keyed] {
        use zenoh::Wait;
        let _ = s.close().wait();
    }
    assert_clean(&run);
}

/// Insiders during a run: a second world with the deployment's world key, and a peer with
/// host b's key. The second world's welcome is refused by the bridge it reaches (one run at a
/// time: it is told so), and its frames and end, without the first world's epoch, are
/// counted and dropped. Host b's key cannot speak for host a (access control drops its hello
/// and answers on a's key before the world sees them), and what it says on its own key in
/// another's name, or from an earlier run, is counted. The run goes on: no fault, and the
/// in-process digest at the tick it was stopped at.
#[test]
fn a_second_world_and_a_borrowed_host_key_are_refused_and_counted() {
    let _serial = serial();
    let run = run_id("hostsinsider");
    let world = format!("127.0.0.1:{}", free_port());
    let hosts = [
        Host {
            name: "a",
            address: format!("127.0.0.1:{}", free_port()),
            robots: "1-4",
        },
        Host {
            name: "b",
            address: format!("127.0.0.1:{}", free_port()),
            robots: "5-8",
        },
    ];
    let file = hosts_file(&run, &world, &hosts);
    let own = keys(&run, &file, "own");
    let ca = own.join("world/ca.pem");
    let mut bridges = Reaper(
        hosts
            .iter()
            .map(|h| start_bridge(&[], h, &world, &own, &[]))
            .collect(),
    );
    let json = scratch_dir("hosts").join(format!("{run}-hosts.json"));
    let mut flags = long_run_flags(&run, 8);
    flags.extend(world_keys(&own));
    flags.extend(["--json".into(), json.display().to_string()]);
    let mut world_run = Command::new(bin("launch"))
        .args(&flags)
        .arg("--hosts")
        .arg(&file)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let lines = lines_of(&mut world_run);
    let mut seen = Vec::new();
    await_progress(&lines, &run, &mut seen);

    // A second world, dialling bridge a.
    let second = intruder(
        &[format!("tls/{}", hosts[0].address)],
        Some(&ca),
        Some(&own.join("world")),
    );
    let (_up_a, up_a) = overhear(&second, &link::up_key("a"));
    let answer = await_message(&up_a, "an answer of bridge a", |m| {
        matches!(m.body, Body::Commands { .. })
    });
    let (a_epoch, tick) = (answer.epoch, answer.tick);
    let down_a = link::down_key("a");
    say(
        &second,
        &down_a,
        &envelope(
            "theirrun",
            "a",
            a_epoch,
            7,
            0,
            Body::Welcome { spec: "{}".into() },
        ),
    );
    let frames = Body::Frames {
        kill: vec![1],
        respawn: vec![],
        frames: vec![],
    };
    say(
        &second,
        &down_a,
        &envelope(&run, "a", a_epoch, 7, tick + 5, frames),
    );
    say(
        &second,
        &down_a,
        &envelope(&run, "a", a_epoch, 7, 0, Body::End),
    );
    await_message(&up_a, "bridge a's refusal of the second world", |m| {
        m.run == "theirrun"
            && matches!(&m.body, Body::Refused { reason } if reason.contains("one run at a time"))
    });

    // Host b's key, dialling the world.
    let borrowed = intruder(
        &[format!("tls/{world}")],
        Some(&ca),
        Some(&own.join("hosts/b")),
    );
    let (_down_b, down_b) = overhear(&borrowed, &link::down_key("b"));
    await_message(&down_b, "frames for host b", |m| {
        matches!(m.body, Body::Frames { .. })
    });
    let mine = 0xb0b;
    let answers = Body::Commands {
        received_ns: 0,
        sent_ns: 0,
        answers: vec![],
    };
    // In host a's name on a's key: never reaches the world.
    say(
        &borrowed,
        &link::up_key("a"),
        &envelope("", "a", mine, 0, 0, Body::Hello),
    );
    say(
        &borrowed,
        &link::up_key("a"),
        &envelope(&run, "a", a_epoch, 0, tick + 5, answers.clone()),
    );
    // On its own key: in a's name, of an earlier run, and a hello after the start.
    say(
        &borrowed,
        &link::up_key("b"),
        &envelope(&run, "a", a_epoch, 0, tick + 5, answers.clone()),
    );
    say(
        &borrowed,
        &link::up_key("b"),
        &envelope("tearlierrun", "b", mine, 0, 3, answers),
    );
    say(
        &borrowed,
        &link::up_key("b"),
        &envelope("", "b", mine, 0, 0, Body::Hello),
    );
    await_message(&down_b, "the world's refusal of the late hello", |m| {
        m.epoch == mine
            && matches!(&m.body, Body::Refused { reason } if reason.contains("cannot join or rejoin"))
    });

    let result = stop_and_read(world_run, &json, &seen);
    let outputs: Vec<Output> = bridges
        .0
        .drain(..)
        .map(|b| bridge_output(b, Duration::from_secs(15)))
        .collect();
    for s in [second, borrowed] {
        use zenoh::Wait;
        let _ = s.close().wait();
    }
    assert_eq!(result["faults"], serde_json::json!([]), "{result}");
    let issues = &result["network_issues"];
    assert_eq!(
        issues["unknown_host"], 1,
        "b's message in a's name: {issues}"
    );
    assert_eq!(
        issues["from_lost_host"], 1,
        "b's own late hello only, not the one on a's key: {issues}"
    );
    assert_eq!(
        issues["wrong_tick"], 0,
        "answers on a's key reached the world: {issues}"
    );
    assert_eq!(issues["malformed"], 0, "{issues}");
    // The earlier run's message, and bridge a's refusal addressed to the second world.
    assert!(issues["other_run"].as_u64().unwrap() >= 2, "{issues}");
    let a = text(&outputs[0]);
    let refused = a
        .split("other_run: ")
        .nth(1)
        .and_then(|t| t.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse::<u64>().ok())
        .unwrap_or(0);
    assert!(
        refused >= 3,
        "bridge a counts the second world's messages:\n{a}"
    );
    for (i, o) in outputs.iter().enumerate() {
        assert!(o.status.success(), "bridge {i} failed:\n{}", text(o));
    }
    let ticks = result["ticks"].as_u64().unwrap();
    let expected = oracle(&format!("{run}o"), 8, ticks, 3);
    assert_eq!(result["digest"], expected["digest"], "the run went on");
    assert_clean(&run);
}

/// A bridge killed just after its welcome is named as such, at once, not as one that never
/// said hello after the whole join timeout. Its agents here are a program that waits for
/// its parent, which the bridge allows.
#[test]
fn a_bridge_killed_after_its_welcome_is_named_at_once() {
    use std::io::BufRead;
    use std::os::unix::fs::PermissionsExt;
    let _serial = serial();
    let run = run_id("hostswelcomed");
    let net = Net::new(&run, 1);
    let c = cluster(&run, &["1-2"]);
    let program = scratch_dir("hosts").join(format!("{run}-waits.sh"));
    std::fs::write(
        &program,
        "#!/bin/sh\nwhile kill -0 $PPID 2>/dev/null; do sleep 0.1; done\n",
    )
    .unwrap();
    std::fs::set_permissions(&program, std::fs::Permissions::from_mode(0o755)).unwrap();
    let program = program.display().to_string();
    let mut bridge = start_bridge(
        &net.on_host(0),
        &c.hosts[0],
        &format!("{}:7447", net.world_address(0)),
        &c.keys,
        &["--allow-agent-bin", &program],
    );
    let stderr = bridge.stderr.take().unwrap();
    let json = scratch_dir("hosts").join(format!("{run}-hosts.json"));
    let mut flags = run_flags(&run, 2, 100, 1);
    flags.extend(["--agent-bin", &program, "--join-timeout", "120"].map(String::from));
    let world_run = start_world_run(&net, &c, &flags, &json);
    let mut said = Vec::new();
    for line in std::io::BufReader::new(stderr).lines() {
        let line = line.unwrap();
        let joined = line.contains("joined run");
        said.push(line);
        if joined {
            break;
        }
    }
    bridge.kill().unwrap();
    bridge.wait().unwrap();
    let out = bridge_output(world_run, Duration::from_secs(60));
    assert!(!out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("host a: its bridge went away after the world welcomed it"),
        "{}\nbridge:\n{}",
        text(&out),
        said.join("\n")
    );
    drop(net);
    assert_clean(&run);
}
