//! `draco types`: the message types, their fingerprints and channels; samples for outside
//! tools to check our bytes.

use anyhow::{bail, Context};
use lcmtypes::channels::channels_of;
use lcmtypes::{type_by_name, ALL_TYPES};

#[derive(clap::Args)]
pub struct TypesArgs {
    /// Print JSON (every type with fingerprint and channels).
    #[arg(long)]
    json: bool,
    /// Print the hex of the deterministic pseudo-random instance of TYPE (with --seed).
    #[arg(long, value_name = "TYPE")]
    sample: Option<String>,
    /// Seed of the sample.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Decode HEX as --decode-type and print its JSON view.
    #[arg(long, value_name = "HEX", requires = "decode_type")]
    decode: Option<String>,
    #[arg(long, value_name = "TYPE")]
    decode_type: Option<String>,
    /// Include the grammar-conformance types (exlcm, lcmtest).
    #[arg(long)]
    all: bool,
}

pub fn run(a: TypesArgs) -> anyhow::Result<()> {
    if let Some(name) = &a.sample {
        let t = type_by_name(name).with_context(|| format!("unknown type {name}"))?;
        let bytes = (t.sample_bytes)(a.seed);
        if a.json {
            println!(
                "{{\"type\":\"{}\",\"seed\":{},\"hex\":\"{}\",\"value\":{}}}",
                t.name,
                a.seed,
                super::hex(&bytes),
                (t.sample_json)(a.seed)
            );
        } else {
            println!("{}", super::hex(&bytes));
        }
        return Ok(());
    }
    if let (Some(h), Some(name)) = (&a.decode, &a.decode_type) {
        let t = type_by_name(name).with_context(|| format!("unknown type {name}"))?;
        match (t.decode_json)(&super::unhex(h)?) {
            Ok(j) => println!("{j}"),
            Err(e) => bail!("decode as {name}: {e}"),
        }
        return Ok(());
    }
    let list: Vec<_> = ALL_TYPES
        .iter()
        .filter(|t| a.all || t.name.starts_with("draco."))
        .collect();
    if a.json {
        let v: Vec<serde_json::Value> = list
            .iter()
            .map(|t| {
                serde_json::json!({
                    "name": t.name,
                    "fingerprint": format!("0x{:016x}", t.fingerprint),
                    "channels": channels_of(t.name).map(|c| c.name).collect::<Vec<_>>(),
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        for t in list {
            let ch: Vec<_> = channels_of(t.name).map(|c| c.name).collect();
            println!("{:<24} 0x{:016x}  {}", t.name, t.fingerprint, ch.join(", "));
        }
    }
    Ok(())
}
