//! The safe API on `memq://` (in-process, deterministic): typed publish/subscribe, decode
//! failures counted and dropped, queue capacity, unsubscribe, and log files.

use lcm::log::{LogReader, LogWriter};
use lcm::{Lcm, Message};
use lcmtypes::codec::{Introspect, SampleRng};
use lcmtypes::draco::{command_t, sensors_t, wbc_t};
use std::cell::RefCell;
use std::rc::Rc;

#[test]
fn typed_round_trip_and_decode_failures_are_counted() {
    let mut lcm = Lcm::new(Some("memq://")).unwrap();
    let got: Rc<RefCell<Vec<sensors_t>>> = Rc::default();
    let g = got.clone();
    let id = lcm
        .subscribe::<sensors_t, _>("DRACO_SENSORS", 100, move |info, m| {
            assert_eq!(info.channel, "DRACO_SENSORS");
            g.borrow_mut().push(m)
        })
        .unwrap();
    let mut rng = SampleRng::new(7);
    let sent: Vec<sensors_t> = (0..5).map(|_| sensors_t::sample(&mut rng)).collect();
    lcm.publish("DRACO_SENSORS", &sent[0]).unwrap();
    lcm.publish("DRACO_SENSORS", &sent[1]).unwrap();
    // A message of another type, a truncated one and garbage on the same channel.
    lcm.publish("DRACO_SENSORS", &command_t::default()).unwrap();
    let b = sent[2].encode().unwrap();
    lcm.publish_raw("DRACO_SENSORS", &b[..b.len() - 1]).unwrap();
    lcm.publish_raw("DRACO_SENSORS", b"\xff\x00garbage")
        .unwrap();
    for m in &sent[3..] {
        lcm.publish("DRACO_SENSORS", m).unwrap();
    }
    assert_eq!(lcm.handle_pending().unwrap(), 7);
    let got = got.borrow();
    assert_eq!(got.len(), 4);
    assert_eq!(got[0], sent[0]);
    assert_eq!(got[1], sent[1]);
    assert_eq!(got[2..], sent[3..]);
    assert_eq!(lcm.decode_failures(), 3);
    assert_eq!(lcm.subscription_stats(id), Some((7, 3)));
}

#[test]
fn regex_subscription_and_unsubscribe() {
    let mut lcm = Lcm::new(Some("memq://")).unwrap();
    let n = Rc::new(RefCell::new(Vec::<String>::new()));
    let n2 = n.clone();
    let id = lcm
        .subscribe::<wbc_t, _>("DRACO_.*", 0, move |info, _| {
            n2.borrow_mut().push(info.channel.to_string())
        })
        .unwrap();
    lcm.publish("DRACO_WBC", &wbc_t::default()).unwrap();
    lcm.publish("DRACO_WBC2", &wbc_t::default()).unwrap();
    lcm.publish("OTHER", &wbc_t::default()).unwrap();
    lcm.handle_pending().unwrap();
    assert_eq!(*n.borrow(), vec!["DRACO_WBC", "DRACO_WBC2"]);
    lcm.unsubscribe(id);
    lcm.publish("DRACO_WBC", &wbc_t::default()).unwrap();
    lcm.handle_pending().unwrap();
    assert_eq!(n.borrow().len(), 2);
}

#[test]
fn bad_channel_and_url_are_errors() {
    assert!(Lcm::new(Some("nosuch://x")).is_err());
    let mut lcm = Lcm::new(Some("memq://")).unwrap();
    assert!(lcm.publish_raw("A\0B", b"x").is_err());
    assert!(lcm.publish_raw(&"C".repeat(64), b"x").is_err());
}

#[test]
fn log_writer_and_reader_round_trip() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("roundtrip.lcmlog");
    let mut rng = SampleRng::new(3);
    let msgs: Vec<(i64, String, Vec<u8>)> = (0..1000)
        .map(|i| {
            let m = wbc_t::sample(&mut rng);
            (
                1_700_000_000_000_000 + i * 1000,
                format!("CH{}", i % 7),
                m.encode().unwrap(),
            )
        })
        .collect();
    {
        let mut w = LogWriter::create(&path).unwrap();
        for (t, c, d) in &msgs {
            w.write(*t, c, d).unwrap();
        }
    }
    let back: Vec<_> = LogReader::open(&path).unwrap().collect();
    assert_eq!(back.len(), msgs.len());
    for (i, (e, (t, c, d))) in back.iter().zip(&msgs).enumerate() {
        assert_eq!(e.event_number, i as i64);
        assert_eq!((e.timestamp, &e.channel, &e.data), (*t, c, d));
    }
    // The header layout of the reference: sync, event number, timestamp, lengths.
    let raw = std::fs::read(&path).unwrap();
    assert_eq!(&raw[..4], &[0xed, 0xa1, 0xda, 0x01]);
    assert_eq!(&raw[12..20], &msgs[0].0.to_be_bytes());
    assert_eq!(&raw[20..24], &3u32.to_be_bytes());
    assert_eq!(&raw[28..31], b"CH0");
}
