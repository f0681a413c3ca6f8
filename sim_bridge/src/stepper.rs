//! Bullet's step on a thread of its own, so that the stack computes while the physics runs
//! (docs/architecture.md "Pipelined runs"): [`Plant::begin_step`](crate::Plant::begin_step)
//! lends the physics client to this thread for one `stepSimulation`, and
//! [`Plant::finish_step`](crate::Plant::finish_step) waits for it before the plant reads its
//! state. Nothing else touches the client meanwhile: the plant refuses every call that would
//! while a step is in flight, and waits for it when it is dropped.

use rubullet::PhysicsClient;
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long either side spins on its channel before it sleeps on it: a step and the stack's
/// tick each take a few hundred microseconds, and waking a sleeping thread costs tens
/// (measured in docs/architecture.md "Pipelined runs").
const SPIN: Duration = Duration::from_micros(500);

/// The next message on `rx`: spinning for [`SPIN`], then sleeping until it comes.
fn receive<T>(rx: &mpsc::Receiver<T>) -> Result<T, mpsc::RecvError> {
    let start = Instant::now();
    while start.elapsed() < SPIN {
        match rx.try_recv() {
            Ok(m) => return Ok(m),
            Err(mpsc::TryRecvError::Disconnected) => return Err(mpsc::RecvError),
            Err(mpsc::TryRecvError::Empty) => std::hint::spin_loop(),
        }
    }
    rx.recv()
}

/// The physics client lent for one step.
struct Lent(*mut PhysicsClient);

// SAFETY: the client moves between two threads but is used by one at a time: the plant lends
// it in `begin_step` and uses it again only after `finish_step` has received this thread's
// answer (or, when dropped, after waiting for it). Bullet's in-process (DIRECT) client keeps no
// state tied to the thread that made it.
unsafe impl Send for Lent {}

/// A thread that runs lent physics steps, one at a time, in the order they come.
pub struct Stepper {
    jobs: Option<mpsc::SyncSender<Lent>>,
    done: mpsc::Receiver<Result<(), String>>,
    thread: Option<JoinHandle<()>>,
}

impl Stepper {
    /// Starts the thread.
    pub fn new() -> std::io::Result<Self> {
        // one step at a time: channels of one slot, allocated here and never again
        let (jobs, inbox) = mpsc::sync_channel::<Lent>(1);
        let (answer, done) = mpsc::sync_channel(1);
        let thread = std::thread::Builder::new()
            .name("bullet-step".into())
            .spawn(move || {
                while let Ok(Lent(client)) = receive(&inbox) {
                    // SAFETY: see `Lent`; the pointer comes from a live `&mut PhysicsClient`
                    // whose owner waits for this answer before using or dropping it.
                    let r = unsafe { (*client).step_simulation() };
                    if answer.send(r.map_err(|e| format!("{e:?}"))).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Stepper {
            jobs: Some(jobs),
            done,
            thread: Some(thread),
        })
    }

    /// Lends `client` for one step. The caller must not touch it until [`Stepper::wait`]
    /// has returned.
    pub(crate) fn start(&self, client: &mut PhysicsClient) -> Result<(), String> {
        let jobs = self
            .jobs
            .as_ref()
            .ok_or("the stepping thread has stopped")?;
        jobs.send(Lent(client as *mut PhysicsClient))
            .map_err(|_| "the stepping thread has stopped".to_string())
    }

    /// Waits for the step lent last and returns Bullet's answer.
    pub(crate) fn wait(&self) -> Result<(), String> {
        receive(&self.done).map_err(|_| "the stepping thread has stopped".to_string())?
    }
}

impl Drop for Stepper {
    fn drop(&mut self) {
        // closing the channel ends the thread's loop
        self.jobs = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
