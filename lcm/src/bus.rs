//! The LCM instance: publish, typed subscriptions, event handling.

use crate::ffi;
use crate::filter::ChannelFilter;
use lcmtypes::Message;
use std::cell::Cell;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::fmt;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::ptr::NonNull;
use std::rc::Rc;

/// Errors of the bus.
#[derive(Debug)]
pub enum LcmError {
    /// `lcm_create` refused the URL (bad URL, or no multicast route: see the LCM advice
    /// printed on stderr, e.g. `ip route add 224.0.0.0/4 dev lo`).
    Create(String),
    /// A channel name with a NUL byte or longer than 63 bytes.
    BadChannel(String),
    /// `lcm_subscribe` failed (bad regular expression).
    Subscribe(String),
    /// Encoding failed.
    Encode(lcmtypes::EncodeError),
    /// `lcm_publish` returned an error.
    Publish(String),
    /// `lcm_handle` returned an error.
    Handle,
}

impl fmt::Display for LcmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LcmError::Create(u) => write!(f, "lcm_create failed for URL {u:?}"),
            LcmError::BadChannel(c) => write!(f, "invalid channel name {c:?}"),
            LcmError::Subscribe(c) => write!(f, "lcm_subscribe failed for {c:?}"),
            LcmError::Encode(e) => write!(f, "encode: {e}"),
            LcmError::Publish(c) => write!(f, "lcm_publish failed on {c:?}"),
            LcmError::Handle => write!(f, "lcm_handle failed"),
        }
    }
}

impl std::error::Error for LcmError {}

/// What arrives with each message besides its body.
#[derive(Clone, Copy, Debug)]
pub struct RecvInfo<'a> {
    /// The channel it arrived on.
    pub channel: &'a str,
    /// Receive time [µs since the epoch], as LCM stamps it.
    pub recv_utime: i64,
}

/// A subscription handle, for [`Lcm::unsubscribe`] and its statistics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SubscriptionId(usize);

