//! `draco`: the DRACO 3 control stack's command line — nodes, scenarios, bring-up scripts
//! and LCM tools.

use clap::{Parser, Subcommand};
use draco::cli;

/// DRACO 3 control stack.
#[derive(Parser)]
#[command(name = "draco", version, about)]
struct Args {
    /// The robot directory (docs/robot-directory.md); default: DRACO_ROBOT_DIR, then a
    /// `robots/` folder installed beside the binary, then the source tree.
    #[arg(long, global = true, value_name = "DIR")]
    robot_dir: Option<std::path::PathBuf>,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// List the LCM message types, or print a sample / decode bytes.
    Types(cli::types::TypesArgs),
    /// Record, play back and inspect .lcmlog files.
    #[command(subcommand)]
    Log(cli::log::LogCmd),
    /// Start lcm-spy with the project's types (or check the types jar with --check).
    Spy(cli::spy::SpyArgs),
    /// Rigid-body quantities of the robot model (eval, info).
    #[command(subcommand)]
    Model(cli::model::ModelCmd),
    /// Run one node of the stack (sim, estimator, ctrl).
    #[command(subcommand)]
    Node(cli::node::NodeCmd),
    /// Send a behaviour request (DRACO_USER_CMD) to a running stack.
    #[command(name = "cmd")]
    Request(cli::cmd::CmdArgs),
    /// Simulate a scenario with the whole stack and print its summary.
    Sim(Box<cli::sim::SimArgs>),
    /// EtherCAT bring-up: parameter files, bus scan with cycle timing, software bus.
    #[command(subcommand)]
    Hw(cli::hw::HwCmd),
    /// Scripted bring-up with a verdict at every step (check, run).
    #[command(subcommand)]
    Bringup(cli::bringup::BringupCmd),
    /// Performance figures (WBC tick latency against TSID).
    #[command(subcommand)]
    Bench(cli::bench::BenchCmd),
    /// Replay a recorded run through both estimators and score them against the truth.
    EstEval(cli::est_eval::EstEvalArgs),
    /// Feed a recorded log's inputs to one node and compare what it publishes with the log
    /// (exit 0: reproduced exactly, 1: outputs differ).
    Replay(cli::replay::ReplayArgs),
    /// Robustness campaigns: scenarios × plant perturbations × noise seeds, in shards
    /// (exit 1 when a cell failed).
    #[command(subcommand)]
    Campaign(cli::campaign::CampaignCmd),
    /// The hand-reach map (paper Fig. 7C): a closed-loop run per target of a grid (exit 1 when
    /// a run could not be judged).
    Reach(cli::reach::ReachArgs),
    /// Centroidal Inertia Isotropy study: DRACO 3 as built vs a collocated knee.
    Cii(cli::cii::CiiArgs),
    /// Bus self-tests used by the end-to-end tests (publisher and checking subscriber).
    #[command(subcommand, hide = true)]
    Selftest(cli::selftest::SelftestCmd),
}

/// The exit of a command with a verdict: 0 passed, 1 failed (the command said what), 2 the
/// command itself could not run.
fn verdict(r: anyhow::Result<bool>) -> anyhow::Result<()> {
    match r {
        Ok(true) => Ok(()),
        Ok(false) => std::process::exit(1),
        Err(e) => {
            eprintln!("draco: {e:#}");
            std::process::exit(2);
        }
    }
}

fn main() {
    // die quietly on a closed pipe (`draco model eval --json | head`), like other CLI tools
    unsafe {
        draco::c_signal(13, 0);
    }
    let args = Args::parse();
    draco::robot::set_flag(args.robot_dir);
    let r = match args.cmd {
        Cmd::Types(a) => cli::types::run(a),
        Cmd::Log(c) => cli::log::run(c),
        Cmd::Spy(a) => cli::spy::run(a),
        Cmd::Model(c) => cli::model::run(c),
        Cmd::Cii(a) => cli::cii::run(a),
        Cmd::Reach(a) => verdict(cli::reach::run(a)),
        Cmd::EstEval(a) => cli::est_eval::run(a),
        Cmd::Bench(c) => cli::bench::run(c),
        Cmd::Bringup(c) => verdict(cli::bringup::run(c)),
        Cmd::Hw(c) => cli::hw::run(c),
        Cmd::Node(c) => cli::node::run(c),
        Cmd::Sim(a) => verdict(cli::sim::run(*a)),
        Cmd::Request(a) => cli::cmd::run(a),
        Cmd::Selftest(c) => cli::selftest::run(c),
        Cmd::Replay(a) => verdict(cli::replay::run(a)),
        Cmd::Campaign(c) => verdict(cli::campaign::run(c)),
    };
    if let Err(e) = r {
        eprintln!("draco: {e:#}");
        std::process::exit(1);
    }
}
