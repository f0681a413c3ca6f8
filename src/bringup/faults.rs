//! Faults injected into a bring-up run (`--inject FAULT[:BOARD][=VALUE]`, docs/bringup.md
//! "Faults"), each meant to be caught by one step. On `sim` the joint and sensor faults act on
//! the simulated boards; the bus faults need the software SubDevices (`hil`) or the robot.

use super::robot::Reading;
use std::str::FromStr;

/// What is wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// The board's torque acts against its encoder.
    Polarity,
    /// The board's configured ratio is this factor off: its motor encoder, which its loop runs
    /// on, reads each motion times the factor, while the joint-side absolute sensor is right.
    Gear(f64),
    /// The board's absolute sensor stops at its first reading.
    StuckEncoder,
    /// The board's absolute sensor jumps by this much (rad) a second into the run.
    EncoderJump(f64),
    /// The board's absolute sensor reads this much more than its angle (mis-zeroed, rad); the
    /// motor encoder, zeroed from it, inherits the offset.
    ZeroOffset(f64),
    /// The IMU repeats its first reading.
    ImuFreeze,
    /// The IMU's z axis reads reversed (gyro and specific force).
    ImuFlip,
    /// The left sole's force sensor reads this much more (N).
    FootOffset(f64),
    /// The board's motor gives this factor times the torque the board commands and reports
    /// (a wrong torque constant in its parameters, or a weak motor).
    TorqueConstant(f64),
    /// The board's winding reads this temperature (°C): a hot motor.
    Overheat(f64),
    /// A fault of the bus.
    Bus(BusFault),
}

/// Faults of the bus and its boards, applied by the software SubDevices (`hil`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BusFault {
    /// The board reports a wrong product code.
    Product,
    /// The board reports a wrong revision.
    Revision,
    /// The board and the next one on the ring are exchanged.
    Swap,
    /// The board is not on the ring.
    Missing,
    /// A board the manifest does not have, at the end of the ring.
    Extra,
    /// The board holds a wrong value (this one, or twice the file's) for its first parameter.
    Param(Option<f64>),
    /// This many consecutive replies are lost, half a second into the cycles.
    DropFrames(u32),
    /// Each reply is lost with this probability.
    FrameLoss(f64),
    /// Each reply leaves this late (ms).
    Delay(f64),
}

impl BusFault {
    /// Whether the fault is on one board (`FAULT:BOARD`).
    pub fn on_board(self) -> bool {
        matches!(
            self,
            BusFault::Product
                | BusFault::Revision
                | BusFault::Swap
                | BusFault::Missing
                | BusFault::Param(_)
        )
    }
}

/// One injected fault.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// What is wrong.
    pub kind: FaultKind,
    /// The board it is on (a name from ethercat.toml), for the joint faults.
    pub board: Option<String>,
    /// The text it was given as.
    pub text: String,
}

/// A fault that cannot be parsed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--inject {text}: {problem}")]
pub struct FaultError {
    text: String,
    problem: String,
}

impl FromStr for Fault {
    type Err = FaultError;

    fn from_str(text: &str) -> Result<Self, FaultError> {
        let err = |problem: &str| FaultError {
            text: text.into(),
            problem: problem.into(),
        };
        let (head, value) = match text.split_once('=') {
            Some((h, v)) => (
                h,
                Some(
                    v.parse::<f64>()
                        .map_err(|_| err("VALUE must be a number"))?,
                ),
            ),
            None => (text, None),
        };
        let (name, board) = match head.split_once(':') {
            Some((n, b)) => (n, Some(b.to_string())),
            None => (head, None),
        };
        let need = |v: Option<f64>| v.ok_or_else(|| err("this fault needs =VALUE"));
        let kind = match name {
            "polarity" => FaultKind::Polarity,
            "gear" => FaultKind::Gear(need(value)?),
            "stuck_encoder" => FaultKind::StuckEncoder,
            "encoder_jump" => FaultKind::EncoderJump(need(value)?),
            "zero_offset" => FaultKind::ZeroOffset(need(value)?),
            "imu_freeze" => FaultKind::ImuFreeze,
            "imu_flip" => FaultKind::ImuFlip,
            "foot_offset" => FaultKind::FootOffset(need(value)?),
            "torque_constant" => FaultKind::TorqueConstant(need(value)?),
            "overheat" => FaultKind::Overheat(need(value)?),
            "product" => FaultKind::Bus(BusFault::Product),
            "revision" => FaultKind::Bus(BusFault::Revision),
            "swap" => FaultKind::Bus(BusFault::Swap),
            "missing" => FaultKind::Bus(BusFault::Missing),
            "extra" => FaultKind::Bus(BusFault::Extra),
            "param" => FaultKind::Bus(BusFault::Param(value)),
            "drop_frames" => FaultKind::Bus(BusFault::DropFrames(need(value)?.max(0.0) as u32)),
            "frame_loss" => FaultKind::Bus(BusFault::FrameLoss(need(value)?)),
            "delay" => FaultKind::Bus(BusFault::Delay(need(value)?)),
            _ => return Err(err("unknown fault; see draco bringup run --help")),
        };
        let on_board = match kind {
            FaultKind::Bus(b) => b.on_board(),
            k => matches!(
                k,
                FaultKind::Polarity
                    | FaultKind::Gear(_)
                    | FaultKind::StuckEncoder
                    | FaultKind::EncoderJump(_)
                    | FaultKind::TorqueConstant(_)
                    | FaultKind::Overheat(_)
            ),
        };
        if on_board && board.is_none() {
            return Err(err("this fault is on one board: FAULT:BOARD"));
        }
        Ok(Fault {
            kind,
            board,
            text: text.into(),
        })
    }
}

