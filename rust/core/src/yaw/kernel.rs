//! Which implementation of the fused yaw kernel (`canonicalize`, `to_invariant`,
//! `canonicalize_with_vectors`) runs: chosen at run time from the CPU ([`Kernel::Auto`]),
//! or forced, so that every path can be tested on every host. All paths give bitwise
//! identical results (the same IEEE operations in the same order, no FMA); the tests run
//! every path available on the host and compare them bit for bit.

use core::sync::atomic::{AtomicU8, Ordering};

use crate::error::{Error, Result};

/// An implementation of the fused yaw kernel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// The fastest path this CPU has: [`Kernel::Avx2`] where it is detected, else
    /// [`Kernel::Portable`] (the default).
    #[default]
    Auto,
    /// The AVX2 build (x86-64 with AVX2 only): blocks of 32 frames, the rows of vectors in
    /// one SIMD pass over several interleaved memory streams.
    Avx2,
    /// The portable block kernel: the yaws of 32 frames at a time, then their vectors
    /// (what runs on aarch64 and on x86-64 without AVX2).
    Portable,
    /// The per-frame formulas, frame by frame, no blocks (slow; the reference the block
    /// kernels are tested against).
    Scalar,
}

/// Every kernel, in the order of their codes in [`KERNEL`].
const ALL: [Kernel; 4] = [Kernel::Auto, Kernel::Avx2, Kernel::Portable, Kernel::Scalar];

/// The chosen kernel, as its index in [`ALL`].
static KERNEL: AtomicU8 = AtomicU8::new(0);

impl Kernel {
    /// The kernel's name: `"auto"`, `"avx2"`, `"portable"` or `"scalar"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Auto => "auto",
            Kernel::Avx2 => "avx2",
            Kernel::Portable => "portable",
            Kernel::Scalar => "scalar",
        }
    }

    /// The kernel called `name` (see [`Kernel::name`]).
    ///
    /// # Errors
    /// [`Error::Invalid`] for any other name.
    pub fn from_name(name: &str) -> Result<Self> {
        ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| {
            Error::Invalid(format!(
                "unknown kernel {name:?}: expected one of \"auto\", \"avx2\", \"portable\", \
                 \"scalar\""
            ))
        })
    }

    /// Whether this kernel can run on this CPU (every one but [`Kernel::Avx2`] always can).
    #[must_use]
    pub fn is_available(self) -> bool {
        match self {
            Kernel::Avx2 => avx2_detected(),
            Kernel::Auto | Kernel::Portable | Kernel::Scalar => true,
        }
    }

    /// The path this setting runs: [`Kernel::Auto`] resolved for this CPU, any other
    /// kernel itself.
    #[must_use]
    pub fn resolve(self) -> Self {
        match self {
            Kernel::Auto if avx2_detected() => Kernel::Avx2,
            Kernel::Auto => Kernel::Portable,
            other => other,
        }
    }
}

/// Whether this CPU has AVX2 (detected at run time: the wheels are built for the x86-64
/// baseline, SSE2); always `false` off x86-64.
#[inline]
fn avx2_detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Chooses the fused yaw kernel for every later call, in every thread, and returns the
/// previous choice (to restore it). [`Kernel::Auto`] is the default.
///
/// # Errors
/// [`Error::Invalid`] if `kernel` cannot run on this CPU ([`Kernel::Avx2`] without AVX2);
/// the choice is then left as it was.
pub fn set_kernel(kernel: Kernel) -> Result<Kernel> {
    if !kernel.is_available() {
        return Err(Error::Invalid(format!(
            "the {:?} kernel cannot run on this CPU (no AVX2); available: {}",
            kernel.name(),
            available_kernels()
                .iter()
                .map(|k| k.name())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let code = ALL.iter().position(|&k| k == kernel).unwrap_or(0);
    // `code` is below 4: the cast cannot truncate.
    let previous = KERNEL.swap(code as u8, Ordering::Relaxed);
    Ok(ALL.get(usize::from(previous)).copied().unwrap_or_default())
}

/// The fused yaw kernel chosen by [`set_kernel`] (possibly [`Kernel::Auto`]).
#[must_use]
pub fn kernel() -> Kernel {
    ALL.get(usize::from(KERNEL.load(Ordering::Relaxed)))
        .copied()
        .unwrap_or_default()
}

/// The path the fused yaw kernel takes now: [`kernel`] resolved ([`Kernel::resolve`]), never
/// [`Kernel::Auto`].
#[must_use]
pub fn active_kernel() -> Kernel {
    #[cfg(test)]
    if let Some(k) = OVERRIDE.with(core::cell::Cell::get) {
        return k;
    }
    kernel().resolve()
}

/// Whether small calls may take the per-frame formulas instead of the resolved path: only
/// under [`Kernel::Auto`], so a path forced by `DIRINV_KERNEL`, [`set_kernel`] or a test's
/// `on_kernel` runs as asked at every size (and the tests compare it with the shortcut).
pub(super) fn small_calls_may_shortcut() -> bool {
    #[cfg(test)]
    if OVERRIDE.with(core::cell::Cell::get).is_some() {
        return false;
    }
    kernel() == Kernel::Auto
}

/// The paths that can run on this CPU (never [`Kernel::Auto`]), fastest first.
#[must_use]
pub fn available_kernels() -> Vec<Kernel> {
    ALL.into_iter()
        .filter(|&k| k != Kernel::Auto && k.is_available())
        .collect()
}

#[cfg(test)]
std::thread_local! {
    /// A path forced for the calls of one test thread only ([`on_kernel`]): the tests run in
    /// parallel threads, and the global choice would leak between them.
    static OVERRIDE: core::cell::Cell<Option<Kernel>> = const { core::cell::Cell::new(None) };
}

/// Runs `f` with the fused kernel's calls on this thread forced onto `kernel` (the
/// dispatch reads it on the calling thread, before any work goes to rayon's threads).
#[cfg(test)]
pub(super) fn on_kernel<R>(kernel: Kernel, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<Kernel>);
    impl Drop for Restore {
        fn drop(&mut self) {
            OVERRIDE.with(|o| o.set(self.0));
        }
    }
    assert!(
        kernel.is_available() && kernel != Kernel::Auto,
        "{kernel:?}"
    );
    let _restore = Restore(OVERRIDE.with(|o| o.replace(Some(kernel))));
    f()
}
