//! How frames reach the software SubDevices: in process, behind ethercrab's `PduTx`/`PduRx`
//! (no socket, no privilege), or as raw Ethernet frames (EtherType 0x88A4) on a network
//! interface, e.g. one end of a veth pair whose other end the master uses.

use crate::ring::{Ring, ETHERTYPE};
use ethercrab::{PduRx, PduTx};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Wake, Waker};
use std::thread::{self, JoinHandle, Thread};
use std::time::Duration;

/// The firmware of the software SubDevices: called inside each process-data frame, between
/// the outputs being taken and the inputs being sent (see [`Ring::process`]).
pub type Firmware = Box<dyn FnMut(&mut Ring) + Send>;

/// Shared ring of software SubDevices.
pub type SharedRing = Arc<Mutex<Ring>>;

struct Unpark(Thread);

impl Wake for Unpark {
    fn wake(self: Arc<Self>) {
        self.0.unpark();
    }
}

/// A thread serving frames until told to stop: `stop` is set and the thread joined on drop.
pub struct ServingThread {
    /// Set to stop the thread.
    pub stop: Arc<AtomicBool>,
    /// The thread (none for a thread that outlives its owner, such as ethercrab's tx/rx task).
    pub thread: Option<JoinHandle<()>>,
}

impl Drop for ServingThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Serves ethercrab's PDU loop from the ring in a thread, until `stop` is set or the master
/// releases the loop.
pub fn spawn_in_process(
    mut tx: PduTx<'static>,
    mut rx: PduRx<'static>,
    ring: SharedRing,
    mut firmware: Firmware,
    stop: Arc<AtomicBool>,
) -> JoinHandle<()> {
    thread::Builder::new()
        .name("ecat-inproc".into())
        .spawn(move || {
            let waker = Waker::from(Arc::new(Unpark(thread::current())));
            let mut buf = Vec::with_capacity(1536);
            while !stop.load(Ordering::Relaxed) && !tx.should_exit() {
                tx.replace_waker(&waker);
                while let Some(frame) = tx.next_sendable_frame() {
                    let sent = frame.send_blocking(|bytes| {
                        buf.clear();
                        buf.extend_from_slice(bytes);
                        Ok(bytes.len())
                    });
                    if sent.is_err() {
                        continue;
                    }
                    let ok = ring.lock().unwrap().process(&mut buf, &mut *firmware);
                    if ok {
                        let _ = rx.receive_frame(&buf);
                    }
                }
                thread::park_timeout(Duration::from_millis(1));
            }
        })
        .expect("spawn the in-process EtherCAT loop")
}

/// A raw AF_PACKET socket bound to one interface for EtherType 0x88A4 (needs CAP_NET_RAW).
pub struct RawSocket {
    fd: i32,
    ifindex: i32,
}

impl RawSocket {
    /// Opens and binds the socket on `iface`.
    pub fn open(iface: &str) -> std::io::Result<Self> {
        let proto = (ETHERTYPE).to_be() as i32;
        // SAFETY: plain socket(2)/bind(2) calls on a zeroed sockaddr_ll.
        unsafe {
            let fd = libc::socket(libc::AF_PACKET, libc::SOCK_RAW, proto);
            if fd < 0 {
                return Err(std::io::Error::last_os_error());
            }
            let name = std::ffi::CString::new(iface)
                .map_err(|_| std::io::Error::other("interface name"))?;
            let ifindex = libc::if_nametoindex(name.as_ptr()) as i32;
            if ifindex == 0 {
                libc::close(fd);
                return Err(std::io::Error::other(format!("no interface {iface}")));
            }
            let mut sa: libc::sockaddr_ll = std::mem::zeroed();
            sa.sll_family = libc::AF_PACKET as u16;
            sa.sll_protocol = proto as u16;
            sa.sll_ifindex = ifindex;
            let r = libc::bind(
                fd,
                &sa as *const _ as *const libc::sockaddr,
                std::mem::size_of::<libc::sockaddr_ll>() as u32,
            );
            if r < 0 {
                let e = std::io::Error::last_os_error();
                libc::close(fd);
                return Err(e);
            }
            let sock = RawSocket { fd, ifindex };
            sock.set_timeout(Duration::from_millis(100))?;
            Ok(sock)
        }
    }

    /// Sets how long [`RawSocket::recv`] waits.
    pub fn set_timeout(&self, d: Duration) -> std::io::Result<()> {
        let tv = libc::timeval {
            tv_sec: d.as_secs() as libc::time_t,
            tv_usec: d.subsec_micros() as libc::suseconds_t,
        };
        // SAFETY: setsockopt(2) with a timeval of the right size.
        let r = unsafe {
            libc::setsockopt(
                self.fd,
                libc::SOL_SOCKET,
                libc::SO_RCVTIMEO,
                &tv as *const _ as *const libc::c_void,
                std::mem::size_of::<libc::timeval>() as u32,
            )
        };
        if r == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }

