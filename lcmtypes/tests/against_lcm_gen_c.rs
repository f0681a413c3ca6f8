//! Oracle: the C code Debian's lcm-gen 1.3.1 generates. Fingerprints of every type must equal
//! `__T_get_hash()`, and the C decoder must read our encoding of random instances and
//! re-encode the same bytes.

mod common;
use common::*;
use lcmtypes::{exlcm, Message, ALL_TYPES};
use std::fmt::Write;
use std::process::{Command, Stdio};

/// Values published with the LCM reference (lcm-rerun-ethercrab.md A2, checked there against
/// lcm-gen -c and -j 1.3.1).
#[test]
fn golden_fingerprints_of_reference_types() {
    assert_eq!(exlcm::example_t::FINGERPRINT, 0x37553c5361f75516);
    assert_eq!(exlcm::example_list_t::FINGERPRINT, 0xd8c37c52f0f62dac);
    assert_eq!(exlcm::node_t::FINGERPRINT, 0x31fe946c75d6e4e7);
    assert_eq!(exlcm::pose_t::FINGERPRINT, 0xe483a5b8f3ef0412);
    assert_eq!(exlcm::robot_t::FINGERPRINT, 0x396ccc0c885a0a78);
    assert_eq!(exlcm::muldim_array_t::FINGERPRINT, 0x3c0248e7bd699f76);
    assert_eq!(exlcm::exampleconst_t::FINGERPRINT, 0x2468acf0);
}

/// The worked example of A1: 142 bytes, byte for byte.
#[test]
fn golden_bytes_of_robot_t() {
    let pose = |p: [f64; 3], o: [f64; 4]| exlcm::pose_t { pos: p, orient: o };
    let m = exlcm::robot_t {
        utime: 123456789,
        base: pose([0.5, -0.5, 1.0], [1.0, 0.0, 0.0, 0.0]),
        n: 1,
        links: vec![pose([1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 1.0])],
        name: "hi".into(),
        ok: true,
        raw: [0xab, 0xcd],
    };
    let b = m.encode().unwrap();
    assert_eq!(b.len(), 142);
    assert_eq!(&b[..8], &0x396ccc0c885a0a78u64.to_be_bytes());
    assert_eq!(&b[8..16], &123456789i64.to_be_bytes());
    assert_eq!(&b[72..76], &[0, 0, 0, 1]); // n, after fingerprint, utime and base
    assert_eq!(&b[132..139], &[0, 0, 0, 3, b'h', b'i', 0][..]);
    assert_eq!(&b[139..], &[1, 0xab, 0xcd]);
    assert_eq!(exlcm::robot_t::decode(&b).unwrap(), m);
}

fn c_ident(name: &str) -> String {
    name.replace('.', "_")
}

#[test]
fn fingerprints_and_bytes_equal_lcm_gen_c() {
    let dir = scratch("lcmgen-c");
    let d = dir.to_str().unwrap();
    lcm_gen(&["-c", "--c-cpath", d, "--c-hpath", d]);
    // A C program: for each input line "type hex", decode with the generated C decoder and
    // print "type fingerprint reencoded-hex".
    let mut c = String::from(
        "#include <stdio.h>\n#include <stdlib.h>\n#include <string.h>\n#include <inttypes.h>\n",
    );
    for t in ALL_TYPES {
        let _ = writeln!(c, "#include \"{}.h\"", c_ident(t.name));
    }
    c.push_str(
        "static int unhex(const char *s, uint8_t *out) { int n = 0; while (s[0] && s[1] && s[0] != '\\n') { \
         unsigned v; sscanf(s, \"%2x\", &v); out[n++] = (uint8_t)v; s += 2; } return n; }\n\
         int main(void) { static char line[1 << 22]; static uint8_t in[1 << 21], out[1 << 21];\n\
         while (fgets(line, sizeof line, stdin)) { char *sp = strchr(line, ' '); *sp = 0; int n = unhex(sp + 1, in);\n",
    );
    for t in ALL_TYPES {
        let id = c_ident(t.name);
        let _ = write!(
            c,
            "if (!strcmp(line, \"{n}\")) {{ {id} m; int r = {id}_decode(in, 0, n, &m); if (r < 0) {{ printf(\"{n} ERR\\n\"); continue; }}\n\
             int k = {id}_encode(out, 0, sizeof out, &m); printf(\"{n} %016\" PRIx64 \" \", (uint64_t)__{id}_get_hash());\n\
             for (int i = 0; i < k; i++) printf(\"%02x\", out[i]); printf(\"\\n\"); {id}_decode_cleanup(&m); continue; }}\n",
            n = t.name
        );
    }
    c.push_str("printf(\"UNKNOWN\\n\"); } return 0; }\n");
    std::fs::write(dir.join("main.c"), c).unwrap();
    let mut srcs: Vec<String> = ALL_TYPES
        .iter()
        .map(|t| format!("{d}/{}.c", c_ident(t.name)))
        .collect();
    srcs.push(format!("{d}/main.c"));
    let st = Command::new("gcc")
        .args(["-O1", "-I", d, "-o"])
        .arg(dir.join("oracle"))
        .args(&srcs)
        .arg("-llcm")
        .status()
        .unwrap();
    assert!(st.success(), "gcc failed");

    let mut input = String::new();
    let mut expected = Vec::new();
    for t in ALL_TYPES {
        for seed in 0..50u64 {
            let b = (t.sample_bytes)(seed);
            let _ = writeln!(input, "{} {}", t.name, hex(&b));
            expected.push((t.name, t.fingerprint, hex(&b)));
        }
    }
    let mut child = Command::new(dir.join("oracle"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || {
        use std::io::Write;
        let mut stdin = stdin;
        stdin.write_all(input.as_bytes()).unwrap();
    });
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), expected.len());
    for (line, (name, fp, hx)) in lines.iter().zip(&expected) {
        let f: Vec<&str> = line.split(' ').collect();
        assert_eq!(f[0], *name, "{line}");
        assert_eq!(f[1], format!("{fp:016x}"), "fingerprint of {name}");
        assert_eq!(f[2], hx, "C re-encoding of our {name} bytes differs");
    }
}
