//! [`FileTail`]: the complete lines appended to a file since the last poll (`tail -F` for one
//! file), for processes that follow another's output: the recorder's `/log` (the processes'
//! log files), the bridge's `events` (the launcher's `events.jsonl`).

use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Follows one file: where it was read up to, and the line begun but not yet ended there.
#[derive(Debug, Clone, Default)]
pub struct FileTail {
    path: PathBuf,
    offset: u64,
    partial: String,
}

impl FileTail {
    /// Follows `path` from its start (it need not exist yet).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        FileTail {
            path: path.into(),
            offset: 0,
            partial: String::new(),
        }
    }

    /// The file followed.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Calls `f` with every complete line (without its `\n` and trailing white space; empty
    /// lines skipped) appended since the last poll. A missing or unreadable file yields
    /// nothing; a file shorter than before (truncated, replaced) is read again from its start.
    pub fn poll(&mut self, mut f: impl FnMut(&str)) {
        let Ok(mut file) = std::fs::File::open(&self.path) else {
            return;
        };
        let len = file.metadata().map_or(0, |m| m.len());
        if len < self.offset {
            self.offset = 0;
            self.partial.clear();
        }
        if len == self.offset || file.seek(SeekFrom::Start(self.offset)).is_err() {
            return;
        }
        let mut buf = Vec::new();
        if file.read_to_end(&mut buf).is_err() {
            return;
        }
        self.offset += buf.len() as u64;
        self.partial.push_str(&String::from_utf8_lossy(&buf));
        while let Some(end) = self.partial.find('\n') {
            let line = self.partial[..end].trim_end();
            if !line.is_empty() {
                f(line);
            }
            self.partial.drain(..=end);
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn complete_lines_once_each_a_partial_line_when_it_ends_and_a_truncation_from_the_start() {
        let dir = std::env::temp_dir().join(format!("aerobot-tail-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("events.jsonl");
        let _ = std::fs::remove_file(&path);
        let mut tail = FileTail::new(&path);
        let mut lines = Vec::new();
        tail.poll(|l| lines.push(l.to_owned()));
        assert!(lines.is_empty(), "no file yet");
        let mut f = std::fs::File::create(&path).unwrap();
        f.write_all(b"one\n\ntwo\nthr").unwrap();
        tail.poll(|l| lines.push(l.to_owned()));
        assert_eq!(lines, ["one", "two"]);
        f.write_all(b"ee  \n").unwrap();
        tail.poll(|l| lines.push(l.to_owned()));
        tail.poll(|l| lines.push(l.to_owned()));
        assert_eq!(lines, ["one", "two", "three"]);
        std::fs::write(&path, b"new\n").unwrap();
        tail.poll(|l| lines.push(l.to_owned()));
        assert_eq!(lines.last().map(String::as_str), Some("new"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
