//! `draco cmd ACTION`: send one behaviour request on DRACO_USER_CMD, or one simulator control
//! on DRACO_SIM_CTRL (what scripts use to drive a running stack, simulated or real). A behaviour
//! request waits for the answer of the node that takes it (DRACO_REPLY): a refusal says why and
//! what to send first, and exits non-zero, as does no answer.

use anyhow::bail;
use lcmtypes::channels;
use lcmtypes::draco::{reply_t, sim_ctrl_t, user_cmd_t};
use std::cell::RefCell;
use std::rc::Rc;

/// What an action sends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Target {
    /// A behaviour request to the planner and the ctrl (`user_cmd_t` behaviour).
    Behavior(i8),
    /// A simulator control (`sim_ctrl_t` action).
    Sim(i8),
}

/// One action of `draco cmd`.
struct Action {
    /// Its name on the command line.
    name: &'static str,
    /// What it sends.
    target: Target,
    /// What it does, for the help.
    what: &'static str,
}

/// Every action `draco cmd` knows.
const ACTIONS: &[Action] = &[
    Action {
        name: "initialize",
        target: Target::Behavior(user_cmd_t::INITIALIZE),
        what: "joint-space move to the nominal posture (on the gantry)",
    },
    Action {
        name: "stand",
        target: Target::Behavior(user_cmd_t::STAND),
        what: "stand up on both feet with the WBC (after initialize)",
    },
    Action {
        name: "balance",
        target: Target::Behavior(user_cmd_t::BALANCE),
        what: "hold the current stance",
    },
    Action {
        name: "sway",
        target: Target::Behavior(user_cmd_t::SWAY),
        what: "CoM sway (--axis, --amplitude, --frequency)",
    },
    Action {
        name: "squat",
        target: Target::Behavior(user_cmd_t::SQUAT),
        what: "base-height cycles (--amplitude, --frequency)",
    },
    Action {
        name: "one-leg",
        target: Target::Behavior(user_cmd_t::ONE_LEG),
        what: "stand on one leg (--side, --height, --duration)",
    },
    Action {
        name: "step",
        target: Target::Behavior(user_cmd_t::STEP),
        what: "step in place (--steps, --swing-height)",
    },
    Action {
        name: "walk",
        target: Target::Behavior(user_cmd_t::WALK),
        what: "walk (--steps, --step-length, --step-width, --turn, --strafe, --swing-height)",
    },
    Action {
        name: "reach",
        target: Target::Behavior(user_cmd_t::REACH),
        what: "reach a hand to a point (--side, --target X,Y,Z in the stance frame, --duration); stop brings it back",
    },
    Action {
        name: "stop",
        target: Target::Behavior(user_cmd_t::STOP),
        what: "end the motion, balance",
    },
    Action {
        name: "damp",
        target: Target::Behavior(user_cmd_t::DAMP),
        what: "joint damping",
    },
    Action {
        name: "estop",
        target: Target::Behavior(user_cmd_t::ESTOP),
        what: "emergency stop: damping",
    },
    Action {
        name: "arm",
        target: Target::Behavior(user_cmd_t::ARM),
        what: "hw bridge (started with --arm): re-arm after a watchdog trip, e-stop or fault",
    },
    Action {
        name: "gravcomp",
        target: Target::Behavior(user_cmd_t::GRAVCOMP),
        what: "gravity compensation (on the gantry)",
    },
    Action {
        name: "foot-osc",
        target: Target::Behavior(user_cmd_t::FOOT_OSC),
        what: "foot sinusoid (on the gantry: --side, --amplitude, --frequency)",
    },
    Action {
        name: "gantry-hold",
        target: Target::Sim(sim_ctrl_t::GANTRY_HOLD),
        what: "simulator: the gantry holds the torso where it is",
    },
    Action {
        name: "gantry-release",
        target: Target::Sim(sim_ctrl_t::GANTRY_RELEASE),
        what: "simulator: release the gantry",
    },
    Action {
        name: "push",
        target: Target::Sim(sim_ctrl_t::PUSH),
        what: "simulator: push the torso (--force FX,FY,FZ, --push-duration)",
    },
    Action {
        name: "reset",
        target: Target::Sim(sim_ctrl_t::RESET),
        what: "simulator: back to the initial pose, on the gantry",
    },
    Action {
        name: "pause",
        target: Target::Sim(sim_ctrl_t::PAUSE),
        what: "simulator: stop stepping",
    },
    Action {
        name: "resume",
        target: Target::Sim(sim_ctrl_t::RESUME),
        what: "simulator: step again",
    },
];

fn actions_help() -> String {
    ACTIONS
        .iter()
        .map(|a| format!("  {:<15} {}", a.name, a.what))
        .collect::<Vec<_>>()
        .join("\n")
}

