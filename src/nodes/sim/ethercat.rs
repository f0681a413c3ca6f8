//! The sim node's EtherCAT side (`draco node sim --ethercat IF`): the robot's boards as
//! software SubDevices on a raw socket. Each process-data frame from the MainDevice applies the
//! boards' torques through their firmware, steps the plant once and reports the new state.

use super::SimNode;
use std::time::Duration;

/// The EtherCAT side of the sim node: the software bus on a raw socket, and the boards'
/// firmware between the plant and the process data.
pub(super) struct EcatSide {
    sock: hw_bridge::transport::RawSocket,
    ring: hw_bridge::ring::Ring,
    boards: PlantBoards,
    frame: Vec<u8>,
}

/// The boards' firmware between a plant and the process data of a hardware-in-the-loop cycle
/// (`hw_bridge::softbus::BoardSide` on a [`sim_bridge::SimCore`]).
pub struct PlantBoards {
    boards: hw_bridge::softbus::BoardSide,
    joints: hw_bridge::JointState,
    tau: Vec<f64>,
}

impl PlantBoards {
    /// The boards of `bus` on `model`.
    pub fn new(bus: &hw_bridge::BusConfig, model: &model::Model) -> anyhow::Result<Self> {
        let n = model.njoints();
        Ok(PlantBoards {
            boards: hw_bridge::softbus::BoardSide::new(bus, model)?,
            joints: hw_bridge::JointState {
                q: vec![0.0; n],
                qd: vec![0.0; n],
                tau: vec![0.0; n],
            },
            tau: vec![0.0; n],
        })
    }

    /// Gives actuator `a` a wiring or configuration fault (fault-injection runs).
    pub fn set_fault(&mut self, a: usize, f: hw_bridge::softbus::ActuatorFault) {
        self.boards.set_fault(a, f);
    }

    /// One process-data frame's firmware: the boards' torques from their outputs on the
    /// plant's state, one plant step when `step`, the new state into the boards' inputs.
    pub fn cycle(
        &mut self,
        core: &mut sim_bridge::SimCore,
        ring: &mut hw_bridge::ring::Ring,
        step: bool,
    ) -> Result<(), sim_bridge::plant::PlantError> {
        let stepped = self.apply(core, ring, step);
        self.latch(core, ring);
        stepped
    }

    /// The boards' torques from their outputs on the plant's state, then one plant step when
    /// `step`.
    pub fn apply(
        &mut self,
        core: &mut sim_bridge::SimCore,
        ring: &hw_bridge::ring::Ring,
        step: bool,
    ) -> Result<(), sim_bridge::plant::PlantError> {
        let s = core.state();
        self.joints.q.copy_from_slice(&s.q);
        self.joints.qd.copy_from_slice(&s.qd);
        self.joints.tau.copy_from_slice(&s.tau);
        self.boards.torques(ring, &self.joints, &mut self.tau);
        if step {
            core.step_torques(&self.tau)
        } else {
            Ok(())
        }
    }

    /// The plant's sensors into every board's inputs: what the next frame reads.
    pub fn latch(&mut self, core: &mut sim_bridge::SimCore, ring: &mut hw_bridge::ring::Ring) {
        let m = core.sample();
        self.joints.q.copy_from_slice(&m.q);
        self.joints.qd.copy_from_slice(&m.qd);
        self.joints.tau.copy_from_slice(&m.tau);
        let sens = hw_bridge::io::SensillumInputs {
            status_word: 1,
            force_z: m.foot_force_z,
            imu_quat: m.imu_quat,
            imu_gyro: m.imu_gyro,
            imu_accel: m.imu_accel,
        };
        self.boards.fill_inputs(ring, &self.joints, &sens);
    }
}

impl EcatSide {
    /// The boards of the robot `model` on `iface`, their inputs latched from `core`.
    pub(super) fn open(
        iface: &str,
        model: &model::Model,
        core: &mut sim_bridge::SimCore,
    ) -> anyhow::Result<Self> {
        let bus = hw_bridge::BusConfig::load(crate::robot::dir()?.ethercat_toml())?;
        let io = hw_bridge::io::BusIo::new(&bus, &model.joint_names)?;
        let mut ring = hw_bridge::softbus::ring(&bus, &io);
        let mut boards = PlantBoards::new(&bus, model)?;
        boards.latch(core, &mut ring);
        let sock = hw_bridge::transport::RawSocket::open(iface)
            .map_err(|e| anyhow::anyhow!("EtherCAT interface {iface}: {e} (needs CAP_NET_RAW)"))?;
        sock.set_timeout(Duration::from_millis(1))?;
        Ok(EcatSide {
            sock,
            ring,
            boards,
            frame: vec![0u8; 2048],
        })
    }
}

impl SimNode {
    /// Serves the frames that arrived: each process-data frame applies the boards' torques,
    /// steps the plant once (unless paused) and reports the new state.
    pub(super) fn poll_ethercat(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let mut e = self.ecat.take().expect("EtherCAT side");
        let r = self.serve_frames(&mut e, lcm);
        self.ecat = Some(e);
        r
    }

    fn serve_frames(&mut self, e: &mut EcatSide, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        for _ in 0..8 {
            let Some(n) = e.sock.recv(&mut e.frame)? else {
                return Ok(());
            };
            if !hw_bridge::transport::is_main_device_frame(&e.frame[..n]) {
                continue;
            }
            let mut stepped = Ok(false);
            let latched = self.opts.ethercat_latched;
            let EcatSide {
                ring,
                boards,
                frame,
                sock,
            } = e;
            let mut cyclic = false;
            let ok = ring.process(&mut frame[..n], &mut |ring| {
                cyclic = true;
                if latched {
                    return;
                }
                let step = !self.core.paused();
                stepped = boards.cycle(&mut self.core, ring, step).map(|_| step);
                if step {
                    self.loop_times.push(self.core.last_step_wall_s() * 1e6);
                }
            });
            if ok {
                sock.send(&frame[..n])?;
            }
            if latched && cyclic {
                // the reply carried what the boards latched; now the outputs act
                let step = !self.core.paused();
                stepped = boards.apply(&mut self.core, ring, step).map(|_| step);
                boards.latch(&mut self.core, ring);
                if step {
                    self.loop_times.push(self.core.last_step_wall_s() * 1e6);
                }
            }
            if stepped? {
                self.seq += 1;
                self.publish_truth(lcm)?;
                if self.seq % 1000 == 0 {
                    self.periodic(lcm, false)?;
                }
            }
        }
        Ok(())
    }
}
