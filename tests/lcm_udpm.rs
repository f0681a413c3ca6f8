//! Multi-process LCM over UDP multicast, inside a private network namespace: our publisher
//! and our subscriber (separate processes) exchange 10,000 messages of every project type with
//! none lost or altered; Debian's real `lcm-logger` records the bus and our reader reads the
//! log back identically; a Python subscriber (PyPI `lcm` 1.5.3 + `lcm-gen -p` classes)
//! decodes the messages live.

mod common;
use common::*;
use lcm::log::LogReader;
use lcmtypes::ALL_TYPES;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

const URL: &str = "udpm://239.255.76.67:7667?ttl=0";
const COUNT: u64 = 10_000;
/// What a recording or checking subscriber asks for: the same bus with a 4 MiB socket buffer
/// (SO_RCVBUF, capped by net.core.rmem_max). With the kernel's default (about 200 kB, some
/// hundred small datagrams) a subscriber descheduled for a few tens of milliseconds on a
/// loaded 2-core machine overflows it; LCM's multicast setup notes advise the larger buffer.
const SUB_URL: &str = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";

fn wait_ready(child: &mut Child) -> BufReader<std::process::ChildStdout> {
    let mut r = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        assert!(
            r.read_line(&mut line).unwrap() > 0,
            "subscriber exited before READY"
        );
        if line.trim() == "READY" {
            return r;
        }
    }
}

/// Publish `count` samples of every type at 5,000 messages/s with our publisher process.
fn publish(count: u64) {
    let out = draco()
        .args([
            "selftest",
            "bus-pub",
            "--count",
            &count.to_string(),
            "--rate",
            "5000",
            "--lcm-url",
            URL,
        ])
        .output()
        .unwrap();
    assert_success(&out);
}

/// Read the rest of a child's output, wait for it and assert it succeeded.
fn finish(mut child: Child, out: BufReader<std::process::ChildStdout>, what: &str) -> String {
    let text: String = out.lines().map(|l| l.unwrap() + "\n").collect();
    let ok = child.wait().unwrap().success();
    println!("{text}");
    assert!(ok, "{what}");
    text
}

#[test]
fn udpm_between_processes_logger_and_python() {
    if in_private_netns("udpm_between_processes_logger_and_python") {
        return;
    }
    let dir = scratch("udpm");
    let gen = dir.join("py");
    std::fs::create_dir_all(&gen).unwrap();
    let lcm_files: Vec<_> = std::fs::read_dir(root().join("lcmtypes/lcm/draco"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(Command::new("lcm-gen")
        .arg("-p")
        .arg("--ppath")
        .arg(&gen)
        .args(&lcm_files)
        .status()
        .unwrap()
        .success());

    // The logger's file on tmpfs where there is one: on disk, dirty-page throttling pauses
    // lcm-logger's writes for ~100 ms at a time on this machine (three gaps of 100-102 ms in
    // one 26 s run), and it loses what arrives meanwhile; that is the disk, not the bus.
    let shm = std::path::Path::new("/dev/shm");
    let log = if shm.is_dir() {
        shm.join(format!("draco-udpm-{}.lcmlog", std::process::id()))
    } else {
        dir.join("bus.lcmlog")
    };
    // The recorder and our subscriber ask for a larger socket buffer; same group, port and
    // ttl=0 as everyone. Both run at SCHED_FIFO, as a lab runs its recorder on a busy machine:
    // at normal priority one CI run's lcm-logger lost 479 of 10,000 messages per channel (a
    // 2-core machine, the publisher and our subscriber busy beside it); beside two busy loops
    // it lost 55-66 per channel at normal priority and none at SCHED_FIFO.
    let mut logger = Command::new("chrt")
        .args(["-f", "20", "lcm-logger"])
        .args([
            &format!("--lcm-url={SUB_URL}"),
            "--channel=TEST_.*",
            "-f",
            "-q",
        ])
        .arg(&log)
        .spawn()
        .expect("lcm-logger (liblcm-bin)");
    let mut sub = draco_fifo(20)
        .args([
            "selftest",
            "bus-sub",
            "--count",
            &COUNT.to_string(),
            "--lcm-url",
            SUB_URL,
        ])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let sub_out = wait_ready(&mut sub);
    std::thread::sleep(std::time::Duration::from_millis(500)); // lcm-logger's subscription

    publish(COUNT);

    finish(sub, sub_out, "our subscriber saw loss or alteration");

    let draco_types = ALL_TYPES
        .iter()
        .filter(|t| t.name.starts_with("draco."))
        .count();

    std::thread::sleep(std::time::Duration::from_millis(300)); // logger flush interval
                                                               // SAFETY: plain kill(2) of our own child.
    unsafe { libc_kill(logger.id() as i32, 2) };
    logger.wait().unwrap();

    // Our reader reads the real logger's file back: each event byte-exact one of our messages,
    // in publish order, with the logger's own event numbers. lcm-logger 1.3.1 may drop a
    // message when starved of CPU (its liblcm queue overflows; our subscriber above is the
    // zero-loss check), so a drop is counted and bounded, never silently matched.
    let mut next = std::collections::HashMap::<String, (u64, u64)>::new();
    for (total, ev) in LogReader::open(&log).unwrap().enumerate() {
        let t = ALL_TYPES
            .iter()
            .find(|t| {
                format!(
                    "TEST_{}",
                    t.name.trim_start_matches("draco.").to_uppercase()
                ) == ev.channel
            })
            .unwrap_or_else(|| panic!("unexpected channel {}", ev.channel));
        let (k, dropped) = next.entry(ev.channel.clone()).or_default();
        let found = (*k..COUNT)
            .find(|&j| (t.sample_bytes)(j) == ev.data)
            .unwrap_or_else(|| {
                panic!(
                    "{}: log event {total} is none of our messages from {k}",
                    ev.channel
                )
            });
        *dropped += found - *k;
        *k = found + 1;
        assert_eq!(ev.event_number, total as i64);
    }
    if log.starts_with("/dev/shm") {
        let _ = std::fs::remove_file(&log);
    }
    println!("logger: {next:?}");
    assert_eq!(next.len(), draco_types);
    for (ch, (k, dropped)) in &next {
        assert!(
            *k == COUNT || COUNT - *k <= 10,
            "{ch}: logger stopped at {k}"
        );
        assert!(
            *dropped + (COUNT - *k) <= COUNT / 100,
            "{ch}: logger lost {dropped}"
        );
    }

    // Phase 2, on its own so the interpreter does not starve the others of CPU: a Python
    // subscriber decodes our messages live, each re-encoding to the bytes we sent.
    let mut py = Command::new(python())
        .arg(root().join("tests/python/lcm_live_sub.py"))
        .args([gen.to_str().unwrap(), URL, "2"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let py_out = wait_ready(&mut py);
    publish(1000);
    let py_text = finish(py, py_out, "python subscriber failed");
    let summary: serde_json::Value = serde_json::from_str(py_text.trim()).unwrap();
    let counts = summary["counts"].as_object().unwrap();
    assert_eq!(counts.len(), draco_types, "python saw every type");
    let received: u64 = counts.values().map(|v| v.as_u64().unwrap()).sum();
    assert!(
        received >= 1000 * draco_types as u64 * 9 / 10,
        "python received only {received}"
    );
}

unsafe extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}

/// Datagrams the kernel dropped on the sockets bound to `port` (`/proc/net/udp`'s `drops`
/// column, proc(5)); in a private network namespace only this test's sockets are there.
fn udp_drops(port: u16) -> u64 {
    let table = std::fs::read_to_string("/proc/net/udp").unwrap();
    let local = format!(":{port:04X}");
    table
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.get(1)?.ends_with(&local)).then(|| f.last()?.parse::<u64>().ok())?
        })
        .sum()
}

