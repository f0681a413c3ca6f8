//! `draco bringup check SCRIPT` (docs/bringup.md, "Checking a script"): before anything moves,
//! prove that every step can be reached in its order, that the joint test covers every
//! actuator of the bus, and that every motion and gain the script asks for lies inside the
//! safety gate's limits.

use super::script::{Script, StepKind};
use hw_bridge::safety::SafetyConfig;

/// One thing wrong with a script.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The step (or `script`).
    pub step: String,
    /// What is wrong, and what to do.
    pub problem: String,
}

/// The result of a check.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    /// The actuators the joint test moves, in order.
    pub covered: Vec<String>,
    /// What is wrong (empty: the script may run).
    pub findings: Vec<Finding>,
}

impl CheckReport {
    /// Whether the script may run.
    pub fn ok(&self) -> bool {
        self.findings.is_empty()
    }
}

fn fraction_ok(x: f64) -> bool {
    x > 0.0 && x <= 1.0
}

/// What the steps so far have established.
#[derive(Default)]
struct Progress {
    /// A step has run cycles (the bus is in OP).
    cycled: bool,
    estop: bool,
    sensors: bool,
    armed: bool,
    covered: Vec<String>,
}

const GAINS: &str = "stiffness and damping are fractions of the gate's bounds, in (0, 1]";

/// Step `kind`'s own conditions, given what the steps before it established.
fn check_step(
    kind: &StepKind,
    p: &mut Progress,
    gate: &SafetyConfig,
    actuators: &[String],
    find: &mut dyn FnMut(String),
) {
    if kind.before_op() && p.cycled {
        find(format!(
            "{} reads the bus in PRE-OP: put it before every step that runs cycles",
            kind.name()
        ));
    }
    p.cycled |= !kind.before_op();
    if !kind.keeps_outputs_off() && !p.estop && !matches!(kind, StepKind::EstopProof(_)) {
        find(
            "only identity, parameters and bus_health (outputs off) may come before the e-stop \
             proof (estop_proof)"
                .into(),
        );
    }
    match kind {
        StepKind::Identity(_) | StepKind::Parameters(_) => {}
        StepKind::BusHealth(b) => {
            if b.duration_s <= 0.0 {
                find("duration_s must be > 0".into());
            }
        }
        StepKind::EstopProof(_) => p.estop = true,
        StepKind::SensorsAtRest(r) => {
            p.sensors = true;
            if r.window_s <= 0.0 || r.settle_s < 0.0 {
                find("settle_s must be >= 0 and window_s > 0".into());
            }
        }
        StepKind::Calibration(_) => {
            if !p.sensors {
                find(
                    "the calibration compares what the sensors at rest found: put it after them"
                        .into(),
                );
            }
        }
        StepKind::Arming(a) => {
            if !(p.estop && p.sensors) {
                find("arming needs the e-stop proof and the sensors at rest before it".into());
            }
            if !fraction_ok(a.stiffness) || !fraction_ok(a.damping) {
                find(GAINS.into());
            }
            p.armed = true;
        }
        StepKind::JointTest(j) => {
            if !fraction_ok(j.stiffness) || !fraction_ok(j.damping) {
                find(GAINS.into());
            }
            motion_inside_gate(j.amplitude, j.period_s, gate, actuators, find);
            p.covered = actuators.to_vec();
        }
        StepKind::GravityHold(_) => {}
        StepKind::LowerAndStand(l) => {
            let times = [l.initialize_s, l.stand_s, l.release_s, l.balance_s];
            if l.lower_speed_mps <= 0.0 || l.lower_max_m <= 0.0 || times.iter().any(|t| *t < 0.0) {
                find("lower_speed_mps and lower_max_m must be > 0, the times >= 0".into());
            }
        }
    }
    if kind.moves() && !p.armed {
        find(format!(
            "{} moves the robot: put an arming step before it",
            kind.name()
        ));
    }
}

/// Checks `script` against the gate `gate` of the bus whose actuators are `actuators` (ring
/// order, the gate's order).
pub fn check(script: &Script, gate: &SafetyConfig, actuators: &[String]) -> CheckReport {
    let mut findings = Vec::new();
    let mut p = Progress::default();
    for (i, s) in script.step.iter().enumerate() {
        let mut find = |problem: String| {
            findings.push(Finding {
                step: s.name.clone(),
                problem,
            })
        };
        if script.step[..i].iter().any(|t| t.name == s.name) {
            find("a second step of this name; names must be unique".into());
        }
        check_step(&s.kind, &mut p, gate, actuators, &mut find);
    }
    if p.covered.is_empty() {
        findings.push(Finding {
            step: "script".into(),
            problem: format!(
                "no joint_test step: none of the {} actuators is tested",
                actuators.len()
            ),
        });
    }
    CheckReport {
        covered: p.covered,
        findings,
    }
}