    /// Receives one incoming frame (outgoing copies are skipped); None on timeout.
    pub fn recv(&self, buf: &mut [u8]) -> std::io::Result<Option<usize>> {
        // SAFETY: recvfrom(2) into `buf` with a properly sized sockaddr_ll.
        unsafe {
            let mut sa: libc::sockaddr_ll = std::mem::zeroed();
            let mut sl = std::mem::size_of::<libc::sockaddr_ll>() as u32;
            let n = libc::recvfrom(
                self.fd,
                buf.as_mut_ptr() as *mut libc::c_void,
                buf.len(),
                0,
                &mut sa as *mut _ as *mut libc::sockaddr,
                &mut sl,
            );
            if n < 0 {
                let e = std::io::Error::last_os_error();
                return match e.kind() {
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::Interrupted => Ok(None),
                    _ => Err(e),
                };
            }
            if sa.sll_pkttype == libc::PACKET_OUTGOING {
                return Ok(None);
            }
            Ok(Some(n as usize))
        }
    }

    /// Sends one frame.
    pub fn send(&self, frame: &[u8]) -> std::io::Result<()> {
        // SAFETY: sendto(2) of `frame` to this socket's interface.
        unsafe {
            let mut sa: libc::sockaddr_ll = std::mem::zeroed();
            sa.sll_family = libc::AF_PACKET as u16;
            sa.sll_ifindex = self.ifindex;
            sa.sll_halen = 6;
            sa.sll_addr[..6].copy_from_slice(&frame[..6]);
            let n = libc::sendto(
                self.fd,
                frame.as_ptr() as *const libc::c_void,
                frame.len(),
                0,
                &sa as *const _ as *const libc::sockaddr,
                std::mem::size_of::<libc::sockaddr_ll>() as u32,
            );
            if n < 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
        Ok(())
    }
}

impl Drop for RawSocket {
    fn drop(&mut self) {
        // SAFETY: closing the descriptor this value owns.
        unsafe {
            libc::close(self.fd);
        }
    }
}

/// Length of an Ethernet header (destination, source, EtherType).
const ETHERNET_HEADER: usize = 14;

/// Whether `frame` is one for the SubDevices to answer: a whole Ethernet header, sent by the
/// MainDevice. A SubDevice that passes a frame on sets the locally administered bit (0x02) of
/// the first source-address byte, as a real ESC does and as `ring.rs` does on every reply, so
/// a frame the ring has already answered, echoed back on the link, is not one.
pub fn is_main_device_frame(frame: &[u8]) -> bool {
    frame.len() >= ETHERNET_HEADER && frame[6] & 0x02 == 0
}

/// Answers EtherCAT frames arriving on `iface` from the ring, in a thread, until `stop`.
/// Frames the ring has already answered (locally administered source MAC) are ignored.
pub fn spawn_on_interface(
    iface: &str,
    ring: SharedRing,
    mut firmware: Firmware,
    stop: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<()>> {
    let sock = RawSocket::open(iface)?;
    Ok(thread::Builder::new()
        .name("ecat-subdevices".into())
        .spawn(move || {
            let mut buf = vec![0u8; 2048];
            while !stop.load(Ordering::Relaxed) {
                let n = match sock.recv(&mut buf) {
                    Ok(Some(n)) => n,
                    Ok(None) => continue,
                    Err(_) => break,
                };
                let f = &mut buf[..n];
                if !is_main_device_frame(f) {
                    continue;
                }
                if ring.lock().unwrap().process(f, &mut *firmware) {
                    let _ = sock.send(f);
                }
            }
        })
        .expect("spawn the SubDevice responder"))
}

/// Creates the veth pair `a` ⇄ `b` (unless `a` exists) and brings both ends up (needs
/// CAP_NET_ADMIN; use it inside `unshare -n`).
pub fn create_veth(a: &str, b: &str) -> std::io::Result<()> {
    let run = |args: &[&str]| -> std::io::Result<()> {
        let st = std::process::Command::new("ip").args(args).status()?;
        if st.success() {
            Ok(())
        } else {
            Err(std::io::Error::other(format!(
                "ip {} failed",
                args.join(" ")
            )))
        }
    };
    // (sysfs shows the namespace it was mounted in, so ask ip)
    let exists = std::process::Command::new("ip")
        .args(["link", "show", a])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()?
        .success();
    if !exists {
        run(&["link", "add", a, "type", "veth", "peer", "name", b])?;
    }
    run(&["link", "set", a, "up"])?;
    run(&["link", "set", b, "up"])
}

#[cfg(test)]
mod tests {
    use super::is_main_device_frame;

    #[test]
    fn only_whole_frames_from_the_main_device_are_answered() {
        let mut f = [0u8; 60];
        f[6] = 0x10; // ethercrab's source address starts 10:10:...
        assert!(is_main_device_frame(&f));
        f[6] |= 0x02; // passed on by a SubDevice
        assert!(!is_main_device_frame(&f));
        assert!(!is_main_device_frame(&[0u8; 13]), "a runt frame");
    }
}
