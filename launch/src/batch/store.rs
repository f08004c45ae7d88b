//! A batch's folder: `batch.json` (what was asked), `runs.jsonl` (one finished run a line, the
//! record of truth) and `runs.csv` (the same rows flat, for spreadsheets and R).
//!
//! Each run is appended and fsynced as it finishes, so a crash or a kill loses at most the
//! runs in flight. `runs.jsonl` is what a resume and a report read; `runs.csv` is rewritten
//! from it when a batch (re)starts, so the two cannot drift apart even if a crash fell between
//! the two appends.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use world::experiment::ExperimentKind;
use world::experiment::chain::Outage;
use world::experiment::lua::LoopOutput;
use world::run::result::RunResult;

pub const MANIFEST: &str = "batch.json";
pub const RUNS_JSONL: &str = "runs.jsonl";
pub const RUNS_CSV: &str = "runs.csv";
const LOCK: &str = ".batch.lock";

/// Manifest format; bumped when a reader of an older folder would misread it.
pub const FORMAT: u32 = 1;

/// Everything that decides a run's outcome besides its seed and sweep value. A folder's
/// rows may only be pooled with runs of equal parameters, which is what resuming checks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// blake3 of the base scenario (file and overrides applied, sweep not), so that an edited
    /// scenario file is caught even under the same name.
    pub scenario_digest: String,
    pub scenario_name: String,
    pub overrides: Vec<String>,
    pub robots: Option<u32>,
    /// `constant` when `--density constant` grows the arena with `--robots`; absent for the
    /// study's arena, which is what folders without the field hold.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<String>,
    pub variant: String,
    pub max_ticks: u64,
    pub until: String,
    pub on_failure: String,
    pub transport: String,
    /// The agent program (`--agent-bin`: path, BLAKE3 of the file, `--agent-arg`s); absent
    /// for `robot-agent`, which is what folders without the field hold.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agent: Option<String>,
    pub sweep_key: Option<String>,
    /// Whether a `rab.range` sweep scales `controller.d_chain` with the range.
    pub sweep_scales_d_chain: bool,
}

/// One invocation of `launch batch` on the folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Session {
    pub command: Vec<String>,
    pub started_unix_s: u64,
    pub jobs: usize,
    /// Runs this invocation set out to do (those not yet recorded).
    pub planned: usize,
    pub recorded: usize,
    pub failed: usize,
    pub wall_s: Option<f64>,
    pub interrupted: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: u32,
    pub params: Params,
    /// The scenario file as given on the command line (informational: the digest decides).
    pub scenario_file: Option<String>,
    /// Every seed asked for so far (a resume may add seeds).
    pub seeds: Vec<u64>,
    /// The sweep's values as given, in order (empty without a sweep).
    pub sweep_values: Vec<String>,
    pub sessions: Vec<Session>,
}

/// A finished run as stored: the run's whole record plus its sweep value.
#[derive(Serialize)]
struct RowOut<'a> {
    sweep_value: Option<f64>,
    #[serde(flatten)]
    result: &'a RunResult,
}

/// The part of a stored run that resuming and reporting need. Read leniently (unknown keys
/// ignored) so that a folder written before `RunResult` grew a key stays readable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub sweep_value: Option<f64>,
    pub seed: u64,
    /// What the run studied; the chain figures that follow are the chain study's.
    #[serde(default, skip_serializing_if = "ExperimentKind::is_default")]
    pub experiment: ExperimentKind,
    pub completed: bool,
    pub completion_tick: Option<u64>,
    pub connected_completion_tick: Option<u64>,
    pub first_target_tick: Option<u64>,
    pub robots_in_chain: u32,
    pub failed_robots: u32,
    pub ticks: u64,
    pub max_ticks: u64,
    pub robots: u32,
    pub wall_s: f64,
    pub digest: String,
    pub transport: String,
    #[serde(default)]
    pub interrupted: bool,
    #[serde(default)]
    pub outages: Vec<Outage>,
    /// What loop functions in Lua wrote: their metrics and rows, and their fault.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_functions: Option<LoopOutput>,
}

impl Row {
    pub fn key(&self) -> RunKey {
        RunKey::new(self.sweep_value, self.seed)
    }

