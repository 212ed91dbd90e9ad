//! A bounded pass over an MCAP file before the `mcap` crate's message stream reads it.
//!
//! `mcap::MessageStream` reserves what a record or a chunk declares before it has checked it:
//! a corrupt chunk size, or a flipped byte inside a chunk's compressed data that decompresses
//! into an inner record of absurd length (both found by `tests/fuzz_decode.rs`: 2252239849586697
//! and 2199535452937 bytes), aborted the whole process on the failed allocation instead of
//! failing the read. [`check`] first runs the crate's sans-I/O reader over the file with a
//! record length limit of [`RECORD_LIMIT`] and each chunk's CRC checked before its records are
//! parsed, so such a file fails with an error and nothing larger than the limit is reserved.

use std::io::Read;

use mcap::McapError;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// Largest record or chunk (compressed or not) a recording may have, bytes. The Foxglove
/// SDK's writer cuts chunks at about 1 MiB; this leaves two orders of magnitude.
pub const RECORD_LIMIT: usize = 256 * 1024 * 1024;

/// Reads every record of `bytes` (decompressing and CRC-checking each chunk first) within
/// [`RECORD_LIMIT`]; the first error the reader finds, if any.
pub fn check(bytes: &[u8]) -> Result<(), McapError> {
    let options = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(RECORD_LIMIT);
    let mut reader = LinearReader::new_with_options(options);
    let mut cursor = std::io::Cursor::new(bytes);
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(n) => {
                let n = n.min(RECORD_LIMIT);
                // Reading from memory cannot fail.
                let written = cursor.read(reader.insert(n)).unwrap_or(0);
                reader.notify_read(written);
            }
            LinearReadEvent::Record { .. } => {}
        }
    }
    Ok(())
}
