//! A kernel-side channel filter for the udpm receive socket (docs/architecture.md, "Channel
//! filters"): every process on a udpm group receives every datagram of the group, and liblcm's
//! receive thread reads each one before it looks at the channel. A classic BPF program
//! attached to the socket (`SO_ATTACH_FILTER`, socket(7); the kernel's
//! Documentation/networking/filter.rst) drops the datagrams of channels nobody in this
//! instance subscribed to before they are queued, so they cost no wake-up and no copy.
//!
//! The program reads the LCM datagram (LCM UDP multicast protocol): after the 8-byte UDP
//! header, a 4-byte magic, a 4-byte sequence number, then for a short message (`LC02`) the
//! NUL-terminated channel name. Fragments of long messages (`LC03`) and anything else pass
//! untouched: liblcm decides on them as before. A subscription that is a regular expression
//! rather than a plain channel name turns the filter off (everything passes).

use std::sync::Mutex;

/// Magic of a short (unfragmented) LCM datagram, "LC02".
const MAGIC_SHORT: u32 = 0x4c43_3032;
/// Where the LCM payload starts in what a UDP socket filter sees: after the UDP header.
const UDP_HEADER: u32 = 8;
/// Offset of the magic, and of a short message's channel name.
const MAGIC_AT: u32 = UDP_HEADER;
const CHANNEL_AT: u32 = UDP_HEADER + 8;
/// A classic BPF return keeping the whole datagram, and one dropping it.
const KEEP: u32 = u32::MAX;
const DROP: u32 = 0;

// classic BPF opcodes (linux/filter.h, linux/bpf_common.h)
const LD_W_ABS: u16 = 0x20;
const LD_H_ABS: u16 = 0x28;
const LD_B_ABS: u16 = 0x30;
const JEQ_K: u16 = 0x15;
const RET_K: u16 = 0x06;

/// The channel liblcm's own route check publishes on; always kept.
const SELF_TEST: &str = "LCM_SELF_TEST";

/// The environment variable that turns the filter off (for comparisons).
const NO_FILTER: &str = "DRACO_LCM_NO_FILTER";

/// Receive sockets already filtered by an instance of this process, so that two instances on
/// the same port never take each other's.
static CLAIMED: Mutex<Vec<i32>> = Mutex::new(Vec::new());

fn insn(code: u16, jt: u8, jf: u8, k: u32) -> libc::sock_filter {
    libc::sock_filter { code, jt, jf, k }
}

/// Whether `s` is a plain channel name (LCM anchors subscriptions as regular expressions: a
/// name of letters, digits, `_`, `-` and `/` matches only itself).
pub(crate) fn is_plain_name(s: &str) -> bool {
    !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-' || b == b'/')
}

/// The program keeping the short messages on `channels` (plain names) and every datagram that
/// is not a short message; `None` when it would not fit a classic BPF jump.
pub(crate) fn program<'a>(
    channels: impl IntoIterator<Item = &'a str>,
) -> Option<Vec<libc::sock_filter>> {
    let mut p = vec![
        insn(LD_W_ABS, 0, 0, MAGIC_AT),
        // a short message: on to the names; anything else is kept
        insn(JEQ_K, 1, 0, MAGIC_SHORT),
        insn(RET_K, 0, 0, KEEP),
    ];
    for name in channels.into_iter().chain([SELF_TEST]) {
        p.extend(name_block(name)?);
    }
    p.push(insn(RET_K, 0, 0, DROP));
    Some(p)
}

/// Compares the name and its NUL, word by word, then a half-word and a byte as needed; keeps
/// the datagram when all match, and on the first mismatch jumps past the block.
fn name_block(name: &str) -> Option<Vec<libc::sock_filter>> {
    let mut bytes = name.as_bytes().to_vec();
    bytes.push(0);
    let mut chunks = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let (code, width) = match bytes.len() - at {
            n if n >= 4 => (LD_W_ABS, 4),
            n if n >= 2 => (LD_H_ABS, 2),
            _ => (LD_B_ABS, 1),
        };
        let value = bytes[at..at + width]
            .iter()
            .fold(0u32, |v, b| (v << 8) | u32::from(*b));
        chunks.push((code, CHANNEL_AT + at as u32, value));
        at += width;
    }
    let m = chunks.len();
    let mut block = Vec::with_capacity(2 * m + 1);
    for (i, (code, offset, value)) in chunks.into_iter().enumerate() {
        // on a mismatch skip the rest of this block: the later chunks' pairs and the keep
        let skip = u8::try_from(2 * (m - 1 - i) + 1).ok()?;
        block.push(insn(code, 0, 0, offset));
        block.push(insn(JEQ_K, 0, skip, value));
    }
    block.push(insn(RET_K, 0, 0, KEEP));
    Some(block)
}

