//! Links the system OpenBLAS, which provides the BLAS/LAPACK symbols of Clarabel's SDP cones.
//!
//! Building OpenBLAS from source (`clarabel/sdp-openblas`) needs a download; a distribution
//! package works offline. `./run setup` installs it (Debian: libopenblas-dev).

use std::path::Path;

fn main() {
    println!("cargo:rerun-if-env-changed=OPENBLAS_LIB_DIR");
    if let Ok(dir) = std::env::var("OPENBLAS_LIB_DIR") {
        println!("cargo:rustc-link-search=native={dir}");
    }
    let candidates = [
        "/usr/lib/x86_64-linux-gnu",
        "/usr/lib/aarch64-linux-gnu",
        "/usr/lib64",
        "/usr/lib",
        "/usr/local/lib",
    ];
    let found = candidates.iter().any(|d| {
        Path::new(d).join("libopenblas.so").exists() || Path::new(d).join("libopenblas.a").exists()
    });
    if !found && std::env::var("OPENBLAS_LIB_DIR").is_err() {
        println!(
            "cargo:warning=libopenblas not found; run `./run setup` (Debian: apt-get install libopenblas-dev), or set OPENBLAS_LIB_DIR"
        );
    }
    println!("cargo:rustc-link-lib=dylib=openblas");
}
