//! LCM log files (LCM "Log file format"; `eventlog.h`): a sequence of events, each a 28-byte
//! big-endian header (sync word 0xEDA1DA01, event number, timestamp µs, channel and data
//! lengths), the channel and the data.

use crate::ffi;
use std::ffi::{c_void, CStr, CString};
use std::path::Path;
use std::ptr::NonNull;

/// One logged message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogEvent {
    /// Event number as written (the writer's own counter, from 0).
    pub event_number: i64,
    /// Receive time [µs since the epoch].
    pub timestamp: i64,
    pub channel: String,
    pub data: Vec<u8>,
}

/// Errors opening or writing a log.
#[derive(Debug)]
pub enum LogError {
    Open(String),
    Write(String),
}

impl std::fmt::Display for LogError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LogError::Open(p) => write!(f, "cannot open log {p}"),
            LogError::Write(p) => write!(f, "cannot write log {p}"),
        }
    }
}

impl std::error::Error for LogError {}

struct Eventlog(NonNull<ffi::lcm_eventlog_t>);

// SAFETY: an `lcm_eventlog_t` is a `FILE*` and an event counter owned by this handle alone
// (no shared or thread-local state in liblcm's eventlog.c), so it may move to another thread;
// it is not `Sync`, and `&mut` access keeps it to one thread at a time.
unsafe impl Send for Eventlog {}

impl Eventlog {
    fn open(path: &Path, mode: &str) -> Result<Eventlog, LogError> {
        let p = path.display().to_string();
        let c = CString::new(p.clone()).map_err(|_| LogError::Open(p.clone()))?;
        let m = CString::new(mode).unwrap();
        // SAFETY: valid C strings; NULL on failure.
        let raw = unsafe { ffi::lcm_eventlog_create(c.as_ptr(), m.as_ptr()) };
        NonNull::new(raw).map(Eventlog).ok_or(LogError::Open(p))
    }
}

impl Drop for Eventlog {
    fn drop(&mut self) {
        // SAFETY: created by lcm_eventlog_create, destroyed once (flushes and closes).
        unsafe { ffi::lcm_eventlog_destroy(self.0.as_ptr()) };
    }
}

/// Reads a log from start to end: an iterator of [`LogEvent`]. Like liblcm's reader it
/// resynchronises on the sync word after corrupt bytes.
pub struct LogReader {
    log: Eventlog,
}

impl LogReader {
    /// Open `path` for reading.
    pub fn open(path: impl AsRef<Path>) -> Result<LogReader, LogError> {
        Ok(LogReader {
            log: Eventlog::open(path.as_ref(), "r")?,
        })
    }
}

impl Iterator for LogReader {
    type Item = LogEvent;

    fn next(&mut self) -> Option<LogEvent> {
        // SAFETY: valid log; the event is copied and freed before returning.
        unsafe {
            let ev = ffi::lcm_eventlog_read_next_event(self.log.0.as_ptr());
            if ev.is_null() {
                return None;
            }
            let e = &*ev;
            let channel = if e.channel.is_null() {
                String::new()
            } else {
                String::from_utf8_lossy(CStr::from_ptr(e.channel).to_bytes()).into_owned()
            };
            let data = if e.datalen > 0 && !e.data.is_null() {
                std::slice::from_raw_parts(e.data as *const u8, e.datalen as usize).to_vec()
            } else {
                Vec::new()
            };
            let out = LogEvent {
                event_number: e.eventnum,
                timestamp: e.timestamp,
                channel,
                data,
            };
            ffi::lcm_eventlog_free_event(ev);
            Some(out)
        }
    }
}

/// Writes a log; event numbers count from 0 (liblcm overwrites the given number).
pub struct LogWriter {
    log: Eventlog,
    path: String,
}

impl LogWriter {
    /// Create (truncate) `path`.
    pub fn create(path: impl AsRef<Path>) -> Result<LogWriter, LogError> {
        Ok(LogWriter {
            log: Eventlog::open(path.as_ref(), "w")?,
            path: path.as_ref().display().to_string(),
        })
    }

    /// Append one event.
    pub fn write(&mut self, timestamp: i64, channel: &str, data: &[u8]) -> Result<(), LogError> {
        let c = CString::new(channel).map_err(|_| LogError::Write(self.path.clone()))?;
        let mut ev = ffi::lcm_eventlog_event_t {
            eventnum: 0,
            timestamp,
            channellen: channel.len() as i32,
            datalen: data.len() as i32,
            channel: c.as_ptr() as *mut _,
            data: data.as_ptr() as *mut c_void,
        };
        // SAFETY: the event points at live buffers for the duration of the call.
        let r = unsafe { ffi::lcm_eventlog_write_event(self.log.0.as_ptr(), &mut ev) };
        if r != 0 {
            return Err(LogError::Write(self.path.clone()));
        }
        Ok(())
    }
}