/// The UDP sockets of this process bound to `port` and not claimed by another instance.
fn unclaimed_sockets(port: u16, claimed: &[i32]) -> Vec<i32> {
    let Ok(dir) = std::fs::read_dir("/proc/self/fd") else {
        return Vec::new();
    };
    dir.filter_map(|e| e.ok()?.file_name().to_str()?.parse::<i32>().ok())
        .filter(|fd| !claimed.contains(fd) && udp_port(*fd) == Some(port))
        .collect()
}

/// The local port of `fd` when it is an IPv4 datagram socket.
fn udp_port(fd: i32) -> Option<u16> {
    let mut kind: libc::c_int = 0;
    let mut len = std::mem::size_of::<libc::c_int>() as libc::socklen_t;
    // SAFETY: getsockopt(2) into a c_int of the given length; a non-socket fd fails (ENOTSOCK).
    let r = unsafe {
        libc::getsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_TYPE,
            &mut kind as *mut libc::c_int as *mut libc::c_void,
            &mut len,
        )
    };
    if r != 0 || kind != libc::SOCK_DGRAM {
        return None;
    }
    // SAFETY: a zeroed sockaddr_in is a valid value to be overwritten by getsockname(2).
    let mut addr: libc::sockaddr_in = unsafe { std::mem::zeroed() };
    let mut len = std::mem::size_of::<libc::sockaddr_in>() as libc::socklen_t;
    // SAFETY: getsockname(2) into a sockaddr_in of the given length.
    let r = unsafe {
        libc::getsockname(
            fd,
            &mut addr as *mut libc::sockaddr_in as *mut libc::sockaddr,
            &mut len,
        )
    };
    (r == 0 && addr.sin_family == libc::AF_INET as libc::sa_family_t)
        .then(|| u16::from_be(addr.sin_port))
}

/// The port of a `udpm://GROUP:PORT?…` URL.
pub(crate) fn udpm_port(url: &str) -> Option<u16> {
    let rest = url.strip_prefix("udpm://")?;
    let hostport = rest.split('?').next()?;
    hostport.rsplit_once(':')?.1.parse().ok()
}

/// The filter of one instance's receive socket.
#[derive(Debug)]
pub(crate) struct ChannelFilter {
    port: u16,
    /// The sockets on the port before the instance made its own (a parent's, inherited
    /// across exec: liblcm does not mark its sockets close-on-exec).
    before: Vec<i32>,
    /// The receive socket, once liblcm has made it (at the first subscription).
    fd: Option<i32>,
    /// The channels the attached program keeps (`None`: no program attached).
    kept: Option<usize>,
}

impl ChannelFilter {
    /// A filter for the instance on `url`, when it is udpm; made before the instance's first
    /// subscription (liblcm opens the receive socket then).
    /// `DRACO_LCM_NO_FILTER` set (to anything) leaves every socket unfiltered, to compare.
    pub(crate) fn for_url(url: &str) -> Option<Self> {
        if std::env::var_os(NO_FILTER).is_some() {
            return None;
        }
        let port = udpm_port(url)?;
        Some(ChannelFilter {
            port,
            before: unclaimed_sockets(port, &[]),
            fd: None,
            kept: None,
        })
    }

    /// How many channels the attached program keeps (`None`: every datagram passes).
    pub(crate) fn kept(&self) -> Option<usize> {
        self.kept
    }