/// The joint test's excursion `A (1 - cos 2πt/T) / 2` from any posture inside each actuator's
/// range and velocity limit: `2A` at most half the range (so one side always has room for
/// `A`), its peak rate `π A / T` at most half the velocity limit.
fn motion_inside_gate(
    amplitude: f64,
    period: f64,
    gate: &SafetyConfig,
    actuators: &[String],
    find: &mut dyn FnMut(String),
) {
    if amplitude <= 0.0 || period <= 0.0 {
        find("amplitude and period_s must be > 0".into());
        return;
    }
    let peak_rate = std::f64::consts::PI * amplitude / period;
    for (name, l) in actuators.iter().zip(&gate.limits) {
        if 2.0 * amplitude > 0.5 * (l.upper - l.lower) {
            find(format!(
                "{name}: a {amplitude} rad amplitude spans more than half its range [{}, {}]",
                l.lower, l.upper
            ));
        }
        if peak_rate > 0.5 * l.velocity {
            find(format!(
                "{name}: the motion's peak rate {peak_rate:.3} rad/s exceeds half its limit {}",
                l.velocity
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hw_bridge::safety::GainLimits;

    fn gate() -> SafetyConfig {
        SafetyConfig {
            watchdog_s: 0.005,
            gain_ramp_s: 1.0,
            damping_kd: 2.0,
            estop_off_after_s: 2.0,
            limits: vec![
                model::JointLimits {
                    lower: -1.0,
                    upper: 1.0,
                    effort: 10.0,
                    velocity: 5.0,
                };
                2
            ],
            gains: vec![
                GainLimits {
                    kp_max: 200.0,
                    kd_max: 10.0
                };
                2
            ],
        }
    }

    fn names() -> Vec<String> {
        vec!["A".into(), "B".into()]
    }

    const ESTOP: &str =
        "[[step]]\nname = \"estop\"\nkind = \"estop_proof\"\nlatency_cycles_max = 0\n";
    const SENSORS: &str = "[[step]]\nname = \"sensors\"\nkind = \"sensors_at_rest\"\nsettle_s = 0.5\nwindow_s = 1.0\ngravity_tol = 0.1\ngravity_direction_tol = 0.05\ngyro_bias_max = 0.01\nimu_fresh_min = 0.9\nfoot_offset_max = 20.0\n";
    const ARMING: &str = "[[step]]\nname = \"arming\"\nkind = \"arming\"\nstiffness = 0.1\ndamping = 0.02\nhold_s = 1.0\nqd_max = 0.05\nfirst_command_err_max = 1e-9\n";

    fn joints(amplitude: f64) -> String {
        format!("[[step]]\nname = \"joints\"\nkind = \"joint_test\"\namplitude = {amplitude}\nperiod_s = 2.0\nstiffness = 0.2\ndamping = 0.02\npolarity_min = 0.9\nrange_min = 0.7\ntracking_rms_max = 0.3\ntorque_residual_max_nm = 1.0\ntemperature_max_c = 70.0\n")
    }

    fn problems(text: &str) -> Vec<String> {
        let s = Script::parse(text).unwrap();
        let r = check(&s, &gate(), &names());
        r.findings
            .into_iter()
            .map(|f| format!("{}: {}", f.step, f.problem))
            .collect()
    }

    #[test]
    fn a_script_in_order_and_inside_the_gate_passes() {
        let text = format!("{ESTOP}{SENSORS}{ARMING}{}", joints(0.1));
        assert_eq!(problems(&text), Vec::<String>::new());
        let s = Script::parse(&text).unwrap();
        assert_eq!(check(&s, &gate(), &names()).covered, names());
    }

    const IDENTITY: &str =
        "[[step]]\nname = \"identity\"\nkind = \"identity\"\nmanifest = \"manifest.toml\"\n";
    const BUS: &str = "[[step]]\nname = \"bus\"\nkind = \"bus_health\"\nduration_s = 2.0\nround_trip_p50_max_ms = 1.0\n";

    #[test]
    fn the_bus_is_checked_in_pre_op_then_with_the_outputs_off_before_the_estop_proof() {
        let tail = format!("{SENSORS}{ARMING}{}", joints(0.1));
        let ok = format!("{IDENTITY}{BUS}{ESTOP}{tail}");
        assert_eq!(problems(&ok), Vec::<String>::new());
        // the identity after cycles have run: the bus is no longer in PRE-OP
        let p = problems(&format!("{BUS}{IDENTITY}{ESTOP}{tail}"));
        assert!(
            p.iter()
                .any(|x| x.starts_with("identity: identity reads the bus in PRE-OP")),
            "{p:?}"
        );
        // the sensors (outputs off, but not a bus step) before the e-stop proof
        let p = problems(&format!(
            "{IDENTITY}{SENSORS}{ESTOP}{ARMING}{}",
            joints(0.1)
        ));
        assert!(
            p.iter().any(|x| x.starts_with("sensors: only identity")),
            "{p:?}"
        );
    }

    #[test]
    fn order_coverage_and_the_gate_are_each_enforced() {
        // the joint test before any arming, and no e-stop proof first
        let p = problems(&format!("{SENSORS}{}", joints(0.1)));
        assert!(
            p.iter()
                .any(|x| x.contains("may come before the e-stop proof")),
            "{p:?}"
        );
        assert!(
            p.iter().any(|x| x.contains("put an arming step before it")),
            "{p:?}"
        );
        // no joint test: nothing covers the actuators
        let p = problems(&format!("{ESTOP}{SENSORS}{ARMING}"));
        assert!(
            p.iter().any(|x| x.contains("none of the 2 actuators")),
            "{p:?}"
        );
        // an excursion wider than half the range, and a gain fraction above the bound
        let p = problems(&format!("{ESTOP}{SENSORS}{ARMING}{}", joints(0.6)));
        assert!(
            p.iter().any(|x| x.contains("A: a 0.6 rad amplitude")),
            "{p:?}"
        );
        let stiff = ARMING.replace("stiffness = 0.1", "stiffness = 1.2");
        let p = problems(&format!("{ESTOP}{SENSORS}{stiff}{}", joints(0.1)));
        assert!(
            p.iter()
                .any(|x| x.contains("fractions of the gate's bounds")),
            "{p:?}"
        );
    }
}
