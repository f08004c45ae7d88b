//! Latency measurement of the lockstep: HDR histograms of where a tick's time goes,
//! per agent and overall, and the summary that `launch` prints and writes.
//!
//! Pure: no clock, no IPC. The transport hands in timestamps it already has (CLOCK_MONOTONIC
//! nanoseconds, one clock for every process on the host): once per tick per live agent that
//! answered ([`LatencyRecorder::record_agent`]) and once per tick for the world itself
//! ([`LatencyRecorder::record_tick`]). Nothing here is ever read by the simulation, so
//! measuring cannot change a run's digest.
//!
//! The metrics, for frame `t` of one robot:
//! - `round_trip`: the world's publish of the frame to the world's receipt of the command
//!   (when the world saw the agent's arrival; with one wake-up per tick that is at the end of
//!   the barrier for most agents);
//! - `compute`: the controller's own step, timed inside the agent;
//! - `transport`: `round_trip - compute`, everything that is not thinking;
//! - `wake`: the world's publish of the frame to the agent's receipt (delivery plus the
//!   agent's wake-up and scheduling);
//! - `answer`: the world's publish of the frame to the agent's publish of its command (the
//!   agent's own part: wake, read, compute, write), which names the agents the barrier waits
//!   for;
//! - per tick, `barrier`: the publish of the tick's first frame to the receipt of its last
//!   command, and `world_step`: the world's own work between two exchanges (step, sensors,
//!   metrics, observers).

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

use crate::run::result::FaultRecord;
use crate::run::transport::{RobotLoss, Transport, TransportError};
use protocol::{Command, SensorFrame};

/// Values above this are recorded as this (60 s): nothing in a run waits longer.
const MAX_NS: u64 = 60_000_000_000;
/// Per-agent histograms: 2 significant figures (1 %), so 200 agents stay within a few MB.
const AGENT_SIGFIG: u8 = 2;
/// Overall histograms: 3 significant figures (0.1 %).
const OVERALL_SIGFIG: u8 = 3;
/// How many agents the summary names as the slowest.
pub const SLOWEST: usize = 5;

/// One metric of the summary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    RoundTrip,
    Compute,
    Transport,
    Wake,
    Answer,
    Barrier,
    WorldStep,
}

impl Metric {
    /// Every metric, per-agent ones first, in the order of the printed table.
    pub const ALL: [Metric; 7] = [
        Metric::RoundTrip,
        Metric::Compute,
        Metric::Transport,
        Metric::Wake,
        Metric::Answer,
        Metric::Barrier,
        Metric::WorldStep,
    ];
    /// The metrics measured per agent.
    pub const PER_AGENT: [Metric; 5] = [
        Metric::RoundTrip,
        Metric::Compute,
        Metric::Transport,
        Metric::Wake,
        Metric::Answer,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Metric::RoundTrip => "round_trip",
            Metric::Compute => "compute",
            Metric::Transport => "transport",
            Metric::Wake => "wake",
            Metric::Answer => "answer",
            Metric::Barrier => "barrier",
            Metric::WorldStep => "world_step",
        }
    }

    /// One line on what it measures, for the printed table.
    pub fn meaning(self) -> &'static str {
        match self {
            Metric::RoundTrip => "frame published -> command received (world)",
            Metric::Compute => "controller step (agent)",
            Metric::Transport => "round trip - compute",
            Metric::Wake => "frame published -> frame received (agent)",
            Metric::Answer => "frame published -> command published (agent)",
            Metric::Barrier => "first frame published -> last command received",
            Metric::WorldStep => "world's own work between exchanges",
        }
    }

    fn index(self) -> usize {
        Metric::ALL.iter().position(|&m| m == self).unwrap_or(0)
    }
}

/// The timestamps of one robot's exchange in one tick (CLOCK_MONOTONIC ns; the compute time
/// is a duration). A timestamp out of order (an agent that does not stamp, say) gives 0 for
/// the differences it is part of, never a wrap-around.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AgentSample {
    pub world_publish_ns: u64,
    pub frame_received_ns: u64,
    pub compute_ns: u64,
    pub command_published_ns: u64,
    pub world_received_ns: u64,
}

