//! Reading a script's source: a regular file of bounded size, loaded as text.

use std::path::Path;

use mlua::chunk::ChunkMode;
use mlua::{Function, Lua, Table};

use crate::LUA_SOURCE_MAX_BYTES;

/// Why a source did not load.
pub enum LoadError {
    /// The file cannot be read: the reason.
    Io(String),
    Lua(mlua::Error),
}

/// Reads a file of at most `max` bytes that must be a regular file: a Lua source, an ARGoS
/// experiment. It is opened without waiting (`O_NONBLOCK`: opening a FIFO for reading would
/// wait for a writer, a terminal or a serial line for its carrier) and checked to be a
/// regular file before one byte is read, so that `/dev/zero`, a FIFO or a folder is refused
/// at once instead of read without end or waited on. `limit` names `max` in the message.
pub fn read_regular_file(path: &Path, max: u64, limit: &str) -> Result<Vec<u8>, String> {
    use std::io::Read;
    use std::os::unix::fs::OpenOptionsExt;
    let f = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(|e| format!("cannot read: {e}"))?;
    let meta = f.metadata().map_err(|e| format!("cannot read: {e}"))?;
    if !meta.is_file() {
        return Err(format!(
            "not a regular file (a {})",
            kind_of(&meta.file_type())
        ));
    }
    let mut bytes = Vec::new();
    f.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read: {e}"))?;
    if bytes.len() as u64 > max {
        return Err(format!("longer than {limit} ({max} bytes)"));
    }
    Ok(bytes)
}

fn kind_of(t: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_dir() {
        "folder"
    } else if t.is_fifo() {
        "FIFO"
    } else if t.is_char_device() {
        "character device"
    } else if t.is_block_device() {
        "block device"
    } else if t.is_socket() {
        "socket"
    } else {
        "special file"
    }
}

/// Loads a Lua source file as `luaL_loadfile` does (a first line starting with `#` and a UTF-8
/// byte order mark are skipped), named `@path` so that messages read `path:line:`. Bytecode is
/// refused: a crafted chunk can crash the interpreter.
pub fn load_file(lua: &Lua, path: &Path, env: Option<Table>) -> Result<Function, LoadError> {
    let mut bytes = read_regular_file(path, LUA_SOURCE_MAX_BYTES, "LUA_SOURCE_MAX_BYTES")
        .map_err(LoadError::Io)?;
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    if bytes.first() == Some(&b'#') {
        // Keep the newline so that line numbers stay right.
        let end = bytes
            .iter()
            .position(|&b| b == b'\n')
            .unwrap_or(bytes.len());
        bytes.drain(..end);
    }
    let mut chunk = lua
        .load(bytes)
        .set_name(format!("@{}", path.display()))
        .set_mode(ChunkMode::Text);
    if let Some(env) = env {
        chunk = chunk.set_environment(env);
    }
    chunk.into_function().map_err(LoadError::Lua)
}
