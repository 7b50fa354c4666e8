//! A safe handle on one liblcm instance: create, publish, subscribe, unsubscribe, handle,
//! handle_timeout, fileno.
//!
//! Rules this wrapper enforces (see `shared/reference/lcm.md`):
//! - subscription closures are boxed and owned by the [`Lcm`], so they outlive every callback
//!   liblcm can make (they are dropped only after `lcm_destroy` or `lcm_unsubscribe`);
//! - every callback trampoline runs the closure under `catch_unwind`: a panic is counted
//!   ([`Lcm::callback_panics`]) and never unwinds into C;
//! - channel names are checked against `LCM_MAX_CHANNEL_NAME_LENGTH` (63 bytes) before publishing,
//!   because `memq://` silently accepts longer ones while `udpm://` rejects them.

use super::ffi;
use std::ffi::{CStr, CString, c_char, c_void};
use std::os::fd::RawFd;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::ptr::NonNull;
use std::time::Duration;

/// Longest channel name LCM carries, in bytes.
pub const MAX_CHANNEL_LEN: usize = ffi::LCM_MAX_CHANNEL_NAME_LENGTH as usize;

/// Errors from the LCM transport.
#[derive(Debug, thiserror::Error)]
pub enum LcmError {
    /// `lcm_create` returned NULL (bad URL, no multicast route, missing log file...). liblcm
    /// prints its own reason on stderr.
    #[error("lcm_create({url:?}) failed (see liblcm's message on stderr)")]
    Create {
        /// The provider URL.
        url: String,
    },
    /// A channel name or pattern is empty, too long or contains NUL.
    #[error("invalid channel {channel:?}: {reason}")]
    Channel {
        /// The name as given.
        channel: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A message is larger than LCM can carry.
    #[error("message of {len} B exceeds LCM's maximum of {max} B")]
    TooLarge {
        /// Its size.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// `lcm_publish` failed.
    #[error("lcm_publish on {channel:?} failed")]
    Publish {
        /// The channel.
        channel: String,
    },
    /// `lcm_subscribe` returned NULL.
    #[error("lcm_subscribe to {pattern:?} failed")]
    Subscribe {
        /// The pattern.
        pattern: String,
    },
    /// The subscription is not (or no longer) registered on this instance.
    #[error("unknown subscription")]
    UnknownSubscription,
    /// `lcm_handle` / `lcm_handle_timeout` returned an error.
    #[error("lcm_handle failed")]
    Handle,
    /// Encoding a typed message failed.
    #[error(transparent)]
    Encode(#[from] agrinav_lcm_types::lcm::EncodeError),
}

/// One received message, as a subscription closure sees it.
#[derive(Debug, Clone, Copy)]
pub struct Received<'a> {
    /// The channel it arrived on.
    pub channel: &'a str,
    /// The raw message (fingerprint first, for lcm-gen types).
    pub data: &'a [u8],
    /// Receive time, µs since the epoch (dispatch time for `file://` readers).
    pub recv_utime: i64,
}

/// What one `handle_timeout` call did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Handled {
    /// One message was dispatched.
    Message,
    /// The timeout passed with nothing to dispatch.
    Timeout,
    /// A `file://` reader reached the end of its log.
    EndOfLog,
}

/// Identifies one subscription on one [`Lcm`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SubscriptionId(u64);

type Callback = dyn FnMut(&Received<'_>);

struct Slot {
    callback: Box<Callback>,
    panics: u64,
}

struct Subscription {
    id: u64,
    raw: NonNull<ffi::lcm_subscription_t>,
    // Boxed so its address (passed to C as user data) is stable while the Vec moves.
    slot: Box<Slot>,
}

/// One liblcm instance and the closures subscribed on it.
pub struct Lcm {
    raw: NonNull<ffi::lcm_t>,
    subs: Vec<Subscription>,
    next_id: u64,
    is_file_reader: bool,
    dropped_panics: u64,
}

impl std::fmt::Debug for Lcm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lcm")
            .field("subscriptions", &self.subs.len())
            .finish_non_exhaustive()
    }
}

fn check_channel(channel: &str) -> Result<CString, LcmError> {
    let bad = |reason| LcmError::Channel {
        channel: channel.to_string(),
        reason,
    };
    if channel.is_empty() {
        return Err(bad("empty"));
    }
    if channel.len() > MAX_CHANNEL_LEN {
        return Err(bad("longer than 63 bytes"));
    }
    CString::new(channel).map_err(|_| bad("contains NUL"))
}