impl AgentSample {
    pub fn round_trip_ns(&self) -> u64 {
        self.world_received_ns.saturating_sub(self.world_publish_ns)
    }

    pub fn transport_ns(&self) -> u64 {
        self.round_trip_ns().saturating_sub(self.compute_ns)
    }

    pub fn wake_ns(&self) -> u64 {
        self.frame_received_ns.saturating_sub(self.world_publish_ns)
    }

    pub fn answer_ns(&self) -> u64 {
        self.command_published_ns
            .saturating_sub(self.world_publish_ns)
    }

    fn value(&self, m: Metric) -> u64 {
        match m {
            Metric::RoundTrip => self.round_trip_ns(),
            Metric::Compute => self.compute_ns,
            Metric::Transport => self.transport_ns(),
            Metric::Wake => self.wake_ns(),
            Metric::Answer => self.answer_ns(),
            Metric::Barrier | Metric::WorldStep => 0,
        }
    }
}

fn histogram<T: hdrhistogram::Counter>(sigfig: u8) -> Histogram<T> {
    Histogram::new_with_bounds(1, MAX_NS, sigfig).expect("static histogram bounds are valid")
}

struct AgentHistograms {
    by_metric: [Histogram<u32>; 5],
    /// Ticks in which this agent's command was the last one published.
    last: u64,
}

impl AgentHistograms {
    fn new() -> Self {
        AgentHistograms {
            by_metric: std::array::from_fn(|_| histogram(AGENT_SIGFIG)),
            last: 0,
        }
    }
}

/// Ticks of agent samples buffered before they go into the histograms.
const BATCH_TICKS: usize = 64;

/// Collects a run's latencies. Feed it from the transport; take the summary at the end.
///
/// Agent samples are buffered for [`BATCH_TICKS`] ticks and then put into the histograms agent
/// by agent: recorded one by one as they came, the ten counters each sample touches (five
/// per-agent, five overall) were cache misses, since 200 agents' histograms and the agents'
/// own processes push each other out of the caches between ticks. That cost 10 % of the
/// distributed run's throughput at 200 robots; in batches the same counts cost a fraction.
pub struct LatencyRecorder {
    transport: String,
    agents: Vec<AgentHistograms>,
    overall: [Histogram<u64>; 7],
    /// Agent samples not yet in the histograms, a row of `agents.len()` per tick: the
    /// per-agent metrics' values, `None` for an agent that did not answer.
    batch: Vec<Option<[u64; 5]>>,
    /// Rows of `batch` complete; the next row is the current tick's.
    rows: usize,
    ticks: u64,
    samples: u64,
    /// The agent whose command was published last in the tick being recorded.
    last_this_tick: Option<(u64, usize)>,
}

impl LatencyRecorder {
    /// A recorder for `robots` robots (indices 0..robots) of a run over `transport`.
    pub fn new(transport: &str, robots: usize) -> LatencyRecorder {
        LatencyRecorder {
            transport: transport.to_string(),
            agents: (0..robots).map(|_| AgentHistograms::new()).collect(),
            overall: std::array::from_fn(|_| histogram(OVERALL_SIGFIG)),
            batch: vec![None; robots * BATCH_TICKS],
            rows: 0,
            ticks: 0,
            samples: 0,
            last_this_tick: None,
        }
    }

    /// Robot index `index` answered this tick with these timestamps. Call once per live
    /// agent that answered, then [`Self::record_tick`] once.
    pub fn record_agent(&mut self, index: usize, s: &AgentSample) {
        let n = self.agents.len();
        if index >= n {
            return;
        }
        let slot = &mut self.batch[self.rows * n + index];
        if slot.is_none() {
            self.samples += 1;
        }
        *slot = Some(Metric::PER_AGENT.map(|m| s.value(m)));
        if self
            .last_this_tick
            .is_none_or(|(t, _)| s.command_published_ns >= t)
        {
            self.last_this_tick = Some((s.command_published_ns, index));
        }
    }

