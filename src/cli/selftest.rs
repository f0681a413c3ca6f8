//! Bus self-tests for the end-to-end tests: a publisher of every project type's samples, and
//! a subscriber that checks each arrives unaltered and in order.

use lcm::Lcm;
use lcmtypes::ALL_TYPES;
use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};

#[derive(clap::Subcommand)]
pub enum SelftestCmd {
    /// Publish COUNT samples (seeds 0..COUNT) of every draco type on TEST_<type>.
    BusPub {
        #[arg(long, default_value_t = 10_000)]
        count: u64,
        /// Messages per second over all channels.
        #[arg(long, default_value_t = 20_000.0)]
        rate: f64,
        #[arg(long)]
        lcm_url: Option<String>,
    },
    /// For DURATION s, floods the stack's stamped channels (DRACO_SENSORS, DRACO_STATE,
    /// DRACO_COMMAND) with well-formed messages no node may act on, RATE of each kind per
    /// channel per second: an all-0xff body (seq −1, NaN values), a replay of the message seen
    /// 50 before, a copy 1,000 seq ahead and a copy of the next seq whose time goes back 1 s.
    BusFlood {
        #[arg(long, default_value_t = 100.0)]
        rate: f64,
        #[arg(long, default_value_t = 10.0)]
        duration_s: f64,
        #[arg(long)]
        lcm_url: Option<String>,
    },
    /// Receive COUNT samples of every type and compare each with the expected bytes.
    BusSub {
        #[arg(long, default_value_t = 10_000)]
        count: u64,
        #[arg(long, default_value_t = 120.0)]
        timeout_s: f64,
        #[arg(long)]
        lcm_url: Option<String>,
    },
}

fn project_types() -> Vec<&'static lcmtypes::TypeInfo> {
    ALL_TYPES
        .iter()
        .filter(|t| t.name.starts_with("draco."))
        .collect()
}

fn channel(t: &lcmtypes::TypeInfo) -> String {
    format!(
        "TEST_{}",
        t.name.trim_start_matches("draco.").to_uppercase()
    )
}

/// Runs `draco selftest`.
pub fn run(c: SelftestCmd) -> anyhow::Result<()> {
    match c {
        SelftestCmd::BusFlood {
            rate,
            duration_s,
            lcm_url,
        } => super::flood::run(lcm_url.as_deref(), rate, duration_s),
        SelftestCmd::BusPub {
            count,
            rate,
            lcm_url,
        } => bus_pub(lcm_url.as_deref(), count, rate),
        SelftestCmd::BusSub {
            count,
            timeout_s,
            lcm_url,
        } => bus_sub(lcm_url.as_deref(), count, timeout_s),
    }
}

/// `bus-pub`: `count` seeded samples of every project type, each on its own channel, paced at
/// `rate` messages per second.
fn bus_pub(url: Option<&str>, count: u64, rate: f64) -> anyhow::Result<()> {
    let mut lcm = Lcm::new(url)?;
    let types = project_types();
    let chans: Vec<String> = types.iter().map(|t| channel(t)).collect();
    let start = Instant::now();
    let mut sent = 0u64;
    for seed in 0..count {
        for (t, ch) in types.iter().zip(&chans) {
            lcm.publish_raw(ch, &(t.sample_bytes)(seed))?;
            sent += 1;
            let due = start + Duration::from_secs_f64(sent as f64 / rate);
            if let Some(d) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(d);
            }
        }
    }
    println!(
        "published {sent} messages in {:.2} s",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `bus-sub`: receives what `bus-pub` sends and checks that every message arrives, in order
/// and unaltered, within `timeout_s`.
fn bus_sub(url: Option<&str>, count: u64, timeout_s: f64) -> anyhow::Result<()> {
    let mut lcm = Lcm::new(url)?;
    let types = project_types();
    let next: Rc<RefCell<Vec<u64>>> = Rc::new(RefCell::new(vec![0; types.len()]));
    let bad: Rc<RefCell<Vec<String>>> = Rc::default();
    for (i, t) in types.iter().enumerate() {
        let (next, bad, t) = (next.clone(), bad.clone(), *t);
        lcm.subscribe_raw(&channel(t), 100_000, move |info, data| {
            let mut n = next.borrow_mut();
            let found = (n[i]..count).find(|&j| data == (t.sample_bytes)(j).as_slice());
            match found {
                Some(j) if j == n[i] => {}
                Some(j) => bad
                    .borrow_mut()
                    .push(format!("{}: messages {}..{} lost", info.channel, n[i], j)),
                None => bad.borrow_mut().push(format!(
                    "{}: the message after {} altered or out of order",
                    info.channel, n[i]
                )),
            }
            n[i] = found.map_or(n[i] + 1, |j| j + 1);
            true
        })?;
    }
    println!("READY");
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
    while next.borrow().iter().any(|&n| n < count) && Instant::now() < deadline {
        lcm.handle_timeout(100)?;
    }
    let n = next.borrow();
    for (t, k) in types.iter().zip(n.iter()) {
        println!("{} {k}", channel(t));
    }
    let bad = bad.borrow();
    anyhow::ensure!(
        bad.is_empty(),
        "{} losses or alterations, first: {}",
        bad.len(),
        bad[0]
    );
    anyhow::ensure!(n.iter().all(|&k| k == count), "messages lost");
    println!("OK {} messages", n.iter().sum::<u64>());
    Ok(())
}
