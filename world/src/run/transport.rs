//! Which transport moves a run's frames and commands: the one list of them, for the command
//! line (`launch run --transport`, `launch batch --transport`), the transports' own names
//! ([`super::session::Transport::name`]) and the `transport` of a result, a batch row and a
//! trace.

use serde::{Deserialize, Serialize};

/// Where a run's controllers run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum TransportKind {
    /// Every controller in the launcher's process (the oracle; `robot_agent::inproc`).
    Inproc,
    /// A world server and one robot-agent process per robot over iceoryx2 shared memory
    /// (`crate::server::ShmTransport`).
    Shm,
    /// A world server and agents on other hosts, over Zenoh (`crate::server::hosts`). Not a
    /// `--transport` value: `--hosts FILE` sends a distributed run's agents there.
    #[cfg_attr(feature = "clap", value(skip))]
    Hosts,
}

impl TransportKind {
    /// The name in results, batch rows and traces (the command line's and serde's too).
    pub fn name(self) -> &'static str {
        match self {
            TransportKind::Inproc => "inproc",
            TransportKind::Shm => "shm",
            TransportKind::Hosts => "hosts",
        }
    }

    /// Whether the controllers run in agent processes.
    pub fn distributed(self) -> bool {
        self != TransportKind::Inproc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A result's name, serde's and (where it is one) the command line's are the same.
    #[test]
    fn one_name_everywhere() {
        for kind in [
            TransportKind::Inproc,
            TransportKind::Shm,
            TransportKind::Hosts,
        ] {
            let serde = serde_json::to_value(kind).unwrap();
            assert_eq!(serde.as_str(), Some(kind.name()));
            #[cfg(feature = "clap")]
            {
                use clap::ValueEnum;
                let flag = kind.to_possible_value().map(|v| v.get_name().to_string());
                match kind {
                    TransportKind::Hosts => assert_eq!(flag, None),
                    _ => assert_eq!(flag.as_deref(), Some(kind.name())),
                }
            }
        }
    }
}