    /// Puts the buffered agent samples into the histograms, one agent at a time.
    fn flush(&mut self) {
        let n = self.agents.len();
        let rows = (self.rows + 1).min(BATCH_TICKS);
        for (i, a) in self.agents.iter_mut().enumerate() {
            for row in 0..rows {
                let Some(values) = self.batch[row * n + i].take() else {
                    continue;
                };
                for (k, m) in Metric::PER_AGENT.into_iter().enumerate() {
                    a.by_metric[k].saturating_record(values[k]);
                    self.overall[m.index()].saturating_record(values[k]);
                }
            }
        }
        self.rows = 0;
    }

    /// Ends a tick: its barrier wait and the world's own work before it (`None` when unknown,
    /// as before the first exchange).
    pub fn record_tick(&mut self, world_step_ns: Option<u64>, barrier_ns: u64) {
        self.overall[Metric::Barrier.index()].saturating_record(barrier_ns);
        if let Some(step) = world_step_ns {
            self.overall[Metric::WorldStep.index()].saturating_record(step);
        }
        if let Some((_, i)) = self.last_this_tick.take() {
            self.agents[i].last += 1;
        }
        self.ticks += 1;
        self.rows += 1;
        if self.rows == BATCH_TICKS {
            self.flush();
        }
    }

    /// Ticks recorded so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Samples of robot index `index` so far (one per tick it answered).
    pub fn agent_samples(&mut self, index: usize) -> u64 {
        self.flush();
        self.agents.get(index).map_or(0, |a| a.by_metric[0].len())
    }

    /// Samples of `metric` over every agent (per-agent metrics) or every tick.
    pub fn overall_samples(&mut self, metric: Metric) -> u64 {
        self.flush();
        self.overall[metric.index()].len()
    }

    pub fn summary(&mut self) -> LatencySummary {
        self.flush();
        let metrics = Metric::ALL
            .into_iter()
            .map(|m| {
                let h = &self.overall[m.index()];
                MetricSummary {
                    metric: m,
                    stats: Percentiles::of(h),
                    cdf: cdf(h),
                }
            })
            .collect();
        let agents: Vec<AgentSummary> = self
            .agents
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let p = |k: usize| Percentiles::of(&a.by_metric[k]);
                AgentSummary {
                    robot: i as u32 + 1,
                    samples: a.by_metric[0].len(),
                    last_arrivals: a.last,
                    round_trip: p(0),
                    compute: p(1),
                    transport: p(2),
                    wake: p(3),
                    answer: p(4),
                }
            })
            .collect();
        let mut order: Vec<&AgentSummary> = agents.iter().filter(|a| a.samples > 0).collect();
        order.sort_by(|a, b| {
            b.answer
                .p99_us
                .total_cmp(&a.answer.p99_us)
                .then(b.last_arrivals.cmp(&a.last_arrivals))
                .then(a.robot.cmp(&b.robot))
        });
        let slowest = order
            .iter()
            .take(SLOWEST)
            .map(|a| SlowAgent {
                robot: a.robot,
                answer_p99_us: a.answer.p99_us,
                compute_p99_us: a.compute.p99_us,
                wake_p99_us: a.wake.p99_us,
                last_arrivals: a.last_arrivals,
            })
            .collect();
        LatencySummary {
            transport: self.transport.clone(),
            robots: self.agents.len() as u32,
            ticks: self.ticks,
            samples: self.samples,
            metrics,
            agents,
            slowest,
            hosts: Vec::new(),
        }
    }
}

/// Percentiles of one histogram, in microseconds. Key names are a public interface.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub count: u64,
    pub mean_us: f64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1e3
}

impl Percentiles {
    pub(crate) fn of<T: hdrhistogram::Counter>(h: &Histogram<T>) -> Percentiles {
        if h.is_empty() {
            return Percentiles::default();
        }
        Percentiles {
            count: h.len(),
            mean_us: h.mean() / 1e3,
            p50_us: us(h.value_at_quantile(0.5)),
            p90_us: us(h.value_at_quantile(0.9)),
            p99_us: us(h.value_at_quantile(0.99)),
            p999_us: us(h.value_at_quantile(0.999)),
            max_us: us(h.max()),
        }
    }
}

