//! The project's LCM channels and the type each carries (docs/architecture.md, "Channels").

/// Default LCM URL: multicast on the host only (ttl=0).
pub const DEFAULT_URL: &str = "udpm://239.255.76.67:7667?ttl=0";

pub const SENSORS: &str = "DRACO_SENSORS";
pub const COMMAND: &str = "DRACO_COMMAND";
pub const STATE: &str = "DRACO_STATE";
pub const PLAN: &str = "DRACO_PLAN";
pub const USER_CMD: &str = "DRACO_USER_CMD";
pub const WBC: &str = "DRACO_WBC";
pub const SIM_TRUTH: &str = "DRACO_SIM_TRUTH";
pub const SIM_CTRL: &str = "DRACO_SIM_CTRL";
pub const BRIDGE_STATUS: &str = "DRACO_BRIDGE_STATUS";
pub const ROBOT_INFO: &str = "DRACO_ROBOT_INFO";
pub const REPLY: &str = "DRACO_REPLY";

/// A channel, its message type, who sends it and how often.
#[derive(Clone, Copy, Debug)]
pub struct Channel {
    pub name: &'static str,
    pub type_name: &'static str,
    pub flow: &'static str,
    pub rate: &'static str,
}

/// Every project channel.
pub const CHANNELS: &[Channel] = &[
    Channel {
        name: SENSORS,
        type_name: "draco.sensors_t",
        flow: "bridge -> estimator, ctrl, viz",
        rate: "1 kHz",
    },
    Channel {
        name: COMMAND,
        type_name: "draco.command_t",
        flow: "ctrl -> bridge",
        rate: "1 kHz",
    },
    Channel {
        name: STATE,
        type_name: "draco.state_t",
        flow: "estimator -> ctrl, planner, viz",
        rate: "1 kHz",
    },
    Channel {
        name: PLAN,
        type_name: "draco.plan_t",
        flow: "planner -> ctrl, viz",
        rate: "on replan",
    },
    Channel {
        name: USER_CMD,
        type_name: "draco.user_cmd_t",
        flow: "CLI, scripts -> planner, ctrl",
        rate: "on demand",
    },
    Channel {
        name: WBC,
        type_name: "draco.wbc_t",
        flow: "ctrl -> viz",
        rate: "1 kHz",
    },
    Channel {
        name: REPLY,
        type_name: "draco.reply_t",
        flow: "ctrl, planner -> CLI, scripts",
        rate: "one per request",
    },
    Channel {
        name: SIM_TRUTH,
        type_name: "draco.sim_truth_t",
        flow: "sim bridge -> viz, tests",
        rate: "1 kHz",
    },
    Channel {
        name: SIM_CTRL,
        type_name: "draco.sim_ctrl_t",
        flow: "tests, CLI -> sim bridge",
        rate: "on demand",
    },
    Channel {
        name: BRIDGE_STATUS,
        type_name: "draco.bridge_status_t",
        flow: "bridges -> all",
        rate: "10 Hz",
    },
    Channel {
        name: ROBOT_INFO,
        type_name: "draco.robot_info_t",
        flow: "every node -> all",
        rate: "1 Hz",
    },
];

/// Channels that carry `type_name`.
pub fn channels_of(type_name: &str) -> impl Iterator<Item = &'static Channel> + '_ {
    CHANNELS.iter().filter(move |c| c.type_name == type_name)
}

/// The type a channel carries.
pub fn type_of_channel(channel: &str) -> Option<&'static str> {
    CHANNELS
        .iter()
        .find(|c| c.name == channel)
        .map(|c| c.type_name)
}
