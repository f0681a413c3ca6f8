//! Runs our lcm-gen (crate `lcmgen`) over every `.lcm` file under `lcm/` and writes the Rust
//! types to `$OUT_DIR/types.rs`.

use std::path::{Path, PathBuf};

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("read lcm dir")
        .flatten()
        .map(|e| e.path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            collect(&p, out);
        } else if p.extension().is_some_and(|e| e == "lcm") {
            out.push(p);
        }
    }
}

fn main() {
    let root =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("CARGO_MANIFEST_DIR")).join("lcm");
    println!("cargo:rerun-if-changed={}", root.display());
    let mut files = Vec::new();
    collect(&root, &mut files);
    let mut sources = Vec::new();
    for f in &files {
        println!("cargo:rerun-if-changed={}", f.display());
        let text = std::fs::read_to_string(f).expect("read .lcm");
        sources.push((f.display().to_string(), text));
    }
    let schema = match lcmgen::load(&sources) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("lcm-gen error: {e}");
            std::process::exit(1);
        }
    };
    let mut code = lcmgen::emit::emit_rust(&schema);
    code.push_str("/// The `.lcm` sources (path under `lcmtypes/lcm/`, text), for tools such as `draco spy`\n");
    code.push_str("/// that run lcm-gen for other languages.\n");
    code.push_str("pub const LCM_SOURCES: &[(&str, &str)] = &[\n");
    for f in &files {
        let rel = f.strip_prefix(&root).unwrap().display().to_string();
        code.push_str(&format!(
            "    ({rel:?}, include_str!({:?})),\n",
            f.display().to_string()
        ));
    }
    code.push_str("];\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("types.rs");
    std::fs::write(out, code).expect("write types.rs");
}
