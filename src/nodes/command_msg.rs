//! `ctrl::controller::JointCommand` -> `draco.command_t` (DRACO_COMMAND), the one conversion
//! of the controller's command to the wire: the mode of every joint is the robot's, and the
//! gains go out only in joint-impedance mode (in off and damping modes the bridges apply no
//! stiffness from the message). And back, `draco.command_t` -> the simulated boards'
//! [`sim_bridge::JointCommands`], for a command the sim node admitted.

use ctrl::controller::{JointCommand, Mode};
use lcmtypes::draco::command_t;
use sim_bridge::firmware::SetPoint;
use sim_bridge::{JointCommands, JointMode};

/// The message's joint count does not match the command's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a command for {command} joints does not fit DRACO_COMMAND's {wire}")]
pub struct JointCountMismatch {
    /// Joints of the controller's command.
    pub command: usize,
    /// Joints of the message.
    pub wire: usize,
}

/// Writes `cmd`, answering the sample stamped `utime`, `seq`, into `out` (no allocation).
pub fn write_command(
    cmd: &JointCommand,
    utime: i64,
    seq: i64,
    out: &mut command_t,
) -> Result<(), JointCountMismatch> {
    let n = out.q_des.len();
    if cmd.q_des.len() != n {
        return Err(JointCountMismatch {
            command: cmd.q_des.len(),
            wire: n,
        });
    }
    let mode = i8::from(cmd.mode);
    let stiff = cmd.mode == Mode::JointImpedance;
    out.utime = utime;
    out.seq = seq;
    out.mode = mode;
    out.joint_mode.fill(mode);
    out.q_des.copy_from_slice(&cmd.q_des);
    out.qd_des.copy_from_slice(&cmd.qd_des);
    out.tau_ff.copy_from_slice(&cmd.tau_ff);
    for (wire, &kp) in out.kp.iter_mut().zip(&cmd.kp) {
        *wire = if stiff { kp } else { 0.0 };
    }
    for (wire, &kd) in out.kd.iter_mut().zip(&cmd.kd) {
        *wire = if stiff { kd } else { 0.0 };
    }
    out.knee_int_force = cmd.knee_int_force;
    Ok(())
}

/// A joint mode of `command_t.joint_mode`; an unknown value is off.
fn joint_mode(wire: i8) -> JointMode {
    match wire {
        command_t::MODE_JOINT_IMPEDANCE => JointMode::JointImpedance,
        command_t::MODE_DAMPING => JointMode::Damping,
        _ => JointMode::Off,
    }
}

/// Writes the admitted command `c` into the boards' command `out` (sized for the model's
/// joints, which are the message's; no allocation).
pub fn read_command(c: &command_t, out: &mut JointCommands) {
    out.present = true;
    for (j, (mode, sp)) in out.mode.iter_mut().zip(&mut out.set_point).enumerate() {
        *mode = joint_mode(c.joint_mode[j]);
        *sp = SetPoint {
            q: c.q_des[j],
            qd: c.qd_des[j],
            tau: c.tau_ff[j],
            kp: c.kp[j],
            kd: c.kd[j],
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command(n: usize, mode: Mode) -> JointCommand {
        let ramp = |s: f64| (0..n).map(|j| s * (j as f64 + 1.0)).collect::<Vec<_>>();
        JointCommand {
            mode,
            q_des: ramp(0.1),
            qd_des: ramp(0.2),
            tau_ff: ramp(3.0),
            kp: ramp(100.0),
            kd: ramp(2.0),
            knee_int_force: [4.0, -5.0],
        }
    }

    #[test]
    fn impedance_commands_carry_their_gains_and_stamp() {
        let mut out = command_t::default();
        let n = out.q_des.len();
        let c = command(n, Mode::JointImpedance);
        write_command(&c, 1234, 56, &mut out).unwrap();
        assert_eq!(
            (out.utime, out.seq, out.mode),
            (1234, 56, command_t::MODE_JOINT_IMPEDANCE)
        );
        assert!(out
            .joint_mode
            .iter()
            .all(|&m| m == command_t::MODE_JOINT_IMPEDANCE));
        assert_eq!(&out.q_des[..], &c.q_des[..]);
        assert_eq!(&out.qd_des[..], &c.qd_des[..]);
        assert_eq!(&out.tau_ff[..], &c.tau_ff[..]);
        assert_eq!(&out.kp[..], &c.kp[..]);
        assert_eq!(&out.kd[..], &c.kd[..]);
        assert_eq!(out.knee_int_force, [4.0, -5.0]);
    }

    #[test]
    fn damping_and_off_send_no_stiffness() {
        for (mode, wire) in [
            (Mode::Damping, command_t::MODE_DAMPING),
            (Mode::Off, command_t::MODE_OFF),
        ] {
            let mut out = command_t::default();
            let c = command(out.q_des.len(), mode);
            write_command(&c, 0, 0, &mut out).unwrap();
            assert_eq!(out.mode, wire);
            assert!(out.kp.iter().chain(&out.kd).all(|&g| g == 0.0), "{mode:?}");
        }
    }

    #[test]
    fn a_command_of_another_robot_is_refused() {
        let mut out = command_t::default();
        let c = command(out.q_des.len() - 2, Mode::JointImpedance);
        let e = write_command(&c, 0, 0, &mut out).unwrap_err();
        assert_eq!(e.command + 2, e.wire);
        assert_eq!(out, command_t::default(), "nothing written");
    }

    #[test]
    fn an_admitted_command_reaches_the_boards_as_sent() {
        let mut wire = command_t::default();
        let n = wire.q_des.len();
        write_command(&command(n, Mode::JointImpedance), 7, 3, &mut wire).unwrap();
        wire.joint_mode[1] = command_t::MODE_DAMPING;
        wire.joint_mode[2] = 99;
        let mut boards = JointCommands {
            present: false,
            mode: vec![JointMode::Off; n],
            set_point: vec![SetPoint::default(); n],
        };
        read_command(&wire, &mut boards);
        assert!(boards.present);
        assert_eq!(boards.mode[0], JointMode::JointImpedance);
        assert_eq!(boards.mode[1], JointMode::Damping);
        assert_eq!(boards.mode[2], JointMode::Off, "an unknown mode is off");
        for (j, sp) in boards.set_point.iter().enumerate() {
            let sent = [
                wire.q_des[j],
                wire.qd_des[j],
                wire.tau_ff[j],
                wire.kp[j],
                wire.kd[j],
            ];
            assert_eq!([sp.q, sp.qd, sp.tau, sp.kp, sp.kd], sent, "joint {j}");
        }
    }
}
