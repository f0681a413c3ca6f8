//! bindgen over Debian's liblcm 1.3.1 headers (`lcm.h`, `eventlog.h`); links `-llcm`
//! directly (pkg-config's `lcm.pc` needs glib's .pc files, which are not always present).

use std::path::PathBuf;

fn main() {
    println!("cargo:rustc-link-lib=lcm");
    println!("cargo:rerun-if-changed=wrapper.h");
    let bindings = bindgen::Builder::default()
        .header("wrapper.h")
        .allowlist_function("lcm_.*")
        .allowlist_type("lcm_.*")
        .allowlist_var("LCM_.*")
        .layout_tests(false)
        .generate()
        .expect("bindgen over /usr/include/lcm (install liblcm-dev and libclang-dev)");
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("bindings.rs");
    bindings.write_to_file(out).expect("write bindings");
}
