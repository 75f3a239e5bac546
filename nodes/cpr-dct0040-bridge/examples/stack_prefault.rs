//! What a cycle pays for stack pages that were never touched: in a fresh thread (2 MiB stack,
//! as the serial thread's), the first call of a function using 256 KiB of stack against the
//! second, with the minor page faults `getrusage(RUSAGE_THREAD)` counts for each. The serial
//! thread makes that first call at its start (`cycle.rs`, `prefault_stack`), so no cycle
//! pays it.
//!
//! ```sh
//! cargo run -p cpr-dct0040-bridge --example stack_prefault
//! ```

use std::time::Instant;

const BYTES: usize = 256 * 1024;

#[inline(never)]
fn touch() {
    let mut block = [0u8; BYTES];
    for byte in block.iter_mut().step_by(4096) {
        *byte = 1;
    }
    std::hint::black_box(&mut block);
}

fn minor_faults() -> i64 {
    // SAFETY: getrusage writes into the rusage it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_THREAD, &mut usage) };
    usage.ru_minflt
}

fn timed() -> (f64, i64) {
    let faults = minor_faults();
    let start = Instant::now();
    touch();
    let us = start.elapsed().as_secs_f64() * 1e6;
    (us, minor_faults() - faults)
}

fn main() {
    let runs = 20;
    let mut first = Vec::new();
    let mut second = Vec::new();
    for _ in 0..runs {
        let (a, b) = std::thread::Builder::new()
            .stack_size(2 * 1024 * 1024)
            .spawn(|| (timed(), timed()))
            .expect("thread")
            .join()
            .expect("join");
        first.push(a);
        second.push(b);
    }
    let median = |v: &mut Vec<(f64, i64)>| {
        v.sort_by(|x, y| x.0.total_cmp(&y.0));
        v[v.len() / 2]
    };
    let (f, s) = (median(&mut first), median(&mut second));
    println!(
        "256 KiB of new stack, median of {runs} threads: first touch {:.1} µs ({} minor faults), \
         again {:.1} µs ({} faults)",
        f.0, f.1, s.0, s.1
    );
}
