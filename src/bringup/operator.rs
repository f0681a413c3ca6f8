//! The gantry on the robot is the operator's hoist (docs/bringup.md, "Steps":
//! `lower_and_stand` on `hw`): what the standing step asks of the gantry is said to the
//! operator, once per change of what to do, and the step's own gates (contact within its
//! lowering, the soles' asymmetry, the torso's tilt, the weight on the soles) judge what the
//! operator did.

use super::robot::Gantry;

/// What the operator is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Instruction {
    /// Pay the hoist out slowly until both soles touch.
    Lower,
    /// Slacken the hoist so the robot takes its weight.
    Release,
    /// Unhook: the robot stands alone.
    Unhook,
}

/// The operator's side of the gantry: turns the step's requests into instructions.
#[derive(Debug, Default)]
pub struct OperatorGantry {
    last: Option<Gantry>,
    said: Option<Instruction>,
}

impl OperatorGantry {
    /// The instruction that request `g` means, when it is new (paying out more is lowering,
    /// carrying less is releasing, letting go is unhooking); `None` when the operator is
    /// already doing it.
    pub fn instruct(&mut self, g: Gantry) -> Option<Instruction> {
        let now = match (self.last, g) {
            (_, Gantry::Detached) => Instruction::Unhook,
            (
                Some(Gantry::Winch {
                    lowered_m: before,
                    max_force_n: held,
                }),
                Gantry::Winch {
                    lowered_m,
                    max_force_n,
                },
            ) if lowered_m <= before && max_force_n < held => Instruction::Release,
            (Some(Gantry::Winch { .. }), Gantry::Winch { .. }) => {
                self.said.unwrap_or(Instruction::Lower)
            }
            _ => Instruction::Lower,
        };
        self.last = Some(g);
        (self.said != Some(now)).then(|| {
            self.said = Some(now);
            now
        })
    }
}

/// What to tell the operator for `i` (the numbers are the script's `lower_and_stand` step's).
pub fn say(i: Instruction) -> &'static str {
    match i {
        Instruction::Lower => {
            "lower the robot on the hoist, slowly (the script's lower_speed_mps), until both \
             soles touch the ground; the step aborts past lower_max_m of the script's time"
        }
        Instruction::Release => {
            "slacken the hoist over the script's release_s: the robot takes its own weight"
        }
        Instruction::Unhook => {
            "the robot stands on its own: keep the hoist slack and ready, it balances for \
             balance_s"
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn winch(lowered_m: f64, max_force_n: f64) -> Gantry {
        Gantry::Winch {
            lowered_m,
            max_force_n,
        }
    }

    #[test]
    fn each_phase_of_the_standing_step_is_said_once() {
        let mut o = OperatorGantry::default();
        let mut said = Vec::new();
        // the step: paying out at 5 cm/s, then carrying less and less, then letting go
        let lower = (0..100).map(|k| winch(k as f64 * 5e-5, 4000.0));
        let release = (0..50).map(|k| winch(4.95e-3, 400.0 - 8.0 * k as f64));
        for g in lower
            .chain(release)
            .chain([Gantry::Detached, Gantry::Detached])
        {
            said.extend(o.instruct(g));
        }
        assert_eq!(
            said,
            [
                Instruction::Lower,
                Instruction::Release,
                Instruction::Unhook
            ]
        );
        assert!(say(Instruction::Lower).contains("both soles"));
    }
}