unsafe extern "C" fn trampoline(
    rbuf: *const ffi::lcm_recv_buf_t,
    channel: *const c_char,
    user: *mut c_void,
) {
    // Nothing may unwind into liblcm: everything, including the pointer handling, is inside
    // catch_unwind, and a panic is only counted.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        if rbuf.is_null() || channel.is_null() || user.is_null() {
            return;
        }
        // SAFETY: `user` is the `*mut Slot` registered in `subscribe`; the Box it points into is
        // owned by the `Lcm` and outlives the subscription, and liblcm calls back only from
        // `lcm_handle*`, which `Lcm::handle*` invoke with `&mut self`, so nothing else aliases it.
        let slot = unsafe { &mut *(user as *mut Slot) };
        // SAFETY: liblcm passes a valid receive buffer and NUL-terminated channel for the
        // duration of the callback.
        let (rbuf, channel) = unsafe { (&*rbuf, CStr::from_ptr(channel)) };
        let data = if rbuf.data.is_null() || rbuf.data_size == 0 {
            &[][..]
        } else {
            // SAFETY: `data` points to `data_size` readable bytes for the callback's duration.
            unsafe { std::slice::from_raw_parts(rbuf.data as *const u8, rbuf.data_size as usize) }
        };
        let msg = Received {
            channel: channel.to_str().unwrap_or(""),
            data,
            recv_utime: rbuf.recv_utime,
        };
        if catch_unwind(AssertUnwindSafe(|| (slot.callback)(&msg))).is_err() {
            slot.panics += 1;
        }
    }));
}

impl Lcm {
    /// Creates an instance on `url` (`""` means liblcm's default, `$LCM_DEFAULT_URL` or udpm).
    /// Examples: `memq://`, `udpm://239.255.76.67:7667?ttl=0`, `file:///tmp/x.log?speed=0`.
    pub fn new(url: &str) -> Result<Self, LcmError> {
        let c_url = CString::new(url).map_err(|_| LcmError::Create {
            url: url.to_string(),
        })?;
        // SAFETY: `c_url` is a valid NUL-terminated string for the duration of the call.
        let raw = unsafe { ffi::lcm_create(c_url.as_ptr()) };
        let raw = NonNull::new(raw).ok_or_else(|| LcmError::Create {
            url: url.to_string(),
        })?;
        Ok(Self {
            raw,
            subs: Vec::new(),
            next_id: 0,
            is_file_reader: url.starts_with("file://") && !url.contains("mode=w"),
            dropped_panics: 0,
        })
    }

    /// Publishes raw bytes on `channel` (≤ 63 bytes, no NUL).
    pub fn publish(&self, channel: &str, data: &[u8]) -> Result<(), LcmError> {
        let c = check_channel(channel)?;
        let max = ffi::LCM_MAX_MESSAGE_SIZE as usize;
        if data.len() > max {
            return Err(LcmError::TooLarge {
                len: data.len(),
                max,
            });
        }
        // SAFETY: `raw` is a live instance; `c` and `data` are valid for the call, and liblcm
        // copies the data before returning.
        let rc = unsafe {
            ffi::lcm_publish(
                self.raw.as_ptr(),
                c.as_ptr(),
                data.as_ptr() as *const c_void,
                data.len() as u32,
            )
        };
        if rc < 0 {
            return Err(LcmError::Publish {
                channel: channel.to_string(),
            });
        }
        Ok(())
    }

    /// Encodes `msg` into `buf` (reused across calls) and publishes it on `channel`.
    pub fn publish_msg<T: agrinav_lcm_types::lcm::LcmType>(
        &self,
        channel: &str,
        msg: &T,
        buf: &mut Vec<u8>,
    ) -> Result<(), LcmError> {
        msg.encode_into(buf)?;
        self.publish(channel, buf)
    }

