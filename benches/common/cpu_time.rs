//! A criterion measurement of the calling thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`),
//! for single-threaded benches on a shared machine: unlike wall time it does not count the
//! time the thread waits for a core while other processes run (it still includes kernel time
//! spent on the thread's behalf, e.g. in `read`, and the cache effects of neighbours).
//! [`ProcessCpuTime`] is the same for work spread over a thread pool: the CPU time of all the
//! process's threads (`CLOCK_PROCESS_CPUTIME_ID`).

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::Throughput;

/// Thread CPU time in nanoseconds.
pub struct ThreadCpuTime;

/// Process CPU time (all threads) in nanoseconds.
pub struct ProcessCpuTime;

fn clock_ns(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer; the clock id is a constant the kernel knows.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime({clock}) failed");
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The calling thread's CPU time in nanoseconds.
pub fn now_ns() -> u64 {
    clock_ns(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// The process's CPU time (all its threads) in nanoseconds.
pub fn process_ns() -> u64 {
    clock_ns(libc::CLOCK_PROCESS_CPUTIME_ID)
}

/// A criterion [`Measurement`] in nanoseconds of CPU time read by `$clock`.
macro_rules! cpu_measurement {
    ($name:ident, $clock:path) => {
        impl Measurement for $name {
            type Intermediate = u64;
            type Value = u64;
            fn start(&self) -> u64 {
                $clock()
            }
            fn end(&self, start: u64) -> u64 {
                $clock() - start
            }
            fn add(&self, a: &u64, b: &u64) -> u64 {
                a + b
            }
            fn zero(&self) -> u64 {
                0
            }
            fn to_f64(&self, v: &u64) -> f64 {
                *v as f64
            }
            fn formatter(&self) -> &dyn ValueFormatter {
                &CpuFormatter
            }
        }
    };
}

cpu_measurement!(ThreadCpuTime, now_ns);
cpu_measurement!(ProcessCpuTime, process_ns);

struct CpuFormatter;

impl ValueFormatter for CpuFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (div, unit) = if typical < 1e3 {
            (1.0, "ns cpu")
        } else if typical < 1e6 {
            (1e3, "µs cpu")
        } else if typical < 1e9 {
            (1e6, "ms cpu")
        } else {
            (1e9, "s cpu")
        };
        values.iter_mut().for_each(|v| *v /= div);
        unit
    }
    fn scale_throughputs(&self, _: f64, _: &Throughput, values: &mut [f64]) -> &'static str {
        self.scale_values(values.first().copied().unwrap_or(0.0), values)
    }
    fn scale_for_machines(&self, _: &mut [f64]) -> &'static str {
        "ns"
    }
}