/// The quantiles at which a CDF is sampled: fine in the body, finer in the tail.
fn cdf_quantiles() -> impl Iterator<Item = f64> {
    let body = (0..100).map(|i| i as f64 / 100.0);
    let tail = (0..=40).map(|i| 1.0 - 0.01 * 10f64.powf(-(i as f64) / 10.0));
    body.chain(tail).chain(std::iter::once(1.0))
}

fn cdf<T: hdrhistogram::Counter>(h: &Histogram<T>) -> Vec<CdfPoint> {
    if h.is_empty() {
        return Vec::new();
    }
    let mut points: Vec<CdfPoint> = Vec::new();
    for q in cdf_quantiles() {
        let v = us(h.value_at_quantile(q));
        match points.last_mut() {
            // Keep the highest fraction reached at one value: a step of the CDF.
            Some(last) if last.value_us == v => last.fraction = last.fraction.max(q),
            _ => points.push(CdfPoint {
                value_us: v,
                fraction: q,
            }),
        }
    }
    points
}

/// One point of a latency CDF: the fraction of samples at or below a value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CdfPoint {
    pub value_us: f64,
    pub fraction: f64,
}

/// One metric over the whole run (every agent, or every tick).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricSummary {
    pub metric: Metric,
    #[serde(flatten)]
    pub stats: Percentiles,
    pub cdf: Vec<CdfPoint>,
}

/// One robot's agent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentSummary {
    pub robot: u32,
    /// Ticks this agent answered: one sample per metric each.
    pub samples: u64,
    /// Ticks in which this agent published the tick's last command (the barrier waited for
    /// it).
    pub last_arrivals: u64,
    pub round_trip: Percentiles,
    pub compute: Percentiles,
    pub transport: Percentiles,
    pub wake: Percentiles,
    pub answer: Percentiles,
}

impl AgentSummary {
    pub fn get(&self, m: Metric) -> Option<&Percentiles> {
        match m {
            Metric::RoundTrip => Some(&self.round_trip),
            Metric::Compute => Some(&self.compute),
            Metric::Transport => Some(&self.transport),
            Metric::Wake => Some(&self.wake),
            Metric::Answer => Some(&self.answer),
            Metric::Barrier | Metric::WorldStep => None,
        }
    }
}

/// An agent the barrier waited for most: ranked by its answer p99, then by how often its
/// command was the tick's last.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlowAgent {
    pub robot: u32,
    pub answer_p99_us: f64,
    pub compute_p99_us: f64,
    pub wake_p99_us: f64,
    pub last_arrivals: u64,
}

/// A run's latencies. Key names are a public interface (scripts read the JSON): add keys,
/// never rename them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    pub transport: String,
    pub robots: u32,
    /// Ticks recorded (exchanges).
    pub ticks: u64,
    /// Agent samples recorded: one per live agent per tick.
    pub samples: u64,
    /// Every metric overall, in [`Metric::ALL`] order.
    pub metrics: Vec<MetricSummary>,
    pub agents: Vec<AgentSummary>,
    pub slowest: Vec<SlowAgent>,
    /// Per host of a run across hosts: the network's share of each tick.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hosts: Vec<HostLatency>,
}

impl LatencySummary {
    pub fn metric(&self, m: Metric) -> Option<&MetricSummary> {
        self.metrics.iter().find(|s| s.metric == m)
    }
}

/// Times any transport from outside: the exchange as the barrier and the gap between two
/// exchanges as the world's step. For the in-process runner, whose controllers run inside
/// the exchange one after the other (no per-agent samples). Uses the process's own monotonic
/// clock, which is all an in-process measurement needs.
pub struct TimedTransport<T> {
    inner: T,
    recorder: LatencyRecorder,
    last_end: Option<std::time::Instant>,
}

impl<T: Transport> TimedTransport<T> {
    pub fn new(inner: T, robots: usize) -> Self {
        let recorder = LatencyRecorder::new(inner.name(), robots);
        TimedTransport {
            inner,
            recorder,
            last_end: None,
        }
    }