    /// Attaches the program for `subscriptions` (or detaches it when one is not a plain name).
    /// The receive socket is found the first time: the one UDP socket of this process on the
    /// instance's port that was not there when the instance was made and that no other
    /// instance claimed; with none or several, nothing is filtered.
    pub(crate) fn update(&mut self, subscriptions: &[&str]) {
        if self.fd.is_none() {
            let mut claimed = CLAIMED.lock().unwrap_or_else(|e| e.into_inner());
            let new: Vec<i32> = unclaimed_sockets(self.port, &claimed)
                .into_iter()
                .filter(|fd| !self.before.contains(fd))
                .collect();
            if let [fd] = new[..] {
                claimed.push(fd);
                self.fd = Some(fd);
            }
        }
        let Some(fd) = self.fd else {
            return;
        };
        let program = subscriptions
            .iter()
            .all(|s| is_plain_name(s))
            .then(|| program(subscriptions.iter().copied()))
            .flatten();
        self.kept = match program {
            Some(p) if attach(fd, &p) => Some(subscriptions.len()),
            _ => {
                detach(fd);
                None
            }
        };
    }
}

impl Drop for ChannelFilter {
    fn drop(&mut self) {
        if let Some(fd) = self.fd {
            CLAIMED
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .retain(|c| *c != fd);
        }
    }
}

/// `SO_ATTACH_FILTER` (replacing any program attached before); whether the kernel took it.
fn attach(fd: i32, program: &[libc::sock_filter]) -> bool {
    let Ok(len) = u16::try_from(program.len()) else {
        return false;
    };
    let prog = libc::sock_fprog {
        len,
        filter: program.as_ptr() as *mut libc::sock_filter,
    };
    // `prog` points into `program`, which outlives the call (the kernel copies it)
    set_socket_option(fd, libc::SO_ATTACH_FILTER, &prog)
}

/// `SO_DETACH_FILTER`; no program attached is fine (the call fails harmlessly, ENOENT).
fn detach(fd: i32) {
    // the kernel ignores the value but refuses an option shorter than an int
    set_socket_option(fd, libc::SO_DETACH_FILTER, &0 as &libc::c_int);
}

/// setsockopt(2) at `SOL_SOCKET` with `value`; whether it succeeded.
fn set_socket_option<T>(fd: i32, option: libc::c_int, value: &T) -> bool {
    // SAFETY: `value` is a valid `T` of the length passed, alive for the call.
    unsafe {
        libc::setsockopt(
            fd,
            libc::SOL_SOCKET,
            option,
            value as *const T as *const libc::c_void,
            std::mem::size_of::<T>() as libc::socklen_t,
        ) == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_names_and_regular_expressions_are_told_apart() {
        assert!(is_plain_name("DRACO_STATE"));
        assert!(is_plain_name("robot-1/STATE"));
        assert!(!is_plain_name(".*"));
        assert!(!is_plain_name("DRACO_.*"));
        assert!(!is_plain_name("A|B"));
        assert!(!is_plain_name(""));
    }

    #[test]
    fn the_port_comes_from_a_udpm_url() {
        assert_eq!(udpm_port("udpm://239.255.76.67:7667?ttl=0"), Some(7667));
        assert_eq!(udpm_port("udpm://239.255.76.67:7700"), Some(7700));
        assert_eq!(udpm_port("memq://"), None);
    }

    #[test]
    fn a_name_block_compares_the_name_and_its_nul_in_network_order() {
        // "ABCDEF" + NUL = 7 bytes: a word, a half-word, a byte
        let b = name_block("ABCDEF").unwrap();
        assert_eq!(b.len(), 7);
        assert_eq!((b[0].code, b[0].k), (LD_W_ABS, CHANNEL_AT));
        assert_eq!((b[1].k, b[1].jf), (u32::from_be_bytes(*b"ABCD"), 5));
        assert_eq!((b[2].code, b[2].k), (LD_H_ABS, CHANNEL_AT + 4));
        assert_eq!(
            (b[3].k, b[3].jf),
            (u32::from(u16::from_be_bytes(*b"EF")), 3)
        );
        assert_eq!((b[4].code, b[4].k), (LD_B_ABS, CHANNEL_AT + 6));
        assert_eq!((b[5].k, b[5].jf), (0, 1));
        assert_eq!((b[6].code, b[6].k), (RET_K, KEEP));
    }
}