    /// Whether the record is one a run can have produced: its figures agree with each other,
    /// so that no report counts it two ways (completed, yet without a completion tick).
    pub fn check(&self) -> Result<(), String> {
        if self.completed != self.completion_tick.is_some() {
            return Err(format!(
                "field `completion_tick`: is {} but `completed` is {}",
                tick_text(self.completion_tick),
                self.completed
            ));
        }
        if self.max_ticks == 0 {
            return Err("field `max_ticks`: is 0 (a run has at least one tick)".into());
        }
        if self.ticks > self.max_ticks {
            return Err(format!(
                "field `ticks`: {} is more than `max_ticks` {}",
                self.ticks, self.max_ticks
            ));
        }
        for (field, tick) in [
            ("completion_tick", self.completion_tick),
            ("connected_completion_tick", self.connected_completion_tick),
            ("first_target_tick", self.first_target_tick),
        ] {
            if let Some(t) = tick
                && (t == 0 || t > self.ticks)
            {
                return Err(format!(
                    "field `{field}`: tick {t} is not within the run's ticks 1..={}",
                    self.ticks
                ));
            }
        }
        if self.robots == 0 {
            return Err("field `robots`: is 0".into());
        }
        for (field, n) in [
            ("robots_in_chain", self.robots_in_chain),
            ("failed_robots", self.failed_robots),
        ] {
            if n > self.robots {
                return Err(format!(
                    "field `{field}`: {n} is more than `robots` {}",
                    self.robots
                ));
            }
        }
        if !(self.wall_s.is_finite() && self.wall_s >= 0.0) {
            return Err(format!(
                "field `wall_s`: {} is not a time in seconds",
                self.wall_s
            ));
        }
        for o in &self.outages {
            let regained_ok = o
                .regained_tick
                .is_none_or(|r| r > o.lost_tick && r <= self.ticks);
            if o.lost_tick == 0 || o.lost_tick > self.ticks || !regained_ok {
                return Err(format!(
                    "field `outages`: lost at tick {}, regained at {}, is not a stretch \
                     within the run's ticks 1..={}",
                    o.lost_tick,
                    tick_text(o.regained_tick),
                    self.ticks
                ));
            }
        }
        if self.interrupted {
            return Err(
                "field `interrupted`: is true, but a batch records only runs that ended".into(),
            );
        }
        Ok(())
    }
}

fn tick_text(t: Option<u64>) -> String {
    t.map_or_else(|| "null".to_string(), |t| t.to_string())
}

/// One line of `runs.jsonl` as a checked record; the problem names the field at fault.
fn parse_row(line: &[u8]) -> Result<Row, String> {
    let text = std::str::from_utf8(line).map_err(|e| format!("not UTF-8 text: {e}"))?;
    if text.trim().is_empty() {
        return Err("empty line".to_string());
    }
    let mut de = serde_json::Deserializer::from_str(text);
    let row: Row = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = e.path().to_string();
        if field == "." {
            e.inner().to_string()
        } else {
            format!("field `{field}`: {}", e.inner())
        }
    })?;
    de.end().map_err(|e| e.to_string())?;
    row.check()?;
    Ok(row)
}

/// Identifies a run within a batch. Sweep values compare by their bits: they come from
/// parsing the same strings, so equal text gives equal bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RunKey {
    pub sweep_bits: Option<u64>,
    pub seed: u64,
}

impl RunKey {
    pub fn new(sweep_value: Option<f64>, seed: u64) -> RunKey {
        RunKey {
            sweep_bits: sweep_value.map(f64::to_bits),
            seed,
        }
    }
}

/// The CSV columns. Fixed whether or not the batch is a sweep (the sweep column is then
/// empty), so that scripts need not guess.
#[derive(Serialize)]
struct CsvRow<'a> {
    sweep_value: Option<f64>,
    seed: u64,
    completed: bool,
    completion_tick: Option<u64>,
    connected_completion_tick: Option<u64>,
    first_target_tick: Option<u64>,
    robots_in_chain: u32,
    failed_robots: u32,
    ticks: u64,
    robots: u32,
    wall_s: f64,
    digest: &'a str,
    transport: &'a str,
}

