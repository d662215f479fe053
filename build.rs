//! The build's identity, `CMSPRL_BUILD`: which source, compiler and flags made this binary, so a run
//! record can say which build produced its numbers (docs/results.md "Which build made a record").
//! Two builds with the same identity compute the same bits on the same machine; a run resumed by
//! another build reproduces under neither alone. The identity is a digest of what decides the
//! machine code: every file of `src/`, `Cargo.toml`, `Cargo.lock` and this script, the compiler's
//! version, the target, the profile's optimisation level and the target features and flags.
//! Not the git commit: a commit of results alone would change it without changing a bit.

use std::path::{Path, PathBuf};

/// FNV-1a, 64 bits: a fingerprint, not a checksum of a stored file (the crate's CRC-32 lives in the
/// library, which a build script cannot use).
struct Fnv(u64);

impl Fnv {
    fn add(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
        // A length ends each part, so ("ab", "c") and ("a", "bc") differ.
        for b in (bytes.len() as u64).to_le_bytes() {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files_under(&path, out);
        } else {
            out.push(path);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let mut files = vec![root.join("Cargo.toml"), root.join("Cargo.lock"), root.join("build.rs")];
    files_under(&root.join("src"), &mut files);
    files.sort();
    let mut digest = Fnv(0xcbf2_9ce4_8422_2325);
    for file in &files {
        // A file that is not there (a published crate has no Cargo.lock) is part of the identity too.
        let name = file.strip_prefix(&root).unwrap_or(file);
        digest.add(name.to_string_lossy().as_bytes());
        digest.add(&std::fs::read(file).unwrap_or_default());
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = std::process::Command::new(&rustc).arg("-vV").output().map(|o| o.stdout).unwrap_or_default();
    digest.add(&version);
    for var in ["TARGET", "PROFILE", "OPT_LEVEL", "CARGO_CFG_TARGET_FEATURE", "CARGO_ENCODED_RUSTFLAGS"] {
        digest.add(std::env::var(var).unwrap_or_default().as_bytes());
    }
    let package = std::env::var("CARGO_PKG_VERSION").unwrap_or_default();
    let profile = std::env::var("PROFILE").unwrap_or_default();
    println!("cargo:rustc-env=CMSPRL_BUILD={package}+{profile}.{:016x}", digest.0);
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.toml");
    println!("cargo:rerun-if-changed=Cargo.lock");
    println!("cargo:rerun-if-changed=build.rs");
}
