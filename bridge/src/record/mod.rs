//! MCAP recording (ros1 profile): ROS 1 messages on named topics, chunked and zstd-compressed,
//! readable by Foxglove, the `mcap` CLI and the Python `mcap` + `mcap-ros1-support` packages.
//!
//! Crash safety: a chunk is closed and flushed to the file as soon as it holds
//! [`RecorderOptions::chunk_bytes`] of messages or spans [`RecorderOptions::chunk_span_ns`] of
//! log time, so a crash (or a kill) loses at most the chunk being built; the file's readable
//! prefix is every closed chunk (a streaming reader recovers it; the summary section is only
//! written by [`McapRecorder::finish`]).
//!
//! Schemas are `ros1msg` with the full concatenated definition (`DEFINITION`), channels use
//! message encoding `ros1`, payloads are the ROS 1 serialisation of
//! [`agrinav_lcm_types::ros1`] types.

pub mod bag;
pub mod external;
pub mod run;

use agrinav_controller::step::{Inputs, Outputs};
use agrinav_controller::vision::FrameView;

use agrinav_lcm_types::ros1::{EncodeError, Ros1Message};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use thiserror::Error;

/// Errors of the recorder.
#[derive(Debug, Error)]
pub enum RecordError {
    /// The file could not be created.
    #[error("cannot create {path}: {source}")]
    Create {
        /// Path.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The MCAP writer failed (I/O or format).
    #[error("MCAP write failed: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message could not be serialised.
    #[error(transparent)]
    Encode(#[from] EncodeError),
}

/// A hook a node calls after every controller step with the step's inputs and outputs, and
/// with every frame it hands to `Controller::prepare_frame` between steps (to record them, see
/// [`run::SharedRecorder::observer`]).
pub struct StepObserver(pub Box<dyn StepHook>);

/// What a [`StepObserver`] calls. Any `FnMut(&Inputs, &Outputs) + Send` is one (ignoring
/// prepared frames).
pub trait StepHook: Send {
    /// After a step.
    fn step(&mut self, inputs: &Inputs<'_>, out: &Outputs);
    /// After `Controller::prepare_frame(frame)`.
    fn frame(&mut self, _frame: &FrameView<'_>) {}
}

impl<F: FnMut(&Inputs<'_>, &Outputs) + Send> StepHook for F {
    fn step(&mut self, inputs: &Inputs<'_>, out: &Outputs) {
        self(inputs, out)
    }
}

impl StepObserver {
    /// Calls the hook after a step.
    pub fn call(&mut self, inputs: &Inputs<'_>, out: &Outputs) {
        self.0.step(inputs, out)
    }

    /// Calls the hook after a frame was prepared.
    pub fn frame(&mut self, frame: &FrameView<'_>) {
        self.0.frame(frame)
    }
}

impl std::fmt::Debug for StepObserver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("StepObserver")
    }
}

/// Recorder settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecorderOptions {
    /// Close a chunk once it holds this many message bytes (uncompressed).
    pub chunk_bytes: u64,
    /// Close a chunk once its messages span this much log time.
    pub chunk_span_ns: u64,
    /// zstd (true) or lz4 (false).
    pub zstd: bool,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            chunk_bytes: 1 << 20,
            chunk_span_ns: 1_000_000_000,
            zstd: true,
        }
    }
}

/// A channel added to a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel(u16);

/// Writes ROS 1 messages into an MCAP file.
pub struct McapRecorder {
    w: Option<mcap::Writer<BufWriter<File>>>,
    opts: RecorderOptions,
    buf: Vec<u8>,
    chunk_bytes: u64,
    chunk_start_ns: Option<u64>,
    seq: BTreeMap<u16, u32>,
    messages: u64,
}

impl McapRecorder {
    /// Creates (truncates) `path`.
    pub fn create(path: &Path, opts: RecorderOptions) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.display().to_string(),
            source,
        })?;
        let compression = if opts.zstd {
            mcap::Compression::Zstd
        } else {
            mcap::Compression::Lz4
        };
        // The writer's own chunk limit is set above ours so that chunk boundaries are ours
        // (and each closed chunk is flushed).
        let w = mcap::WriteOptions::new()
            .profile("ros1")
            .compression(Some(compression))
            .chunk_size(Some(opts.chunk_bytes.saturating_mul(2).max(1 << 16)))
            .create(BufWriter::new(file))?;
        Ok(McapRecorder {
            w: Some(w),
            opts,
            buf: Vec::new(),
            chunk_bytes: 0,
            chunk_start_ns: None,
            seq: BTreeMap::new(),
            messages: 0,
        })
    }

    fn writer(&mut self) -> &mut mcap::Writer<BufWriter<File>> {
        // Only `finish` takes the writer, and it consumes `self`.
        self.w.as_mut().expect("recorder used after finish")
    }

    /// Adds (or finds) the channel for topic `topic` carrying `M`.
    pub fn channel<M: Ros1Message>(&mut self, topic: &str) -> Result<Channel, RecordError> {
        let w = self.writer();
        let schema = w.add_schema(M::ROS_TYPE, "ros1msg", M::DEFINITION.as_bytes())?;
        let mut meta = BTreeMap::new();
        meta.insert("md5sum".to_string(), M::MD5SUM.to_string());
        let id = w.add_channel(schema, topic, "ros1", &meta)?;
        Ok(Channel(id))
    }

    /// Adds (or finds) a channel of non-ROS messages: `message_encoding` names the payload
    /// format, `schema` is `(name, encoding, data)` or `None` for schemaless channels.
    pub fn raw_channel(
        &mut self,
        topic: &str,
        message_encoding: &str,
        schema: Option<(&str, &str, &[u8])>,
    ) -> Result<Channel, RecordError> {
        let w = self.writer();
        let schema_id = match schema {
            Some((name, enc, data)) => w.add_schema(name, enc, data)?,
            None => 0,
        };
        let id = w.add_channel(schema_id, topic, message_encoding, &BTreeMap::new())?;
        Ok(Channel(id))
    }

    /// Writes one already-encoded message.
    pub fn write_raw(
        &mut self,
        ch: Channel,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let seq = self.seq.entry(ch.0).or_insert(0);
        let header = mcap::records::MessageHeader {
            channel_id: ch.0,
            sequence: *seq,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        *seq = seq.wrapping_add(1);
        self.writer().write_to_known_channel(&header, data)?;
        self.chunk_bytes += data.len() as u64;
        self.after_write(log_time_ns)
    }

    fn after_write(&mut self, log_time_ns: u64) -> Result<(), RecordError> {
        self.messages += 1;
        let start = *self.chunk_start_ns.get_or_insert(log_time_ns);
        if self.chunk_bytes >= self.opts.chunk_bytes
            || log_time_ns.saturating_sub(start) >= self.opts.chunk_span_ns
        {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes one message with its log and publish times (ns since the Unix epoch).
    pub fn write<M: Ros1Message>(
        &mut self,
        ch: Channel,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &M,
    ) -> Result<(), RecordError> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        let r = match msg.encode_into(&mut buf) {
            Ok(()) => self.write_raw(ch, log_time_ns, publish_time_ns, &buf),
            Err(e) => Err(e.into()),
        };
        self.buf = buf;
        r
    }

    /// Closes the current chunk and flushes it to the file.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.writer().flush()?;
        self.chunk_bytes = 0;
        self.chunk_start_ns = None;
        Ok(())
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes the last chunk and the summary (indexes, statistics) and closes the file.
    pub fn finish(mut self) -> Result<(), RecordError> {
        if let Some(mut w) = self.w.take() {
            w.finish()?;
        }
        Ok(())
    }
}
