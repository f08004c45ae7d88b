//! Runs across hosts end to end: a world (`launch run --hosts`) and one bridge per host
//! (`launch host`), each with its agents, over Zenoh. The digest must equal the in-process
//! run's; a host's faults must cost that host's robots and nothing else.
//!
//! The simulated hosts are network namespaces made by the test (veth pairs with addresses of
//! the test's own namespaces only), each bridge in a private mount namespace with its own
//! /dev/shm and /tmp/iceoryx2, so that nothing but the network is shared. The namespaces are
//! named with the run id and removed however the test ends.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use chainsim_tests::{bin, leftover_files, leftover_processes, run_id, scratch_dir, text};
use serde_json::Value;

/// One at a time: each run loads both cores with a dozen processes.
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Kills its processes however the test ends.
struct Reaper(Vec<Child>);

impl Drop for Reaper {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A port nobody listens on now (the kernel's pick), for loopback runs.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port()
}

struct Host {
    name: &'static str,
    address: String,
    robots: &'static str,
}

fn hosts_file(run: &str, world: &str, hosts: &[Host]) -> PathBuf {
    let mut text = format!("world = \"tcp/{world}\"\n");
    for h in hosts {
        text += &format!(
            "[[host]]\nname = \"{}\"\nendpoint = \"tcp/{}\"\nrobots = \"{}\"\n",
            h.name, h.address, h.robots
        );
    }
    let path = scratch_dir("hosts").join(format!("{run}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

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

/// The world's result once every bridge has left; a failed world or bridge panics with what
/// all of them said, since a bridge's output tells why a world gave up on its host.
fn result_with_bridges(world: &Output, json: &PathBuf, bridges: Vec<Child>) -> Value {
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

/// `launch host` for `host`, under `wrap` (a command prefix: a namespace to run in).
fn start_bridge(wrap: &[String], host: &Host, world: &str) -> Child {
    let launch = bin("launch");
    let mut argv: Vec<String> = wrap.to_vec();
    argv.push(launch.display().to_string());
    argv.extend(
        [
            "host",
            "--name",
            host.name,
            "--listen",
            &format!("tcp/{}", host.address),
            "--world",
            &format!("tcp/{world}"),
            "--join-timeout",
            "30",
        ]
        .map(String::from),
    );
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
fn bridge_output(child: Child, within: Duration) -> Output {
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
    let hosts = [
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
    ];
    let file = hosts_file(&run, &world, &hosts);
    let expected = oracle(&run, 10, 300, 7);
    let mut bridges = Reaper(hosts.iter().map(|h| start_bridge(&[], h, &world)).collect());
    let json = scratch_dir("hosts").join(format!("{run}-hosts.json"));
    let out = Command::new(bin("launch"))
        .args(run_flags(&run, 10, 300, 7))
        .arg("--hosts")
        .arg(&file)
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
    Cluster { hosts, file }
}

/// `launch run --hosts` in the world's namespace, its output piped.
fn start_world_run(net: &Net, c: &Cluster, flags: &[String], json: &Path) -> Child {
    let mut argv = net.in_world();
    argv.push(bin("launch").display().to_string());
    argv.extend(flags.iter().cloned());
    argv.extend(["--hosts".into(), c.file.display().to_string()]);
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