impl<'a> From<&'a Row> for CsvRow<'a> {
    fn from(r: &'a Row) -> CsvRow<'a> {
        CsvRow {
            sweep_value: r.sweep_value,
            seed: r.seed,
            completed: r.completed,
            completion_tick: r.completion_tick,
            connected_completion_tick: r.connected_completion_tick,
            first_target_tick: r.first_target_tick,
            robots_in_chain: r.robots_in_chain,
            failed_robots: r.failed_robots,
            ticks: r.ticks,
            robots: r.robots,
            wall_s: r.wall_s,
            digest: &r.digest,
            transport: &r.transport,
        }
    }
}

/// Errors name the file (and line) at fault, since the user has to go and look at it.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}, line {line}: not a run record: {problem}")]
    BadLine {
        path: PathBuf,
        line: usize,
        problem: String,
    },
    #[error("{path}: not a batch manifest: {problem}")]
    BadManifest { path: PathBuf, problem: String },
    #[error("{0}")]
    Other(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What reading `runs.jsonl` found besides the rows.
#[derive(Debug, Default)]
pub struct ReadNotes {
    /// A last line cut short by a crash: (line number, byte offset where it starts).
    pub truncated_tail: Option<(usize, u64)>,
    /// Later records of a run already recorded (ignored).
    pub duplicates: Vec<RunKey>,
}

pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>, StoreError> {
    let path = dir.join(MANIFEST);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io(&path)(e)),
    };
    let manifest: Manifest = serde_json::from_str(&text).map_err(|e| StoreError::BadManifest {
        path: path.clone(),
        problem: e.to_string(),
    })?;
    if manifest.format != FORMAT {
        return Err(StoreError::BadManifest {
            path,
            problem: format!(
                "format {} (this launch reads format {FORMAT})",
                manifest.format
            ),
        });
    }
    Ok(Some(manifest))
}

/// Written to a temporary file and renamed, so a crash leaves the old manifest or the new one.
pub fn write_manifest(dir: &Path, manifest: &Manifest) -> Result<(), StoreError> {
    let path = dir.join(MANIFEST);
    let mut text = serde_json::to_string_pretty(manifest)
        .map_err(|e| StoreError::Other(format!("cannot encode the manifest: {e}")))?;
    text.push('\n');
    write_atomic(&path, text.as_bytes())
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
    protocol::args::write_atomic(path, bytes).map_err(StoreError::Other)
}

/// Reads every finished run. Only a last line without its newline is cut short: that is what
/// a crash during an append leaves (the line and its newline go out in one write), and the run
/// it held is simply not recorded. Any complete line that is not a valid run record is an
/// error naming the file, the line and the field, since dropping it would lose a run quietly.
pub fn read_rows(dir: &Path) -> Result<(Vec<Row>, ReadNotes), StoreError> {
    let path = dir.join(RUNS_JSONL);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok((Vec::new(), ReadNotes::default()));
        }
        Err(e) => return Err(io(&path)(e)),
    };
    let mut rows: Vec<Row> = Vec::new();
    let mut notes = ReadNotes::default();
    let mut seen = std::collections::HashSet::new();
    let mut offset = 0usize;
    let mut line_no = 0usize;
    while offset < bytes.len() {
        line_no += 1;
        let Some(end) = bytes[offset..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|p| offset + p)
        else {
            notes.truncated_tail = Some((line_no, offset as u64));
            break;
        };
        let row = parse_row(&bytes[offset..end]).map_err(|problem| StoreError::BadLine {
            path: path.clone(),
            line: line_no,
            problem,
        })?;
        if seen.insert(row.key()) {
            rows.push(row);
        } else {
            notes.duplicates.push(row.key());
        }
        offset = end + 1;
    }
    Ok((rows, notes))
}

/// Refuses a second writer on the same folder; held for the life of the returned file.
pub fn lock(dir: &Path) -> Result<File, StoreError> {
    let path = dir.join(LOCK);
    let f = OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(io(&path))?;
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(std::fs::TryLockError::WouldBlock) => Err(StoreError::Other(format!(
            "{}: another `launch batch` is writing this folder",
            dir.display()
        ))),
        Err(std::fs::TryLockError::Error(e)) => Err(io(&path)(e)),
    }
}

