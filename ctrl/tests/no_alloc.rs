//! A control tick (model terms, tasks, condensed QP, eq. 9 torques, integrator) allocates
//! nothing once the controller is built (per-thread counting allocator).

mod common;

use common::{random_state, wbc, Rng};
use ctrl::ihwbc::QpForm;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;
thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn control_tick_does_not_allocate() {
    let mut w = wbc();
    w.form = QpForm::Condensed;
    let mut rng = Rng(3);
    let sets = [[true, true], [true, false], [false, true]];
    // warm-up: each contact set's solver is set up on first use
    let mut states = Vec::new();
    for s in 0..6 {
        let st = random_state(&mut w, &mut rng);
        w.in_contact = sets[s % 3];
        w.update(&st.0, &st.1).unwrap();
        states.push(st);
    }
    for (s, (q, v)) in states.iter().enumerate() {
        w.in_contact = sets[s % 3];
        let before = ALLOCS.with(|c| c.get());
        w.update(q, v).unwrap();
        let n = ALLOCS.with(|c| c.get()) - before;
        assert_eq!(
            n,
            0,
            "tick {s} (contacts {:?}) allocated {n} times",
            sets[s % 3]
        );
    }
}
