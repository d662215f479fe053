//! URDF loader cost against the file's size: chains and balanced trees of 1k, 10k and 100k links
//! (each link a box with mass, each joint revolute with limits), parsed and checked by
//! `robot::parse_urdf`. Prints wall time, time per link and the text size: the loader is linear when
//! µs/link stays flat as the count grows tenfold.
//!
//! `cargo run --release --example bench_urdf [largest link count]`

use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

use cmsprl::robot::parse_urdf;

/// A robot of `n` links; link i's parent is `parent(i)`.
fn robot(n: usize, parent: impl Fn(usize) -> usize) -> String {
    let mut s = String::from("<robot name=\"big\">\n");
    for i in 0..n {
        let _ = writeln!(
            s,
            "<link name=\"l{i}\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" \
             iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial><collision><geometry><box size=\"0.1 0.1 0.1\"/>\
             </geometry></collision></link>"
        );
    }
    for i in 1..n {
        let _ = writeln!(
            s,
            "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/>\
             <origin xyz=\"0 0 0.1\"/><axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>",
            parent(i)
        );
    }
    s.push_str("</robot>\n");
    s
}

fn main() {
    let largest: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    println!("{:<8} {:>8} {:>10} {:>10} {:>10}", "shape", "links", "MiB", "s", "us/link");
    let mut n = 1_000;
    while n <= largest {
        for (shape, text) in [("chain", robot(n, |i| i - 1)), ("tree", robot(n, |i| (i - 1) / 2))] {
            let start = Instant::now();
            let description = parse_urdf(&text, Path::new("big.urdf")).expect("a valid generated robot");
            let seconds = start.elapsed().as_secs_f64();
            assert_eq!(description.links.len(), n);
            let mib = text.len() as f64 / (1024.0 * 1024.0);
            println!("{shape:<8} {n:>8} {mib:>10.2} {seconds:>10.3} {:>10.2}", seconds * 1e6 / n as f64);
        }
        n *= 10;
    }
}
