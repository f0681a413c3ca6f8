//! `draco log record|play|info`: wrappers of lcm-logger / lcm-logplayer and a log summary.

use anyhow::Context;
use lcm::log::{LogReader, LogWriter};
use lcmtypes::{channels::type_of_channel, type_by_fingerprint, type_by_name};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(clap::Subcommand)]
pub enum LogCmd {
    /// Record the bus with lcm-logger.
    Record {
        file: PathBuf,
        /// Channel regex.
        #[arg(short = 'c', long, default_value = ".*")]
        channel: String,
        #[arg(long)]
        lcm_url: Option<String>,
        /// Overwrite FILE.
        #[arg(short, long)]
        force: bool,
    },
    /// Play a log back with lcm-logplayer.
    Play {
        file: PathBuf,
        #[arg(short, long, default_value_t = 1.0)]
        speed: f64,
        /// Channel regex to play.
        #[arg(short = 'e', long)]
        regexp: Option<String>,
        #[arg(long)]
        lcm_url: Option<String>,
    },
    /// Write a synthetic log: every project channel at its nominal rate, filled with the
    /// deterministic samples of its type (a stand-in until the simulator records real runs).
    Demo {
        file: PathBuf,
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
    },
    /// Convert a log to a rerun .rrd: the same entities and rows the live viz node writes
    /// for the same messages.
    ToRrd {
        input: PathBuf,
        output: PathBuf,
        /// Rate of the 3-D scene in robot time [Hz] (as `draco node viz --rate`).
        #[arg(long, default_value_t = 60.0)]
        rate: f64,
        /// Only the events from this many seconds after the log's first event.
        #[arg(long, default_value_t = 0.0)]
        from: f64,
        /// Only the events up to this many seconds after the log's first event.
        #[arg(long)]
        to: Option<f64>,
    },
    /// Per-channel message counts, rates, types and decode failures.
    Info {
        file: PathBuf,
        #[arg(long)]
        json: bool,
    },
}

fn url(u: &Option<String>) -> String {
    u.clone()
        .or_else(|| std::env::var("LCM_DEFAULT_URL").ok())
        .unwrap_or_else(|| lcm::DEFAULT_URL.to_string())
}

fn exec(c: &mut Command) -> anyhow::Result<()> {
    let prog = c.get_program().to_string_lossy().into_owned();
    let st = c
        .status()
        .with_context(|| format!("{prog} not found: install liblcm-bin"))?;
    anyhow::ensure!(st.success(), "{prog} exited with {st}");
    Ok(())
}

pub fn run(c: LogCmd) -> anyhow::Result<()> {
    match c {
        LogCmd::Record {
            file,
            channel,
            lcm_url,
            force,
        } => {
            let mut cmd = Command::new("lcm-logger");
            cmd.arg(format!("--lcm-url={}", url(&lcm_url)))
                .arg(format!("--channel={channel}"));
            if force {
                cmd.arg("--force");
            }
            exec(cmd.arg(file))
        }
        LogCmd::Play {
            file,
            speed,
            regexp,
            lcm_url,
        } => {
            let mut cmd = Command::new("lcm-logplayer");
            cmd.arg(format!("--lcm-url={}", url(&lcm_url)))
                .arg(format!("--speed={speed}"));
            if let Some(r) = regexp {
                cmd.arg(format!("--regexp={r}"));
            }
            exec(cmd.arg(file))
        }
        LogCmd::Info { file, json } => info(file, json),
        LogCmd::ToRrd {
            input,
            output,
            rate,
            from,
            to,
        } => lcmlog_to_rrd(&input, &output, rate, (from, to.unwrap_or(f64::INFINITY))),
        LogCmd::Demo { file, seconds } => demo(file, seconds),
    }
}

#[derive(Default)]
struct ChannelStats {
    count: u64,
    bytes: u64,
    first: i64,
    last: i64,
    decode_failures: u64,
    types: BTreeMap<String, u64>,
}

/// The clock a log's events are stamped with, told by DRACO_SENSORS: stamps a constant offset
/// from the samples' own time are the simulation's clock (a simulated run, `draco sim`);
/// anything else is when a logger received them.
#[derive(Default)]
struct ClockEvidence {
    /// Smallest and largest `timestamp - utime` over the sensor samples (µs).
    offsets: Option<(i64, i64)>,
}

impl ClockEvidence {
    fn add(&mut self, ev: &lcm::log::LogEvent) {
        use lcmtypes::Message;
        if ev.channel != lcmtypes::channels::SENSORS {
            return;
        }
        if let Ok(s) = lcmtypes::draco::sensors_t::decode(&ev.data) {
            let d = ev.timestamp - s.utime;
            let (lo, hi) = self.offsets.get_or_insert((d, d));
            (*lo, *hi) = ((*lo).min(d), (*hi).max(d));
        }
    }

    fn clock(&self) -> &'static str {
        match self.offsets {
            None => "unknown (no DRACO_SENSORS)",
            Some((lo, hi)) if hi - lo <= 1 => "simulated",
            Some(_) => "received",
        }
    }
}

