//! `draco cmd BEHAVIOR`: send one behaviour request on DRACO_USER_CMD (what scripts use to drive
//! a running stack, simulated or real).

use anyhow::bail;
use lcmtypes::channels;
use lcmtypes::draco::user_cmd_t;

#[derive(clap::Args)]
pub struct CmdArgs {
    /// initialize, stand, balance, sway, squat, one-leg, step (--steps), walk (--steps,
    /// --step-length, --step-width, --turn, --strafe), stop, damp, estop; on the gantry:
    /// gravcomp, foot-osc (--side, --amplitude, --frequency).
    behavior: String,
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
    /// Sway / squat amplitude (m).
    #[arg(long, default_value_t = 0.05)]
    amplitude: f64,
    /// Sway / squat frequency (Hz).
    #[arg(long, default_value_t = 0.2)]
    frequency: f64,
    /// One-leg lift height (m).
    #[arg(long, default_value_t = 0.05)]
    height: f64,
    /// One-leg hold duration (s).
    #[arg(long, default_value_t = 5.0)]
    duration: f64,
    /// One-leg swing foot: left or right.
    #[arg(long, default_value = "right")]
    side: String,
    /// LCM URL.
    #[arg(long)]
    lcm_url: Option<String>,
}

pub fn run(a: CmdArgs) -> anyhow::Result<()> {
    let behavior = match a.behavior.as_str() {
        "initialize" => user_cmd_t::INITIALIZE,
        "stand" => user_cmd_t::STAND,
        "balance" => user_cmd_t::BALANCE,
        "sway" => user_cmd_t::SWAY,
        "squat" => user_cmd_t::SQUAT,
        "one-leg" | "one_leg" => user_cmd_t::ONE_LEG,
        "step" => user_cmd_t::STEP,
        "walk" => user_cmd_t::WALK,
        "stop" => user_cmd_t::STOP,
        "damp" => user_cmd_t::DAMP,
        "estop" => user_cmd_t::ESTOP,
        "gravcomp" => user_cmd_t::GRAVCOMP,
        "foot-osc" | "foot_osc" => user_cmd_t::FOOT_OSC,
        other => bail!("unknown behavior {other} (initialize, stand, balance, sway, squat, one-leg, step, walk, stop, damp, estop, gravcomp, foot-osc)"),
    };
    let axis: Vec<f64> = a
        .axis
        .split(',')
        .map(|x| x.trim().parse())
        .collect::<Result<_, _>>()?;
    if axis.len() != 2 {
        bail!("--axis takes x,y");
    }
    let side = match a.side.as_str() {
        "left" => 0,
        "right" => 1,
        s => bail!("--side is left or right, not {s}"),
    };
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)?;
    let msg = user_cmd_t {
        utime: now.as_micros() as i64,
        cmd_id: now.as_nanos() as i64,
        behavior,
        axis: [axis[0], axis[1], 0.0],
        amplitude: a.amplitude,
        frequency: a.frequency,
        height: a.height,
        duration: a.duration,
        side,
        n_steps: a.steps,
        step_length: a.step_length,
        step_width: a.step_width,
        turn: a.turn,
        strafe: a.strafe,
        note: format!("draco cmd {}", a.behavior),
    };
    let mut lcm = lcm::Lcm::new(a.lcm_url.as_deref()).map_err(|e| anyhow::anyhow!("{e}"))?;
    lcm.publish(channels::USER_CMD, &msg)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(())
}
