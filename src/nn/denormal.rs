//! Flush-to-zero for the networks' arithmetic.
//!
//! A subnormal float (0 < |x| < 1.18·10⁻³⁸) costs an x86 core a microcode assist on every operation
//! that reads or yields one, about 25× the time of a normal one. Training makes them: Adam's moments
//! of a parameter whose gradient stays zero or tiny (a dead ReLU, a rarely active input) decay
//! geometrically through that range, and a Walker SAC run at 200k updates held 28 % of its Adam
//! moments there, which made the Adam steps a quarter of the update's time. Deep-learning libraries
//! answer this with the CPU's flush-to-zero (FTZ) and denormals-are-zero (DAZ) modes, which treat such
//! numbers as 0; their effect on learning is nil (they are 10³⁰ times smaller than any gradient that
//! moves a weight), and the results stay deterministic.
//!
//! The modes are a per-thread CPU setting, so [`FlushDenormals`] sets them for a scope and restores
//! them after (physics and user code outside the update keep IEEE behaviour), and [`join`] is
//! `rayon::join` with both halves flushed, so a result does not depend on which thread ran it. On
//! other architectures both are plain pass-throughs (ARM cores handle subnormals at full speed).

/// FTZ (bit 15) and DAZ (bit 6) of the x86 MXCSR register.
#[cfg(target_arch = "x86_64")]
const FTZ_DAZ: u32 = (1 << 15) | (1 << 6);

/// While alive, the current thread flushes subnormal inputs and results of f32/f64 arithmetic to
/// zero; dropping it restores the thread's previous mode (guards nest).
#[must_use = "the mode lasts only as long as the guard"]
pub struct FlushDenormals {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

impl FlushDenormals {
    pub fn new() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let saved = read_mxcsr();
            write_mxcsr(saved | FTZ_DAZ);
            Self { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Self {}
    }
}

impl Default for FlushDenormals {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for FlushDenormals {
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        write_mxcsr(self.saved);
    }
}

#[cfg(target_arch = "x86_64")]
fn read_mxcsr() -> u32 {
    let mut value = 0u32;
    // SAFETY: `stmxcsr` stores the 32-bit MXCSR register into the given, valid, writable u32.
    unsafe { core::arch::asm!("stmxcsr [{}]", in(reg) &mut value, options(nostack)) };
    value
}

#[cfg(target_arch = "x86_64")]
fn write_mxcsr(value: u32) {
    // SAFETY: `ldmxcsr` loads MXCSR from a valid u32; callers only toggle the FTZ/DAZ mode bits of a
    // value read from the register, which cannot raise an exception.
    unsafe { core::arch::asm!("ldmxcsr [{}]", in(reg) &value, options(nostack, readonly)) };
}

/// `rayon::join(a, b)` with denormals flushed in both halves, whichever threads run them.
pub fn join<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    rayon::join(
        || {
            let _flush = FlushDenormals::new();
            a()
        },
        || {
            let _flush = FlushDenormals::new();
            b()
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The smallest normal f32 halved: a subnormal. `black_box` keeps the compiler from folding the
    /// arithmetic at compile time, where the thread's mode does not apply.
    fn halve_min_positive() -> f32 {
        std::hint::black_box(f32::MIN_POSITIVE) * std::hint::black_box(0.5)
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn subnormals_flush_inside_the_guard_only() {
        assert!(halve_min_positive() > 0.0, "IEEE arithmetic keeps the subnormal");
        {
            let _outer = FlushDenormals::new();
            assert_eq!(halve_min_positive(), 0.0);
            {
                let _inner = FlushDenormals::new();
                assert_eq!(halve_min_positive(), 0.0);
            }
            assert_eq!(halve_min_positive(), 0.0, "an inner guard restores the outer mode");
            let (a, b) = join(halve_min_positive, halve_min_positive);
            assert_eq!((a, b), (0.0, 0.0));
        }
        assert!(halve_min_positive() > 0.0, "the mode is restored after the guard");
        let (a, b) = join(halve_min_positive, halve_min_positive);
        assert_eq!((a, b), (0.0, 0.0), "join flushes both halves even outside a guard");
        assert!(halve_min_positive() > 0.0);
    }
}