    /// Subscribes `callback` to channels matching `pattern` (a POSIX regex matched against the
    /// whole channel name, as liblcm does). The closure lives as long as the subscription.
    pub fn subscribe<F>(&mut self, pattern: &str, callback: F) -> Result<SubscriptionId, LcmError>
    where
        F: FnMut(&Received<'_>) + 'static,
    {
        let c = CString::new(pattern).map_err(|_| LcmError::Channel {
            channel: pattern.to_string(),
            reason: "contains NUL",
        })?;
        if pattern.is_empty() {
            return Err(LcmError::Channel {
                channel: String::new(),
                reason: "empty",
            });
        }
        let mut slot = Box::new(Slot {
            callback: Box::new(callback),
            panics: 0,
        });
        let user = &mut *slot as *mut Slot as *mut c_void;
        // SAFETY: `raw` is live; `c` is valid for the call (liblcm copies it); `user` points to
        // the boxed Slot that `self.subs` keeps alive until the subscription is removed.
        let raw =
            unsafe { ffi::lcm_subscribe(self.raw.as_ptr(), c.as_ptr(), Some(trampoline), user) };
        let raw = NonNull::new(raw).ok_or_else(|| LcmError::Subscribe {
            pattern: pattern.to_string(),
        })?;
        let id = self.next_id;
        self.next_id += 1;
        self.subs.push(Subscription { id, raw, slot });
        Ok(SubscriptionId(id))
    }

    /// Removes a subscription; its closure is dropped.
    pub fn unsubscribe(&mut self, id: SubscriptionId) -> Result<(), LcmError> {
        let idx = self
            .subs
            .iter()
            .position(|s| s.id == id.0)
            .ok_or(LcmError::UnknownSubscription)?;
        let sub = self.subs.remove(idx);
        // SAFETY: `sub.raw` was returned by lcm_subscribe on this instance and not yet removed.
        let rc = unsafe { ffi::lcm_unsubscribe(self.raw.as_ptr(), sub.raw.as_ptr()) };
        self.dropped_panics += sub.slot.panics;
        drop(sub);
        if rc < 0 {
            return Err(LcmError::UnknownSubscription);
        }
        Ok(())
    }

    /// Blocks until one message is dispatched (to every matching subscription).
    pub fn handle(&mut self) -> Result<(), LcmError> {
        // SAFETY: `raw` is live; callbacks run on this thread while `&mut self` is held.
        let rc = unsafe { ffi::lcm_handle(self.raw.as_ptr()) };
        if rc < 0 {
            Err(LcmError::Handle)
        } else {
            Ok(())
        }
    }

    /// Waits up to `timeout` for one message and dispatches it. On a `file://` reader the end of
    /// the log is [`Handled::EndOfLog`].
    pub fn handle_timeout(&mut self, timeout: Duration) -> Result<Handled, LcmError> {
        let ms = i32::try_from(timeout.as_millis()).unwrap_or(i32::MAX);
        // SAFETY: as in `handle`.
        let rc = unsafe { ffi::lcm_handle_timeout(self.raw.as_ptr(), ms) };
        match rc {
            r if r > 0 => Ok(Handled::Message),
            0 => Ok(Handled::Timeout),
            _ if self.is_file_reader => Ok(Handled::EndOfLog),
            _ => Err(LcmError::Handle),
        }
    }

    /// The file descriptor that becomes readable when a message is waiting (a notification
    /// pipe, level-triggered): poll it, then call [`Lcm::handle_timeout`] with a zero timeout.
    pub fn fileno(&self) -> RawFd {
        // SAFETY: `raw` is live.
        unsafe { ffi::lcm_get_fileno(self.raw.as_ptr()) }
    }

    /// Waits up to `timeout` for the instance's fd to become readable (a `poll(2)` loop step).
    /// Returns true when a message is waiting.
    pub fn wait_readable(&self, timeout: Duration) -> bool {
        let mut pfd = libc::pollfd {
            fd: self.fileno(),
            events: libc::POLLIN,
            revents: 0,
        };
        let ms = i32::try_from(timeout.as_millis()).unwrap_or(i32::MAX);
        // SAFETY: `pfd` is one valid pollfd for the duration of the call.
        let rc = unsafe { libc::poll(&mut pfd, 1, ms) };
        rc > 0 && (pfd.revents & libc::POLLIN) != 0
    }

    /// Panics caught in subscription callbacks so far (each one is swallowed, not propagated).
    pub fn callback_panics(&self) -> u64 {
        self.dropped_panics + self.subs.iter().map(|s| s.slot.panics).sum::<u64>()
    }
}

impl Drop for Lcm {
    fn drop(&mut self) {
        // SAFETY: `raw` is live and destroyed exactly once; liblcm frees its subscriptions and
        // makes no callbacks after this returns. The closures are dropped afterwards.
        unsafe { ffi::lcm_destroy(self.raw.as_ptr()) };
        self.subs.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;
    use std::rc::Rc;

    #[test]
    fn memq_publish_subscribe_unsubscribe() {
        let mut lcm = Lcm::new("memq://").unwrap();
        let got = Rc::new(RefCell::new(Vec::new()));
        let g = got.clone();
        let id = lcm
            .subscribe("A.*", move |m| {
                g.borrow_mut()
                    .push((m.channel.to_string(), m.data.to_vec()))
            })
            .unwrap();
        lcm.publish("ABC", &[1, 2, 3]).unwrap();
        lcm.publish("XYZ", &[9]).unwrap();
        lcm.publish("A", &[]).unwrap();
        assert!(lcm.wait_readable(Duration::from_millis(100)));
        assert_eq!(
            lcm.handle_timeout(Duration::from_millis(100)).unwrap(),
            Handled::Message
        );
        for _ in 0..10 {
            if lcm.handle_timeout(Duration::ZERO).unwrap() == Handled::Timeout {
                break;
            }
        }
        assert_eq!(
            *got.borrow(),
            vec![
                ("ABC".to_string(), vec![1, 2, 3]),
                ("A".to_string(), vec![])
            ]
        );
        lcm.unsubscribe(id).unwrap();
        assert!(matches!(
            lcm.unsubscribe(id),
            Err(LcmError::UnknownSubscription)
        ));
        lcm.publish("ABC", &[4]).unwrap();
        let _ = lcm.handle_timeout(Duration::from_millis(10)).unwrap();
        assert_eq!(got.borrow().len(), 2);
    }

    #[test]
    fn idle_handle_times_out_and_fd_is_not_readable() {
        let mut lcm = Lcm::new("memq://").unwrap();
        assert!(!lcm.wait_readable(Duration::ZERO));
        assert_eq!(
            lcm.handle_timeout(Duration::from_millis(5)).unwrap(),
            Handled::Timeout
        );
    }

    #[test]
    fn panicking_callback_is_caught_and_counted() {
        let mut lcm = Lcm::new("memq://").unwrap();
        let after = Rc::new(RefCell::new(0));
        lcm.subscribe("P", |_| panic!("boom in a callback"))
            .unwrap();
        let a = after.clone();
        lcm.subscribe("P", move |_| *a.borrow_mut() += 1).unwrap();
        lcm.publish("P", &[1]).unwrap();
        lcm.publish("P", &[2]).unwrap();
        lcm.handle().unwrap();
        lcm.handle().unwrap();
        assert_eq!(lcm.callback_panics(), 2);
        // The other subscriber still ran both times.
        assert_eq!(*after.borrow(), 2);
    }

    #[test]
    fn channel_names_are_checked() {
        let lcm = Lcm::new("memq://").unwrap();
        let long = "C".repeat(64);
        assert!(matches!(
            lcm.publish(&long, &[]),
            Err(LcmError::Channel { .. })
        ));
        assert!(lcm.publish(&"C".repeat(63), &[]).is_ok());
        assert!(matches!(
            lcm.publish("", &[]),
            Err(LcmError::Channel { .. })
        ));
        assert!(matches!(
            lcm.publish("A\0B", &[]),
            Err(LcmError::Channel { .. })
        ));
    }

    #[test]
    fn bad_url_is_an_error() {
        assert!(matches!(
            Lcm::new("nosuch://"),
            Err(LcmError::Create { .. })
        ));
        assert!(matches!(
            Lcm::new("file:///nonexistent/dir/x.log"),
            Err(LcmError::Create { .. })
        ));
    }

    #[test]
    fn typed_publish_round_trips() {
        use agrinav_lcm_types::lcm::{LcmType, agrinav::drive_command_t};
        let mut lcm = Lcm::new("memq://").unwrap();
        let got = Rc::new(RefCell::new(None));
        let g = got.clone();
        lcm.subscribe("CMD", move |m| {
            *g.borrow_mut() = Some(drive_command_t::decode(m.data))
        })
        .unwrap();
        let cmd = drive_command_t {
            utime: 5,
            v_mps: 0.3,
            mode: drive_command_t::MODE_TRACK,
            ..Default::default()
        };
        let mut buf = Vec::new();
        lcm.publish_msg("CMD", &cmd, &mut buf).unwrap();
        lcm.handle().unwrap();
        assert_eq!(got.borrow_mut().take().unwrap().unwrap(), cmd);
    }
}