/// Summarise a log: each message is decoded as the type its channel carries (or, on other
/// channels, the type its fingerprint names); failures are counted, not fatal. Says which
/// clock stamps its events.
pub fn info(file: PathBuf, json: bool) -> anyhow::Result<()> {
    let reader = LogReader::open(&file).with_context(|| format!("open {}", file.display()))?;
    let mut stats: BTreeMap<String, ChannelStats> = BTreeMap::new();
    let mut clock = ClockEvidence::default();
    for ev in reader {
        clock.add(&ev);
        let s = stats.entry(ev.channel.clone()).or_default();
        if s.count == 0 {
            s.first = ev.timestamp;
        }
        s.count += 1;
        s.bytes += ev.data.len() as u64;
        s.last = ev.timestamp;
        let fp = ev
            .data
            .get(..8)
            .map(|b| u64::from_be_bytes(b.try_into().unwrap()));
        let t = type_of_channel(&ev.channel)
            .and_then(type_by_name)
            .or_else(|| fp.and_then(type_by_fingerprint));
        match t {
            Some(t) => match (t.decode_json)(&ev.data) {
                Ok(_) => *s.types.entry(t.name.to_string()).or_default() += 1,
                Err(_) => s.decode_failures += 1,
            },
            None => {
                *s.types
                    .entry(format!("?? {:016x}", fp.unwrap_or(0)))
                    .or_default() += 1
            }
        }
    }
    let rate = |s: &ChannelStats| {
        if s.count > 1 && s.last > s.first {
            (s.count - 1) as f64 / ((s.last - s.first) as f64 * 1e-6)
        } else {
            0.0
        }
    };
    if json {
        let mut m = serde_json::Map::new();
        for (c, s) in &stats {
            m.insert(
                c.clone(),
                serde_json::json!({
                    "count": s.count, "bytes": s.bytes, "rate_hz": rate(s),
                    "duration_s": (s.last - s.first) as f64 * 1e-6,
                    "decode_failures": s.decode_failures, "types": s.types,
                }),
            );
        }
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"file": file, "clock": clock.clock(), "channels": m})
            )?
        );
    } else {
        println!("{}", file.display());
        println!("clock: {}", clock.clock());
        println!(
            "{:<24} {:>9} {:>10} {:>8} {:>8}  types",
            "channel", "count", "rate [Hz]", "bytes", "failed"
        );
        for (c, s) in &stats {
            let types: Vec<_> = s.types.keys().cloned().collect();
            println!(
                "{c:<24} {:>9} {:>10.1} {:>8} {:>8}  {}",
                s.count,
                rate(s),
                s.bytes,
                s.decode_failures,
                types.join(", ")
            );
        }
    }
    Ok(())
}

/// Nominal period of a channel [µs] from its rate text ("1 kHz", "10 Hz"); on-demand
/// channels get one message a second.
fn period_us(rate: &str) -> i64 {
    match rate {
        "1 kHz" => 1_000,
        "10 Hz" => 100_000,
        _ => 1_000_000,
    }
}

fn demo(file: PathBuf, seconds: f64) -> anyhow::Result<()> {
    let mut w = LogWriter::create(&file)?;
    let t0: i64 = 1_765_000_000_000_000;
    let end = (seconds * 1e6) as i64;
    let mut n = 0u64;
    for t in (0..end).step_by(1000) {
        for c in lcmtypes::channels::CHANNELS {
            if t % period_us(c.rate) == 0 {
                let ty = type_by_name(c.type_name).expect("channel types exist");
                w.write(t0 + t, c.name, &(ty.sample_bytes)(n))?;
                n += 1;
            }
        }
    }
    println!("wrote {n} messages over {seconds} s to {}", file.display());
    Ok(())
}

/// `draco log to-rrd` (and `draco bringup run --rrd`): every event of `input` through [`viz::Logger`] into `output`, with a
/// progress bar when stderr is a terminal. `window` (s after the first event) selects a part.
pub fn lcmlog_to_rrd(
    input: &Path,
    output: &Path,
    rate: f64,
    window: (f64, f64),
) -> anyhow::Result<()> {
    use std::io::Write;
    let size = std::fs::metadata(input)
        .with_context(|| format!("{}", input.display()))?
        .len()
        .max(1);
    let reader = LogReader::open(input).map_err(|e| anyhow::anyhow!("{}: {e}", input.display()))?;
    let opts = crate::cli::node::VizSinkArgs {
        save: Some(output.to_path_buf()),
        connect: None,
        spawn: false,
        rate,
    };
    let rec = opts.sink()?.open()?;
    let mut logger = viz::Logger::new(rec, opts.options()?)?;
    let (mut done, mut shown) = (0u64, u64::MAX);
    let mut err = std::io::stderr();
    let tty = std::io::IsTerminal::is_terminal(&err);
    let mut first = None;
    for ev in reader {
        let t = (ev.timestamp - *first.get_or_insert(ev.timestamp)) as f64 * 1e-6;
        if t > window.1 {
            break;
        }
        if t >= window.0 {
            logger.handle(&ev.channel, &ev.data)?;
        }
        // an event on disk: 28 header bytes, the channel, the data
        done += 28 + ev.channel.len() as u64 + ev.data.len() as u64;
        let pct = (100 * done / size).min(100);
        if tty && pct != shown {
            shown = pct;
            let bar = "#".repeat(pct as usize / 2);
            let _ = write!(
                err,
                "\r[{bar:<50}] {pct:3}% {} messages",
                logger.stats().received()
            );
        }
    }
    logger.flush()?;
    let s = logger.stats();
    if tty {
        let _ = writeln!(err);
    }
    eprintln!(
        "wrote {}: {} messages, {} decode failures, {} on channels not drawn",
        output.display(),
        s.received(),
        s.decode_failures,
        s.ignored
    );
    Ok(())
}
