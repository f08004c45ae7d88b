//! Recorded runs: what `launch snapshot` and `launch replay` draw from. The file format with
//! its writer and reader ([`format`]), and the recorder that writes one during a run
//! ([`recorder`]).

pub mod format;
pub mod recorder;

pub use format::{
    FLUSH_EVERY, FORMAT_VERSION, LINKS_RULE, MAGIC, RobotRecord, Trace, TraceEnd, TraceError,
    TraceFrame, TraceHeader, TraceReader, TraceWriter,
};
pub use recorder::{
    RecordedRunError, Tee, TraceOptions, TraceRecorder, TraceSummary, header_for, run_session,
};