/// Appends runs to both files, each write followed by an fsync.
pub struct Appender {
    jsonl_path: PathBuf,
    jsonl: File,
    csv_path: PathBuf,
    csv: csv::Writer<File>,
}

impl Appender {
    /// Drops a truncated tail of `runs.jsonl` (so the next append starts on a fresh line),
    /// then rewrites `runs.csv` from the rows that survive.
    pub fn open(dir: &Path, rows: &[Row], notes: &ReadNotes) -> Result<Appender, StoreError> {
        let jsonl_path = dir.join(RUNS_JSONL);
        let jsonl = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&jsonl_path)
            .map_err(io(&jsonl_path))?;
        if let Some((_, at)) = notes.truncated_tail {
            jsonl.set_len(at).map_err(io(&jsonl_path))?;
            jsonl.sync_all().map_err(io(&jsonl_path))?;
        }
        let csv_path = dir.join(RUNS_CSV);
        let mut buf = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        write_csv_header(&mut buf, &csv_path)?;
        for r in rows {
            buf.serialize(CsvRow::from(r))
                .map_err(|e| csv_err(&csv_path, e))?;
        }
        let bytes = buf
            .into_inner()
            .map_err(|e| StoreError::Other(format!("{}: {e}", csv_path.display())))?;
        write_atomic(&csv_path, &bytes)?;
        let file = OpenOptions::new()
            .append(true)
            .open(&csv_path)
            .map_err(io(&csv_path))?;
        let csv = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(file);
        Ok(Appender {
            jsonl_path,
            jsonl,
            csv_path,
            csv,
        })
    }

    /// The JSON line goes first: it is the record of truth, and the CSV is rebuilt from it.
    pub fn append(
        &mut self,
        sweep_value: Option<f64>,
        result: &RunResult,
    ) -> Result<Row, StoreError> {
        let mut line = serde_json::to_string(&RowOut {
            sweep_value,
            result,
        })
        .map_err(|e| StoreError::Other(format!("cannot encode a run: {e}")))?;
        let row = parse_row(line.as_bytes())
            .map_err(|e| StoreError::Other(format!("a run record does not read back: {e}")))?;
        line.push('\n');
        self.jsonl
            .write_all(line.as_bytes())
            .map_err(io(&self.jsonl_path))?;
        self.jsonl.sync_data().map_err(io(&self.jsonl_path))?;
        self.csv
            .serialize(CsvRow::from(&row))
            .map_err(|e| csv_err(&self.csv_path, e))?;
        self.csv.flush().map_err(io(&self.csv_path))?;
        self.csv.get_ref().sync_data().map_err(io(&self.csv_path))?;
        Ok(row)
    }
}

/// The header is written by hand because serde writes it only with the first record, and an
/// empty batch should still have one.
fn write_csv_header(w: &mut csv::Writer<Vec<u8>>, path: &Path) -> Result<(), StoreError> {
    w.write_record(CSV_COLUMNS).map_err(|e| csv_err(path, e))
}

pub const CSV_COLUMNS: [&str; 13] = [
    "sweep_value",
    "seed",
    "completed",
    "completion_tick",
    "connected_completion_tick",
    "first_target_tick",
    "robots_in_chain",
    "failed_robots",
    "ticks",
    "robots",
    "wall_s",
    "digest",
    "transport",
];

