//! The network's share of each tick, per host: the world's round trip to the host (frames out
//! to commands in, its own clock) less the time the bridge held the tick (commands out less
//! frames in, the bridge's clock). Each difference is taken on one clock, so the two
//! machines' clocks never need to agree.

use hdrhistogram::Histogram;

use crate::run::latency::HostLatency;
use crate::run::latency::Percentiles;

/// Per host: the network's share and the whole round trip, in ns.
pub struct NetworkShare {
    hosts: Vec<String>,
    network: Vec<Histogram<u64>>,
    round_trip: Vec<Histogram<u64>>,
}

fn histogram() -> Histogram<u64> {
    // 1 ns to an hour at 3 significant digits: no value of a run falls outside.
    Histogram::new_with_bounds(1, 3_600_000_000_000, 3).expect("valid histogram bounds")
}

impl NetworkShare {
    pub fn new(hosts: Vec<String>) -> NetworkShare {
        NetworkShare {
            network: hosts.iter().map(|_| histogram()).collect(),
            round_trip: hosts.iter().map(|_| histogram()).collect(),
            hosts,
        }
    }

    /// Host index `h`'s answer to one tick: the network's share and the round trip, in ns.
    pub fn record(&mut self, h: usize, network_ns: u64, round_trip_ns: u64) {
        let _ = self.network[h].record(network_ns.max(1));
        let _ = self.round_trip[h].record(round_trip_ns.max(1));
    }

    pub fn summary(&self) -> Vec<HostLatency> {
        (0..self.hosts.len())
            .map(|h| HostLatency {
                host: self.hosts[h].clone(),
                network: Percentiles::of(&self.network[h]),
                round_trip: Percentiles::of(&self.round_trip[h]),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_host_has_its_own_share() {
        let mut n = NetworkShare::new(vec!["a".into(), "b".into()]);
        for i in 0..100 {
            n.record(0, 100_000 + i, 500_000);
        }
        n.record(1, 2_000_000, 3_000_000);
        let s = n.summary();
        assert_eq!(s[0].host, "a");
        assert_eq!(s[0].network.count, 100);
        assert!((s[0].network.p50_us - 100.0).abs() < 1.0, "{:?}", s[0]);
        assert!((s[1].network.p99_us - 2000.0).abs() < 5.0, "{:?}", s[1]);
    }
}