/// A subscription to `channel` that counts what it receives.
fn counted(lcm: &mut lcm::Lcm, channel: &str) -> std::rc::Rc<std::cell::Cell<u32>> {
    let n = std::rc::Rc::new(std::cell::Cell::new(0));
    let seen = n.clone();
    lcm.subscribe_raw(channel, 1000, move |_, _| {
        seen.set(seen.get() + 1);
        true
    })
    .unwrap();
    n
}

/// Handles messages until `count` reaches `n` or 3 s have passed.
fn handle_until(lcm: &mut lcm::Lcm, count: &std::cell::Cell<u32>, n: u32) {
    let t0 = std::time::Instant::now();
    while count.get() < n && t0.elapsed() < std::time::Duration::from_secs(3) {
        lcm.handle_timeout(50).unwrap();
    }
}

/// The receive socket's kernel filter (lcm/src/filter.rs) keeps only the channels subscribed
/// to: the kernel itself counts every other channel's datagram as dropped by the socket
/// (`/proc/net/udp`), names that share a prefix with the subscribed one included, while every
/// message on the subscribed channel arrives; a regular-expression subscription lifts it.
#[test]
fn the_kernel_drops_the_channels_nobody_subscribed_to() {
    if in_private_netns("the_kernel_drops_the_channels_nobody_subscribed_to") {
        return;
    }
    let mut sub = lcm::Lcm::new(Some(SUB_URL)).unwrap();
    let kept = counted(&mut sub, "KEEP_ME");
    assert_eq!(sub.filtered_channels(), Some(1));
    let before = udp_drops(7667);
    let mut publisher = lcm::Lcm::new(Some(URL)).unwrap();
    for i in 0..100u32 {
        for channel in ["DROP_ME", "KEEP_ME", "KEEP_ME_NOT", "KEEP_M", "KEEP_MF"] {
            publisher.publish_raw(channel, &i.to_le_bytes()).unwrap();
        }
    }
    handle_until(&mut sub, &kept, 100);
    assert_eq!(kept.get(), 100, "every KEEP_ME message arrives");
    assert_eq!(
        udp_drops(7667) - before,
        400,
        "the four other channels, in the kernel"
    );

    // a regular expression: everything reaches the socket again
    let all = counted(&mut sub, "DROP_.*");
    assert_eq!(sub.filtered_channels(), None);
    let before = udp_drops(7667);
    for i in 0..50u32 {
        publisher.publish_raw("DROP_ME", &i.to_le_bytes()).unwrap();
    }
    handle_until(&mut sub, &all, 50);
    assert_eq!(all.get(), 50);
    assert_eq!(udp_drops(7667), before);
}