fn target_of(name: &str) -> anyhow::Result<Target> {
    let canonical = name.replace('_', "-");
    match ACTIONS.iter().find(|a| a.name == canonical) {
        Some(a) => Ok(a.target),
        None => bail!(
            "unknown action {name}; the actions are:\n{}",
            actions_help()
        ),
    }
}

#[derive(clap::Args)]
#[command(after_help = format!("Actions:\n{}", actions_help()))]
pub struct CmdArgs {
    /// The action (see the list below).
    action: String,
    /// Footsteps of step / walk (0: the fewest the limits allow).
    #[arg(long, default_value_t = 0)]
    steps: i32,
    /// Walk step length (m), negative backward.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    step_length: f64,
    /// Walk step width (m); 0 is the nominal width.
    #[arg(long, default_value_t = 0.0)]
    step_width: f64,
    /// Walk total turn (rad), positive left.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    turn: f64,
    /// Walk total strafe (m), positive left.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    strafe: f64,
    /// Sway axis x,y (world).
    #[arg(long, default_value = "0,1", allow_hyphen_values = true)]
    axis: String,
    /// Sway / squat / foot-osc amplitude (m).
    #[arg(long, default_value_t = 0.05)]
    amplitude: f64,
    /// Sway / squat / foot-osc frequency (Hz).
    #[arg(long, default_value_t = 0.2)]
    frequency: f64,
    /// One-leg lift height (m).
    #[arg(long, default_value_t = 0.05)]
    height: f64,
    /// Step / walk swing height (m); 0 takes the robot's `walking.swing_height`.
    #[arg(long, default_value_t = 0.0)]
    swing_height: f64,
    /// Step / walk step time, one double plus one single support (s); 0 takes the robot's
    /// `walking.t_ds + t_ss`, in whose proportion it is split.
    #[arg(long, default_value_t = 0.0)]
    step_time: f64,
    /// One-leg hold duration (s, default 5); reach move duration (s, default the robot's
    /// `behavior.reach.duration`).
    #[arg(long)]
    duration: Option<f64>,
    /// Reach target X,Y,Z (m): forward of the soles' midpoint, left of it, above the ground.
    #[arg(long, default_value = "0.4,0.3,0.9", allow_hyphen_values = true)]
    target: String,
    /// One-leg swing foot, foot-osc foot, reaching hand: left or right.
    #[arg(long, default_value = "right")]
    side: String,
    /// Push force FX,FY,FZ (N, world frame) at the torso CoM.
    #[arg(long, default_value = "0,40,0", allow_hyphen_values = true)]
    force: String,
    /// Push duration (s).
    #[arg(long, default_value_t = 0.5)]
    push_duration: f64,
    /// LCM URL.
    #[arg(long)]
    lcm_url: Option<String>,
    /// How long a behaviour request waits for its answer on DRACO_REPLY (s); 0: not at all.
    #[arg(long, default_value_t = 1.0)]
    wait: f64,
}

/// The node that answers a behaviour request on DRACO_REPLY (the hw bridge answers none).
fn answering_node(behavior: i8) -> Option<&'static str> {
    match behavior {
        user_cmd_t::STEP | user_cmd_t::WALK => Some("planner"),
        user_cmd_t::ARM => None,
        _ => Some("ctrl"),
    }
}

/// Waits up to `secs` for `node`'s answer to request `cmd_id`, printing every answer to it;
/// an error when the node refused it or did not answer.
fn await_reply(
    lcm: &mut lcm::Lcm,
    replies: &Rc<RefCell<Vec<reply_t>>>,
    cmd_id: i64,
    node: &str,
    secs: f64,
) -> anyhow::Result<()> {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs_f64(secs);
    let mut printed = 0;
    while std::time::Instant::now() < deadline {
        lcm.handle_timeout(10)?;
        let answers: Vec<reply_t> = replies
            .borrow()
            .iter()
            .filter(|r| r.cmd_id == cmd_id)
            .cloned()
            .collect();
        for r in &answers[printed..] {
            let state = if r.state.is_empty() {
                String::new()
            } else {
                format!("; state {}", r.state)
            };
            if r.accepted {
                println!("{}: {} accepted{state}", r.node, r.request);
            } else if r.node != node {
                // the awaited node's refusal is the command's error, said once below
                eprintln!("{}: {}", r.node, r.reason);
            }
        }
        printed = answers.len();
        if let Some(r) = answers.iter().find(|r| r.node == node) {
            if !r.accepted {
                bail!("the {node} refused {}: {}", r.request, r.reason);
            }
            return Ok(());
        }
    }
    bail!("no answer from the {node} within {secs} s: is `draco node {node}` running on this bus?")
}

