//! A node's answer to a DRACO_USER_CMD request -> `draco.reply_t` (DRACO_REPLY): the request's
//! id and name, whether it was taken, the controller's state after it, and the reason of a
//! refusal with what to send first.

use ctrl::controller::{Controller, Refused, Request};
use lcmtypes::draco::{reply_t, user_cmd_t};

/// The controller's answer to `cmd` (which asked for `r`), at robot time `utime`.
pub fn ctrl_reply(
    cmd: &user_cmd_t,
    r: &Request,
    outcome: &Result<(), Refused>,
    ctrl: &Controller,
    utime: i64,
) -> reply_t {
    reply_t {
        utime,
        cmd_id: cmd.cmd_id,
        node: "ctrl".into(),
        request: r.name().into(),
        accepted: outcome.is_ok(),
        state: format!("{:?}", ctrl.state()),
        reason: outcome
            .as_ref()
            .err()
            .map_or_else(String::new, ToString::to_string),
    }
}

/// The planner's answer to `cmd` (the request `request`): refused for `refusal`, else taken.
pub fn planner_reply(
    cmd: &user_cmd_t,
    request: &str,
    refusal: Option<&dyn std::fmt::Display>,
    utime: i64,
) -> reply_t {
    reply_t {
        utime,
        cmd_id: cmd.cmd_id,
        node: "planner".into(),
        request: request.into(),
        accepted: refusal.is_none(),
        state: String::new(),
        reason: refusal.map_or_else(String::new, ToString::to_string),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_carries_its_reason_and_an_acceptance_none() {
        let cmd = user_cmd_t {
            cmd_id: 42,
            ..Default::default()
        };
        let why = "a walk is in progress";
        let r = planner_reply(&cmd, "walk", Some(&why), 7);
        assert_eq!((r.cmd_id, r.accepted, r.reason.as_str()), (42, false, why));
        let r = planner_reply(&cmd, "walk", None, 7);
        assert!(r.accepted && r.reason.is_empty() && r.node == "planner");
    }
}
