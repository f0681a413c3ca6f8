//! Encoding a fixed-size message into a reused buffer, and decoding one, allocate nothing
//! (counting global allocator).

use lcmtypes::codec::{Introspect, SampleRng};
use lcmtypes::draco::{command_t, sensors_t, sim_truth_t, state_t};
use lcmtypes::Message;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

fn round_trips_without_allocating<T: Message + Introspect + PartialEq + std::fmt::Debug>() {
    assert!(
        T::FIXED_BODY_SIZE.is_some(),
        "{} should be fixed-size",
        T::TYPE_NAME
    );
    let mut rng = SampleRng::new(11);
    let msgs: Vec<T> = (0..16).map(|_| T::sample(&mut rng)).collect();
    let mut buf = vec![0u8; 8 + T::FIXED_BODY_SIZE.unwrap()];
    let mut decoded = Vec::with_capacity(msgs.len());
    let before = ALLOCS.load(Ordering::SeqCst);
    for m in &msgs {
        let n = m.encode_into(&mut buf).unwrap();
        assert_eq!(n, buf.len());
        decoded.push(T::decode(&buf).unwrap());
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert_eq!(after - before, 0, "{} allocated", T::TYPE_NAME);
    assert_eq!(decoded, msgs);
}

#[test]
fn fixed_size_messages_allocate_nothing() {
    let before = ALLOCS.load(Ordering::SeqCst);
    drop(std::hint::black_box(vec![1u8; 3]));
    assert!(
        ALLOCS.load(Ordering::SeqCst) > before,
        "the counting allocator counts"
    );
    round_trips_without_allocating::<sensors_t>();
    round_trips_without_allocating::<command_t>();
    round_trips_without_allocating::<state_t>();
    round_trips_without_allocating::<sim_truth_t>();
}