/// A fault this target cannot apply, or a board it does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TargetError {
    /// A fault of the bus on the simulated robot.
    #[error("--inject {0}: a bus fault; it needs --target hil (the software SubDevices)")]
    NeedsBus(String),
    /// A board the bus does not have.
    #[error("--inject {fault}: ethercat.toml has no actuator board {board}")]
    NoBoard {
        /// The fault.
        fault: String,
        /// The board it named.
        board: String,
    },
}

/// When the encoder-jump fault strikes (s after the first reading).
const JUMP_AT_S: f64 = 1.0;

/// A fault of a joint or a sensor resolved to what it acts on: the actuator (ring order of
/// the actuators) when it is on one.
#[derive(Debug, Clone, Copy)]
pub struct Injected {
    /// What is wrong.
    pub kind: FaultKind,
    /// The actuator it is on.
    pub actuator: Option<usize>,
}

impl Injected {
    /// Fault `f` on the actuators named `names` (ring order).
    pub fn resolve(f: &Fault, names: &[String]) -> Result<Self, TargetError> {
        let actuator = match &f.board {
            Some(b) => {
                Some(
                    names
                        .iter()
                        .position(|n| n == b)
                        .ok_or_else(|| TargetError::NoBoard {
                            fault: f.text.clone(),
                            board: b.clone(),
                        })?,
                )
            }
            None => None,
        };
        Ok(Injected {
            kind: f.kind,
            actuator,
        })
    }

    /// The fault on this cycle's reading `r` of the sensors (time `t`; `first` is the run's
    /// first reading). The faults of a board's loop (polarity, gear, the torque the motor
    /// gives) act elsewhere; a wrong torque constant shows here as the torque the board
    /// reports, the plant's over the factor.
    pub fn apply(&self, t: f64, first: &Reading, r: &mut Reading) {
        match (self.kind, self.actuator) {
            (FaultKind::StuckEncoder, Some(a)) => {
                r.actuators[a].q = first.actuators[a].q;
                r.actuators[a].qd = 0.0;
            }
            (FaultKind::EncoderJump(d), Some(a)) if t >= first.t + JUMP_AT_S => {
                r.actuators[a].q += d
            }
            (FaultKind::ZeroOffset(d), Some(a)) => r.actuators[a].q += d,
            (FaultKind::ImuFreeze, _) => {
                r.imu_quat = first.imu_quat;
                r.imu_gyro = first.imu_gyro;
                r.imu_accel = first.imu_accel;
            }
            (FaultKind::ImuFlip, _) => {
                r.imu_gyro[2] = -r.imu_gyro[2];
                r.imu_accel[2] = -r.imu_accel[2];
            }
            (FaultKind::FootOffset(n), _) => r.foot_force_z[0] += n,
            (FaultKind::TorqueConstant(k), Some(a)) => r.actuators[a].tau /= k,
            (FaultKind::Overheat(c), Some(a)) => r.temperature[a] = c,
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse_with_their_board_and_value() {
        let f: Fault = "gear:R_Knee_FE=1.5".parse().unwrap();
        assert_eq!(f.kind, FaultKind::Gear(1.5));
        assert_eq!(f.board.as_deref(), Some("R_Knee_FE"));
        assert_eq!(
            "imu_flip".parse::<Fault>().unwrap().kind,
            FaultKind::ImuFlip
        );
        assert_eq!(
            "delay=2".parse::<Fault>().unwrap().kind,
            FaultKind::Bus(BusFault::Delay(2.0))
        );
        assert!("polarity"
            .parse::<Fault>()
            .unwrap_err()
            .to_string()
            .contains("FAULT:BOARD"));
        assert!("gear:X"
            .parse::<Fault>()
            .unwrap_err()
            .to_string()
            .contains("VALUE"));
        assert!("melt"
            .parse::<Fault>()
            .unwrap_err()
            .to_string()
            .contains("unknown"));
    }
}
