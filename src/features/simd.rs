//! CPU-feature tokens: values that only run-time detection can create.
//!
//! Each token is a zero-sized proof that the CPU running this process has a set of
//! instruction-set extensions. Its only field is private and its only constructor is
//! `detect`, which returns `Some` exactly when `std::is_x86_feature_detected!` reports every
//! feature of the set (std caches the CPUID query, so detection is a load and a test after the
//! first call). A function compiled with `#[target_feature(enable = …)]` that takes the token
//! as an argument therefore cannot be reached from safe code on a CPU without those features:
//! the `// SAFETY:` comment of the `unsafe` block that calls it needs only "we hold the token".
//! On targets other than x86-64 `detect` always returns `None`, and the tokens cannot exist.
//!
//! Holders detect once and keep the token (the ORB extractor at construction, the vocabulary
//! kernels per call through [`Kernel::detect`](super::hamming::Kernel::detect)).

/// Proof that the CPU has AVX2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Avx2Token(());

/// Proof that the CPU has AVX2 and FMA.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Avx2FmaToken(());

/// Proof that the CPU has POPCNT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct PopcntToken(());

/// Proof that the CPU has AVX-512F, AVX512-VPOPCNTDQ and POPCNT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Avx512Token(());

/// `Some(token)` when every listed feature is detected on x86-64; `None` elsewhere.
macro_rules! detect_impl {
    ($token:ident, $($feature:tt),+) => {
        impl $token {
            /// The token if this CPU has the features (see the module docs).
            #[inline]
            pub(crate) fn detect() -> Option<Self> {
                #[cfg(target_arch = "x86_64")]
                {
                    if $(std::is_x86_feature_detected!($feature))&&+ {
                        return Some(Self(()));
                    }
                }
                None
            }
        }
    };
}

detect_impl!(Avx2Token, "avx2");
detect_impl!(Avx2FmaToken, "avx2", "fma");
detect_impl!(PopcntToken, "popcnt");
detect_impl!(Avx512Token, "avx512f", "avx512vpopcntdq", "popcnt");

/// `run`: `f` inside a function compiled with the token's features (a literal for
/// `#[target_feature]`).
macro_rules! run_impl {
    ($token:ident, $features:literal) => {
        impl $token {
            /// Runs `f` inside a function compiled with this token's features, so that the
            /// code `f` inlines may use them (POPCNT makes `u64::count_ones` one instruction).
            /// `f` should be `#[inline(always)]` code (a closure over such code is inlined into
            /// the wrapper).
            #[inline(always)]
            pub(crate) fn run<R>(self, f: impl FnOnce() -> R) -> R {
                #[cfg(target_arch = "x86_64")]
                {
                    #[target_feature(enable = $features)]
                    unsafe fn run<R>(f: impl FnOnce() -> R) -> R {
                        f()
                    }
                    // SAFETY: `self` exists, so detection found these features on this CPU.
                    unsafe { run(f) }
                }
                #[cfg(not(target_arch = "x86_64"))]
                f()
            }
        }
    };
}

run_impl!(PopcntToken, "popcnt");
run_impl!(Avx512Token, "avx512f,avx512vpopcntdq,popcnt");