/// Comma-separated numbers, exactly `n` of them, all finite.
fn numbers<const N: usize>(flag: &str, s: &str) -> anyhow::Result<[f64; N]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("{flag} {s}: {e}"))?;
    match <[f64; N]>::try_from(v) {
        Ok(a) if a.iter().all(|x| x.is_finite()) => Ok(a),
        _ => bail!("{flag} takes {N} finite numbers separated by commas, not {s}"),
    }
}

fn user_cmd(a: &CmdArgs, behavior: i8, now: std::time::Duration) -> anyhow::Result<user_cmd_t> {
    let [ax, ay] = numbers::<2>("--axis", &a.axis)?;
    // the reach's target rides in `axis`
    let axis = if behavior == user_cmd_t::REACH {
        numbers::<3>("--target", &a.target)?
    } else {
        [ax, ay, 0.0]
    };
    let side = match a.side.as_str() {
        "left" => 0,
        "right" => 1,
        s => bail!("--side is left or right, not {s}"),
    };
    Ok(user_cmd_t {
        utime: now.as_micros() as i64,
        cmd_id: now.as_nanos() as i64,
        behavior,
        axis,
        amplitude: a.amplitude,
        frequency: a.frequency,
        // the sole's lift: the one-leg hold's, or a walk's swing
        height: if matches!(behavior, user_cmd_t::STEP | user_cmd_t::WALK) {
            a.swing_height
        } else {
            a.height
        },
        // the one-leg hold's duration, a reach's move (0: the robot's) or a walk's step time
        duration: match behavior {
            user_cmd_t::STEP | user_cmd_t::WALK => a.step_time,
            user_cmd_t::REACH => a.duration.unwrap_or(0.0),
            _ => a.duration.unwrap_or(5.0),
        },
        side,
        n_steps: a.steps,
        step_length: a.step_length,
        step_width: a.step_width,
        turn: a.turn,
        strafe: a.strafe,
        note: format!("draco cmd {}", a.action),
    })
}

fn sim_ctrl(a: &CmdArgs, action: i8, now: std::time::Duration) -> anyhow::Result<sim_ctrl_t> {
    let mut m = sim_ctrl_t {
        utime: now.as_micros() as i64,
        action,
        ..Default::default()
    };
    if action == sim_ctrl_t::PUSH {
        m.force = numbers::<3>("--force", &a.force)?;
        if !(a.push_duration.is_finite() && a.push_duration > 0.0) {
            bail!("--push-duration must be a positive number of seconds");
        }
        m.duration = a.push_duration;
    }
    Ok(m)
}

pub fn run(a: CmdArgs) -> anyhow::Result<()> {
    let target = target_of(&a.action)?;
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)?;
    let mut lcm = lcm::Lcm::new(a.lcm_url.as_deref())?;
    let b = match target {
        Target::Sim(s) => {
            return Ok(lcm.publish(channels::SIM_CTRL, &sim_ctrl(&a, s, now)?)?);
        }
        Target::Behavior(b) => b,
    };
    let msg = user_cmd(&a, b, now)?;
    // listening before the request goes out, so no answer is missed
    let replies: Rc<RefCell<Vec<reply_t>>> = Rc::default();
    let sink = replies.clone();
    lcm.subscribe::<reply_t, _>(channels::REPLY, 16, move |_, r| sink.borrow_mut().push(r))?;
    lcm.publish(channels::USER_CMD, &msg)?;
    match answering_node(b) {
        Some(node) if a.wait > 0.0 => await_reply(&mut lcm, &replies, msg.cmd_id, node, a.wait),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_action_name_is_unique_and_found() {
        for (i, a) in ACTIONS.iter().enumerate() {
            assert_eq!(target_of(a.name).unwrap(), a.target);
            let twice = ACTIONS[..i].iter().any(|b| b.name == a.name);
            assert!(!twice, "{} twice", a.name);
        }
        assert_eq!(
            target_of("one_leg").unwrap(),
            Target::Behavior(user_cmd_t::ONE_LEG)
        );
        let e = target_of("jump").unwrap_err().to_string();
        assert!(e.contains("gantry-release") && e.contains("walk"), "{e}");
    }

    #[test]
    fn numbers_refuse_wrong_counts_and_non_finite_values() {
        assert_eq!(
            numbers::<3>("--force", "1, -2,3").unwrap(),
            [1.0, -2.0, 3.0]
        );
        assert!(numbers::<3>("--force", "1,2").is_err());
        assert!(numbers::<2>("--axis", "1,nan").is_err());
        assert!(numbers::<2>("--axis", "a,b").is_err());
    }
}