fn csv_err(path: &Path, e: csv::Error) -> StoreError {
    StoreError::Other(format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row_json(seed: u64) -> String {
        format!(
            r#"{{"sweep_value":null,"seed":{seed},"completed":true,"completion_tick":10,"connected_completion_tick":null,"first_target_tick":5,"robots_in_chain":3,"failed_robots":0,"ticks":10,"max_ticks":100,"robots":10,"wall_s":0.5,"digest":"ab","transport":"inproc","extra_key":[1,2]}}"#
        )
    }

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("chainsim-store-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_truncated_last_line_is_dropped_and_cut_on_resume() {
        let d = dir("trunc");
        let text = format!("{}\n{}\n{}", row_json(1), row_json(2), &row_json(3)[..40]);
        std::fs::write(d.join(RUNS_JSONL), &text).unwrap();
        let (rows, notes) = read_rows(&d).unwrap();
        assert_eq!(rows.iter().map(|r| r.seed).collect::<Vec<_>>(), [1, 2]);
        let (line, at) = notes.truncated_tail.unwrap();
        assert_eq!(line, 3);
        Appender::open(&d, &rows, &notes).unwrap();
        let after = std::fs::read_to_string(d.join(RUNS_JSONL)).unwrap();
        assert_eq!(after.len() as u64, at);
        assert!(after.ends_with('\n'));
        let csv = std::fs::read_to_string(d.join(RUNS_CSV)).unwrap();
        assert_eq!(csv.lines().count(), 3, "{csv}");
        assert!(csv.starts_with("sweep_value,seed,completed"));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_bad_line_in_the_middle_is_an_error_naming_it() {
        let d = dir("bad");
        let text = format!("{}\nnot json\n{}\n", row_json(1), row_json(2));
        std::fs::write(d.join(RUNS_JSONL), &text).unwrap();
        let e = read_rows(&d).unwrap_err().to_string();
        assert!(e.contains("runs.jsonl, line 2"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_complete_last_line_is_never_taken_for_a_cut_short_one() {
        let d = dir("complete");
        let bad_type = row_json(2).replace(r#""ticks":10"#, r#""ticks":"ten""#);
        std::fs::write(d.join(RUNS_JSONL), format!("{}\n{bad_type}\n", row_json(1))).unwrap();
        let e = read_rows(&d).unwrap_err().to_string();
        assert!(
            e.contains("runs.jsonl, line 2") && e.contains("field `ticks`"),
            "{e}"
        );
        std::fs::write(d.join(RUNS_JSONL), format!("{}\nnot json\n", row_json(1))).unwrap();
        let e = read_rows(&d).unwrap_err().to_string();
        assert!(e.contains("runs.jsonl, line 2"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn inconsistent_records_are_errors_naming_the_field() {
        let d = dir("inconsistent");
        for (from, to, field) in [
            (
                r#""completion_tick":10"#,
                r#""completion_tick":null"#,
                "completion_tick",
            ),
            (
                r#""completed":true"#,
                r#""completed":false"#,
                "completion_tick",
            ),
            (r#""ticks":10"#, r#""ticks":1000"#, "ticks"),
            (
                r#""first_target_tick":5"#,
                r#""first_target_tick":11"#,
                "first_target_tick",
            ),
            (
                r#""robots_in_chain":3"#,
                r#""robots_in_chain":11"#,
                "robots_in_chain",
            ),
            (r#""robots":10"#, r#""robots":0"#, "robots"),
            (r#""seed":1"#, r#""seed":-1"#, "seed"),
            (r#""transport":"inproc","#, r#""#, "transport"),
        ] {
            let line = row_json(1).replace(from, to);
            assert_ne!(line, row_json(1), "{from}");
            std::fs::write(d.join(RUNS_JSONL), format!("{line}\n")).unwrap();
            let e = read_rows(&d).unwrap_err().to_string();
            assert!(
                e.contains("runs.jsonl, line 1") && e.contains(&format!("`{field}`")),
                "{from} -> {to}: {e}"
            );
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn duplicates_are_noted_not_counted_twice() {
        let d = dir("dup");
        let text = format!("{}\n{}\n{}\n", row_json(1), row_json(2), row_json(1));
        std::fs::write(d.join(RUNS_JSONL), &text).unwrap();
        let (rows, notes) = read_rows(&d).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(notes.duplicates, vec![RunKey::new(None, 1)]);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_missing_folder_reads_as_empty_and_a_bad_manifest_is_named() {
        let d = dir("manifest");
        assert!(read_manifest(&d).unwrap().is_none());
        assert!(read_rows(&d).unwrap().0.is_empty());
        std::fs::write(d.join(MANIFEST), "{").unwrap();
        let e = read_manifest(&d).unwrap_err().to_string();
        assert!(e.contains("batch.json: not a batch manifest"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
