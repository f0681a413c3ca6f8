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

#[test]
fn controller_tick_does_not_allocate() {
    use ctrl::controller::{Controller, Request};
    let m = model::draco3(model::BaseKind::Floating).unwrap();
    let cfg = ctrl::config::WbcConfig::draco3().unwrap();
    let mut q = m.neutral();
    for (name, v) in &cfg.behavior.ini_joint_pos {
        q[7 + m.joint_id(name).unwrap()] = *v;
    }
    q[2] = 0.7;
    let v = vec![0.0; m.nv];
    let mut c = Controller::new(m, cfg).unwrap();
    c.request(Request::Stand);
    let mut t = 0.0;
    // stand up, then start the one-leg sequence (its transitions run inside ticks)
    for _ in 0..1500 {
        c.tick(t, &q, &v);
        t += 0.001;
    }
    c.request(Request::OneLeg {
        swing: 1,
        height: 0.05,
        duration: 0.5,
    });
    for _ in 0..500 {
        c.tick(t, &q, &v);
        t += 0.001;
    }
    let before = ALLOCS.with(|x| x.get());
    for _ in 0..6000 {
        c.tick(t, &q, &v);
        t += 0.001;
    }
    let n = ALLOCS.with(|x| x.get()) - before;
    assert_eq!(
        n, 0,
        "6000 controller ticks (through {:?}) allocated {n} times",
        c.state
    );
}

/// Why the condensed QP does not run on clarabel: its solve allocates (the nested timer maps of
/// clarabel 0.11.1 are rebuilt every solve). If this starts failing, clarabel may serve the
/// tick again.
#[test]
fn clarabel_condensed_solve_allocates() {
    let mut w = wbc();
    w.qp_mut().condensed_solver = ctrl::ihwbc::CondensedSolver::Clarabel;
    let mut rng = Rng(4);
    let (q, v) = random_state(&mut w, &mut rng);
    w.update(&q, &v).unwrap();
    let before = ALLOCS.with(|c| c.get());
    w.update(&q, &v).unwrap();
    let n = ALLOCS.with(|c| c.get()) - before;
    println!("clarabel condensed tick: {n} allocations");
    assert!(n > 0);
}