type RawHandler = dyn FnMut(RecvInfo<'_>, &[u8]) -> bool;

struct Slot {
    /// The channel (or regular expression) subscribed to.
    channel: String,
    handler: Box<RawHandler>,
    received: u64,
    failed: u64,
    failures: Rc<Cell<u64>>,
    panic: Option<Box<dyn std::any::Any + Send>>,
    sub: *mut ffi::lcm_subscription_t,
}

/// An LCM instance (`lcm_t`). Not `Sync`: use one per thread.
pub struct Lcm {
    raw: NonNull<ffi::lcm_t>,
    url: String,
    buf: Vec<u8>,
    channels: Vec<(String, CString)>,
    slots: Vec<Option<Box<Slot>>>,
    failures: Rc<Cell<u64>>,
    /// The kernel-side channel filter of a udpm instance's receive socket.
    filter: Option<ChannelFilter>,
}

unsafe extern "C" fn on_message(
    rbuf: *const ffi::lcm_recv_buf_t,
    channel: *const c_char,
    user: *mut c_void,
) {
    // SAFETY: `user` is the Box<Slot> registered in `subscribe_raw`, alive until unsubscribe;
    // `rbuf` and `channel` are valid for this call (lcm.h `lcm_msg_handler_t`).
    let slot = unsafe { &mut *(user as *mut Slot) };
    let rbuf = unsafe { &*rbuf };
    let data: &[u8] = if rbuf.data_size == 0 || rbuf.data.is_null() {
        &[]
    } else {
        unsafe { std::slice::from_raw_parts(rbuf.data as *const u8, rbuf.data_size as usize) }
    };
    let chan = unsafe { CStr::from_ptr(channel) }.to_str().unwrap_or("");
    let info = RecvInfo {
        channel: chan,
        recv_utime: rbuf.recv_utime,
    };
    slot.received += 1;
    if slot.panic.is_some() {
        return;
    }
    match catch_unwind(AssertUnwindSafe(|| (slot.handler)(info, data))) {
        Ok(true) => {}
        Ok(false) => {
            slot.failed += 1;
            slot.failures.set(slot.failures.get() + 1);
        }
        Err(p) => slot.panic = Some(p),
    }
}

impl Lcm {
    /// Create an instance on `url`; `None` uses `LCM_DEFAULT_URL` or, unset,
    /// [`crate::DEFAULT_URL`].
    pub fn new(url: Option<&str>) -> Result<Lcm, LcmError> {
        let url = match url {
            Some(u) => u.to_string(),
            None => {
                std::env::var("LCM_DEFAULT_URL").unwrap_or_else(|_| crate::DEFAULT_URL.to_string())
            }
        };
        let c = CString::new(url.clone()).map_err(|_| LcmError::Create(url.clone()))?;
        // SAFETY: a valid NUL-terminated URL; lcm_create returns NULL on failure.
        let raw = unsafe { ffi::lcm_create(c.as_ptr()) };
        let raw = NonNull::new(raw).ok_or_else(|| LcmError::Create(url.clone()))?;
        Ok(Lcm {
            raw,
            filter: ChannelFilter::for_url(&url),
            url,
            buf: Vec::new(),
            channels: Vec::new(),
            slots: Vec::new(),
            failures: Rc::new(Cell::new(0)),
        })
    }

    /// The URL this instance was created with.
    pub fn url(&self) -> &str {
        &self.url
    }

    fn channel_cstr(&mut self, channel: &str) -> Result<usize, LcmError> {
        if let Some(i) = self.channels.iter().position(|(c, _)| c == channel) {
            return Ok(i);
        }
        if channel.len() > 63 {
            return Err(LcmError::BadChannel(channel.to_string()));
        }
        let c = CString::new(channel).map_err(|_| LcmError::BadChannel(channel.to_string()))?;
        self.channels.push((channel.to_string(), c));
        Ok(self.channels.len() - 1)
    }

    /// Encode `msg` into the instance's reusable buffer and publish it. After the first
    /// message of a channel and size this allocates nothing.
    pub fn publish<T: Message>(&mut self, channel: &str, msg: &T) -> Result<(), LcmError> {
        let n = msg.encoded_size();
        if self.buf.len() < n {
            self.buf.resize(n, 0);
        }
        let mut buf = std::mem::take(&mut self.buf);
        let r = msg
            .encode_into(&mut buf)
            .map_err(LcmError::Encode)
            .and_then(|n| self.publish_raw(channel, &buf[..n]));
        self.buf = buf;
        r
    }

    /// Publish already-encoded bytes.
    pub fn publish_raw(&mut self, channel: &str, data: &[u8]) -> Result<(), LcmError> {
        let i = self.channel_cstr(channel)?;
        // SAFETY: valid instance, NUL-terminated channel, data pointer/length from a slice.
        let r = unsafe {
            ffi::lcm_publish(
                self.raw.as_ptr(),
                self.channels[i].1.as_ptr(),
                data.as_ptr() as *const c_void,
                data.len() as _,
            )
        };
        if r != 0 {
            return Err(LcmError::Publish(channel.to_string()));
        }
        Ok(())
    }

    /// Subscribe raw bytes on channels matching `channel_regex` (a GLib regular expression,
    /// anchored by LCM). The handler returns `false` to count the message as failed.
    /// `queue_capacity` bounds the messages LCM buffers for it between handle calls (older
    /// ones are dropped by LCM when full; 0 keeps LCM's default of 30).
    pub fn subscribe_raw<F>(
        &mut self,
        channel_regex: &str,
        queue_capacity: usize,
        handler: F,
    ) -> Result<SubscriptionId, LcmError>
    where
        F: FnMut(RecvInfo<'_>, &[u8]) -> bool + 'static,
    {
        let c = CString::new(channel_regex)
            .map_err(|_| LcmError::BadChannel(channel_regex.to_string()))?;
        let mut slot = Box::new(Slot {
            channel: channel_regex.to_string(),
            handler: Box::new(handler),
            received: 0,
            failed: 0,
            failures: self.failures.clone(),
            panic: None,
            sub: std::ptr::null_mut(),
        });
        let user = &mut *slot as *mut Slot as *mut c_void;
        // SAFETY: the slot outlives the subscription (freed only after lcm_unsubscribe).
        let sub =
            unsafe { ffi::lcm_subscribe(self.raw.as_ptr(), c.as_ptr(), Some(on_message), user) };
        if sub.is_null() {
            return Err(LcmError::Subscribe(channel_regex.to_string()));
        }
        if queue_capacity > 0 {
            // SAFETY: `sub` was just returned by lcm_subscribe.
            unsafe { ffi::lcm_subscription_set_queue_capacity(sub, queue_capacity as c_int) };
        }
        slot.sub = sub;
        self.slots.push(Some(slot));
        self.refilter();
        Ok(SubscriptionId(self.slots.len() - 1))
    }

    /// Re-attaches the receive socket's channel filter for the live subscriptions.
    fn refilter(&mut self) {
        if let Some(f) = self.filter.as_mut() {
            let live: Vec<&str> = self
                .slots
                .iter()
                .flatten()
                .map(|s| s.channel.as_str())
                .collect();
            f.update(&live);
        }
    }

    /// How many channels the kernel keeps for this instance on a udpm bus: its subscriptions,
    /// when all are plain channel names (`filter.rs`); `None` when every datagram of the group
    /// reaches it (a regular expression among them, another provider, no socket yet).
    pub fn filtered_channels(&self) -> Option<usize> {
        self.filter.as_ref().and_then(ChannelFilter::kept)
    }

    /// Subscribe typed messages: each message is decoded as `T`; a message that fails to
    /// decode (wrong fingerprint, truncated, malformed) is counted in
    /// [`Lcm::decode_failures`] and dropped, and the subscription carries on.
    pub fn subscribe<T, F>(
        &mut self,
        channel_regex: &str,
        queue_capacity: usize,
        mut handler: F,
    ) -> Result<SubscriptionId, LcmError>
    where
        T: Message,
        F: FnMut(RecvInfo<'_>, T) + 'static,
    {
        self.subscribe_raw(
            channel_regex,
            queue_capacity,
            move |info, data| match T::decode(data) {
                Ok(m) => {
                    handler(info, m);
                    true
                }
                Err(_) => false,
            },
        )
    }

    /// Remove a subscription.
    pub fn unsubscribe(&mut self, id: SubscriptionId) {
        if let Some(slot) = self.slots.get_mut(id.0).and_then(Option::take) {
            // SAFETY: the subscription belongs to this instance and is removed once.
            unsafe { ffi::lcm_unsubscribe(self.raw.as_ptr(), slot.sub) };
            self.refilter();
        }
    }

    /// Messages received and failed (decode errors) by one subscription.
    pub fn subscription_stats(&self, id: SubscriptionId) -> Option<(u64, u64)> {
        self.slots
            .get(id.0)?
            .as_ref()
            .map(|s| (s.received, s.failed))
    }

    /// Messages that failed to decode, over all typed subscriptions.
    pub fn decode_failures(&self) -> u64 {
        self.failures.get()
    }

    /// Wait up to `timeout_ms` for a message and dispatch it (and any queued ones).
    /// Returns `true` if something was handled, `false` on timeout. A panic in a handler is
    /// re-raised here, after LCM's dispatch has unwound cleanly.
    pub fn handle_timeout(&mut self, timeout_ms: i32) -> Result<bool, LcmError> {
        // SAFETY: valid instance.
        let r = unsafe { ffi::lcm_handle_timeout(self.raw.as_ptr(), timeout_ms.max(0)) };
        self.reraise();
        match r {
            r if r > 0 => Ok(true),
            0 => Ok(false),
            _ => Err(LcmError::Handle),
        }
    }

    /// Block until a message arrives and dispatch it.
    pub fn handle(&mut self) -> Result<(), LcmError> {
        // SAFETY: valid instance.
        let r = unsafe { ffi::lcm_handle(self.raw.as_ptr()) };
        self.reraise();
        if r != 0 {
            return Err(LcmError::Handle);
        }
        Ok(())
    }

    /// Dispatch everything already waiting, without blocking.
    pub fn handle_pending(&mut self) -> Result<usize, LcmError> {
        let mut n = 0;
        while self.handle_timeout(0)? {
            n += 1;
        }
        Ok(n)
    }

    fn reraise(&mut self) {
        for s in self.slots.iter_mut().flatten() {
            if let Some(p) = s.panic.take() {
                resume_unwind(p);
            }
        }
    }

    /// The file descriptor that becomes readable when a message waits (`lcm_get_fileno`), for
    /// `poll`/`select` loops.
    pub fn fileno(&self) -> i32 {
        // SAFETY: valid instance.
        unsafe { ffi::lcm_get_fileno(self.raw.as_ptr()) }
    }
}

impl Drop for Lcm {
    fn drop(&mut self) {
        for slot in self.slots.iter_mut().filter_map(Option::take) {
            // SAFETY: each live subscription is removed once before the instance goes.
            unsafe { ffi::lcm_unsubscribe(self.raw.as_ptr(), slot.sub) };
        }
        // SAFETY: created by lcm_create, destroyed once.
        unsafe { ffi::lcm_destroy(self.raw.as_ptr()) };
    }
}