    pub fn recorder(&mut self) -> &mut LatencyRecorder {
        &mut self.recorder
    }

    pub fn into_parts(self) -> (T, LatencyRecorder) {
        (self.inner, self.recorder)
    }
}

impl<T: Transport> Transport for TimedTransport<T> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn before_exchange(&mut self, tick: u64) -> Vec<RobotLoss> {
        self.inner.before_exchange(tick)
    }

    fn early_frames(
        &mut self,
        tick: u64,
        ready: &[SensorFrame],
        live: &[bool],
    ) -> Result<(), TransportError> {
        self.inner.early_frames(tick, ready, live)
    }

    fn exchange(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<RobotLoss>, TransportError> {
        let start = std::time::Instant::now();
        let step = self
            .last_end
            .map(|e| start.duration_since(e).as_nanos() as u64);
        let out = self.inner.exchange(tick, frames, live, commands);
        let end = std::time::Instant::now();
        // Latency counts steps, not frame 0's answer (the controllers' initialisation).
        if protocol::is_step(tick) {
            self.recorder
                .record_tick(step, end.duration_since(start).as_nanos() as u64);
        }
        self.last_end = Some(end);
        out
    }

    fn fault_notes(&mut self) -> Vec<FaultRecord> {
        self.inner.fault_notes()
    }
}

