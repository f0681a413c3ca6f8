//! `draco spy`: lcm-spy with the project's types. Builds (once, cached by the hash of the
//! `.lcm` sources) a jar with `lcm-gen -j`, `javac` and `jar`, then starts `lcm.spy.Spy` with
//! `java` directly (Debian's `lcm-spy` wrapper passes `-Xincgc`, which Java 17 rejects).

use anyhow::{ensure, Context};
use lcmtypes::{ALL_TYPES, LCM_SOURCES};
use std::path::{Path, PathBuf};
use std::process::Command;

const LCM_JAR: &str = "/usr/share/java/lcm.jar";
const JCHART_JAR: &str = "/usr/share/java/jchart2d.jar";

/// Our headless check: asks lcm-spy's own type database (`lcm.spy.LCMTypeDatabase`, what Spy
/// uses to name messages) for the class of each fingerprint given.
const CHECK_JAVA: &str = r#"
public class DracoSpyCheck {
    public static void main(String[] args) {
        lcm.spy.LCMTypeDatabase db = new lcm.spy.LCMTypeDatabase();
        int missing = 0;
        for (String s : args) {
            Class<?> c = db.getClassByFingerprint(Long.parseUnsignedLong(s, 16));
            System.out.println(s + " " + (c == null ? "MISSING" : c.getName()));
            if (c == null) missing++;
        }
        System.exit(missing == 0 ? 0 : 1);
    }
}
"#;

#[derive(clap::Args)]
pub struct SpyArgs {
    /// Do not start the GUI: prove the jar holds a class for every project fingerprint.
    #[arg(long)]
    check: bool,
    #[arg(long)]
    lcm_url: Option<String>,
    /// Rebuild the jar even if cached.
    #[arg(long)]
    rebuild: bool,
}

fn sources_hash() -> u64 {
    // FNV-1a over paths and texts.
    let mut h: u64 = 0xcbf29ce484222325;
    for (p, t) in LCM_SOURCES {
        for b in p.bytes().chain(t.bytes()).chain(CHECK_JAVA.bytes()) {
            h = (h ^ b as u64).wrapping_mul(0x100000001b3);
        }
    }
    h
}

fn cache_dir() -> PathBuf {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("draco")
        .join("spy")
        .join(format!("{:016x}", sources_hash()))
}

fn run_ok(c: &mut Command) -> anyhow::Result<()> {
    let prog = c.get_program().to_string_lossy().into_owned();
    let out = c.output().with_context(|| format!("cannot run {prog}"))?;
    ensure!(
        out.status.success(),
        "{prog} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(())
}

/// Build the types jar if it is not cached; returns its path.
pub fn types_jar(rebuild: bool) -> anyhow::Result<PathBuf> {
    let dir = cache_dir();
    let jar = dir.join("draco_types.jar");
    if jar.exists() && !rebuild {
        return Ok(jar);
    }
    ensure!(
        Path::new(LCM_JAR).exists(),
        "{LCM_JAR} missing: apt-get install liblcm-java"
    );
    let _ = std::fs::remove_dir_all(&dir);
    let (src, java, classes) = (dir.join("lcm"), dir.join("java"), dir.join("classes"));
    for d in [&src, &java, &classes] {
        std::fs::create_dir_all(d)?;
    }
    let mut files = Vec::new();
    for (p, t) in LCM_SOURCES.iter().filter(|(p, _)| p.starts_with("draco/")) {
        let f = src.join(p.replace('/', "__"));
        std::fs::write(&f, t)?;
        files.push(f);
    }
    run_ok(
        Command::new("lcm-gen")
            .arg("-j")
            .arg("--jpath")
            .arg(&java)
            .args(&files),
    )?;
    std::fs::write(java.join("DracoSpyCheck.java"), CHECK_JAVA)?;
    let mut javas = Vec::new();
    collect_java(&java, &mut javas)?;
    run_ok(
        Command::new("javac")
            .args(["-nowarn", "-cp", LCM_JAR, "-d"])
            .arg(&classes)
            .args(&javas),
    )?;
    let tmp = dir.join("draco_types.jar.tmp");
    run_ok(
        Command::new("jar")
            .arg("cf")
            .arg(&tmp)
            .arg("-C")
            .arg(&classes)
            .arg("."),
    )?;
    std::fs::rename(&tmp, &jar)?;
    Ok(jar)
}

fn collect_java(d: &Path, out: &mut Vec<PathBuf>) -> anyhow::Result<()> {
    for e in std::fs::read_dir(d)? {
        let p = e?.path();
        if p.is_dir() {
            collect_java(&p, out)?;
        } else if p.extension().is_some_and(|x| x == "java") {
            out.push(p);
        }
    }
    Ok(())
}

pub fn run(a: SpyArgs) -> anyhow::Result<()> {
    let jar = types_jar(a.rebuild)?;
    let cp = format!("{LCM_JAR}:{JCHART_JAR}:{}", jar.display());
    if a.check {
        let types: Vec<_> = ALL_TYPES
            .iter()
            .filter(|t| t.name.starts_with("draco."))
            .collect();
        let fps: Vec<String> = types
            .iter()
            .map(|t| format!("{:016x}", t.fingerprint))
            .collect();
        let out = Command::new("java")
            .args(["-Djava.awt.headless=true", "-cp", &cp, "DracoSpyCheck"])
            .args(&fps)
            .output()?;
        let text = String::from_utf8_lossy(&out.stdout);
        // LCMTypeDatabase prints its own summary first; keep our "fingerprint class" lines.
        let found: std::collections::HashMap<&str, &str> =
            text.lines().filter_map(|l| l.split_once(' ')).collect();
        let mut ok = 0;
        for (t, fp) in types.iter().zip(&fps) {
            let class = found.get(fp.as_str()).copied().unwrap_or("MISSING");
            println!("{:<24} 0x{:016x}  {class}", t.name, t.fingerprint);
            ok += (class == t.name) as usize;
        }
        ensure!(
            out.status.success() && ok == types.len(),
            "lcm-spy's type database lacks {} of {} types ({})",
            types.len() - ok,
            types.len(),
            String::from_utf8_lossy(&out.stderr)
        );
        println!(
            "spy check: {ok} of {} fingerprints resolve to their class in {}",
            types.len(),
            jar.display()
        );
        return Ok(());
    }
    ensure!(
        Path::new(JCHART_JAR).exists(),
        "{JCHART_JAR} missing: apt-get install libjchart2d-java"
    );
    let url = a
        .lcm_url
        .or_else(|| std::env::var("LCM_DEFAULT_URL").ok())
        .unwrap_or_else(|| lcm::DEFAULT_URL.into());
    let st = Command::new("java")
        .args([
            "-Djava.net.preferIPv4Stack=true",
            "-cp",
            &cp,
            "lcm.spy.Spy",
            &format!("--lcm-url={url}"),
        ])
        .status()
        .context("java not found (apt-get install default-jre)")?;
    ensure!(st.success(), "lcm-spy exited with {st}");
    Ok(())
}