/// One host's share of the run's ticks, from the world's side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HostLatency {
    pub host: String,
    /// The network's share of each tick: the world's round trip less the bridge's own time.
    pub network: Percentiles,
    /// Frames out to commands in, on the world's clock.
    pub round_trip: Percentiles,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t0: u64, wake: u64, compute: u64, back: u64) -> AgentSample {
        AgentSample {
            world_publish_ns: t0,
            frame_received_ns: t0 + wake,
            compute_ns: compute,
            command_published_ns: t0 + wake + compute,
            world_received_ns: t0 + wake + compute + back,
        }
    }

    /// A run where robot 3 dies after tick 40 and robot 2 joins late (misses ticks 1 to 9):
    /// every histogram holds exactly one sample per live, answering agent per tick.
    #[test]
    fn one_sample_per_live_agent_per_tick() {
        let robots = 4;
        let ticks = 100u64;
        let mut r = LatencyRecorder::new("shm", robots);
        let mut expected = vec![0u64; robots];
        let mut total = 0;
        for t in 1..=ticks {
            let t0 = t * 1_000_000;
            for (i, e) in expected.iter_mut().enumerate() {
                let live = !(i == 2 && t > 40 || i == 1 && t < 10);
                if live {
                    r.record_agent(i, &sample(t0, 20_000 + i as u64, 5_000, 30_000));
                    *e += 1;
                    total += 1;
                }
            }
            r.record_tick((t > 1).then_some(40_000), 60_000);
        }
        for (i, e) in expected.iter().enumerate() {
            assert_eq!(r.agent_samples(i), *e, "robot index {i}");
        }
        assert_eq!(r.ticks(), ticks);
        for m in Metric::PER_AGENT {
            assert_eq!(r.overall_samples(m), total, "{m:?}");
        }
        assert_eq!(r.overall_samples(Metric::Barrier), ticks);
        assert_eq!(r.overall_samples(Metric::WorldStep), ticks - 1);
        let s = r.summary();
        assert_eq!(s.samples, total);
        for (a, e) in s.agents.iter().zip(&expected) {
            assert_eq!(a.samples, *e);
            for m in Metric::PER_AGENT {
                assert_eq!(a.get(m).unwrap().count, *e);
            }
        }
        // Robot 4 (index 3) has the longest wake, so it publishes last in every tick.
        assert_eq!(s.slowest[0].robot, 4);
        assert_eq!(s.agents[3].last_arrivals, ticks);
        assert_eq!(s.agents.iter().map(|a| a.last_arrivals).sum::<u64>(), ticks);
    }

    #[test]
    fn percentiles_and_differences_are_right() {
        let mut r = LatencyRecorder::new("shm", 1);
        for k in 1..=1000u64 {
            r.record_agent(0, &sample(1_000_000_000, 10_000, k * 1_000, 50_000));
            r.record_tick(None, k * 1_000);
        }
        let s = r.summary();
        let compute = s.metric(Metric::Compute).unwrap().stats;
        assert!((compute.p50_us - 500.0).abs() <= 1.0, "{compute:?}");
        assert!((compute.p99_us - 990.0).abs() <= 1.0, "{compute:?}");
        assert!((compute.max_us - 1000.0).abs() <= 1.0, "{compute:?}");
        // transport = round trip - compute = wake + back, whatever the compute.
        let transport = s.metric(Metric::Transport).unwrap().stats;
        assert!((transport.p50_us - 60.0).abs() < 0.1, "{transport:?}");
        assert!((transport.max_us - 60.0).abs() < 0.1, "{transport:?}");
        let wake = s.metric(Metric::Wake).unwrap().stats;
        assert!((wake.p99_us - 10.0).abs() < 0.1, "{wake:?}");
        // A CDF rises from 0 to 1 and never falls.
        let cdf = &s.metric(Metric::Barrier).unwrap().cdf;
        assert!(
            cdf.windows(2)
                .all(|w| w[0].value_us <= w[1].value_us && w[0].fraction <= w[1].fraction)
        );
        assert_eq!(cdf.last().unwrap().fraction, 1.0);
    }

    /// What recording costs the world per tick (an upper bound in the test profile):
    /// `cargo test -p world --release --lib recorder_cost -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn recorder_cost() {
        for robots in [50usize, 200] {
            let mut r = LatencyRecorder::new("shm", robots);
            let ticks = 20_000u64;
            let started = std::time::Instant::now();
            for t in 1..=ticks {
                let t0 = t * 1_000_000;
                for i in 0..robots {
                    let jitter = (t * 7919 + i as u64 * 104_729) % 200_000;
                    r.record_agent(i, &sample(t0, 20_000 + jitter, 2_000 + jitter / 50, 30_000));
                }
                r.record_tick(Some(150_000 + t % 1000), 400_000 + t % 5000);
            }
            let per_tick = started.elapsed().as_nanos() as f64 / ticks as f64;
            let s = std::time::Instant::now();
            let summary = r.summary();
            eprintln!(
                "{robots} robots: {per_tick:.0} ns per tick to record, {:.1} ms for the summary",
                s.elapsed().as_secs_f64() * 1e3
            );
            assert_eq!(summary.samples, ticks * robots as u64);
        }
    }

    #[test]
    fn out_of_order_stamps_give_zero_not_a_wrap() {
        let s = AgentSample {
            world_publish_ns: 100,
            frame_received_ns: 0,
            compute_ns: 1_000,
            command_published_ns: 0,
            world_received_ns: 50,
        };
        assert_eq!(
            (
                s.round_trip_ns(),
                s.transport_ns(),
                s.wake_ns(),
                s.answer_ns()
            ),
            (0, 0, 0, 0)
        );
    }

    #[test]
    fn summary_json_has_every_field_and_round_trips() {
        let mut r = LatencyRecorder::new("shm", 3);
        for t in 1..=50u64 {
            for i in 0..3 {
                r.record_agent(i, &sample(t * 10_000_000, 30_000, 8_000, 40_000));
            }
            r.record_tick(Some(100_000), 90_000);
        }
        let s = r.summary();
        let json = serde_json::to_value(&s).unwrap();
        for key in [
            "transport",
            "robots",
            "ticks",
            "samples",
            "metrics",
            "agents",
            "slowest",
        ] {
            assert!(json.get(key).is_some(), "missing {key}");
        }
        let metrics = json["metrics"].as_array().unwrap();
        assert_eq!(metrics.len(), Metric::ALL.len());
        for m in metrics {
            for key in [
                "metric", "count", "mean_us", "p50_us", "p90_us", "p99_us", "p999_us", "max_us",
                "cdf",
            ] {
                assert!(m.get(key).is_some(), "metric {m} lacks {key}");
            }
        }
        let back: LatencySummary = serde_json::from_value(json).unwrap();
        assert_eq!(back, s);
    }
}
