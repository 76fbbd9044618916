//! The instruction set the extraction's kernels run on — the band's lanes and the batched
//! normals: the widest this CPU has, or the one the environment variable `TACTILE_KERNEL`
//! names (`scalar`, `avx2`, `avx512`), to compare the kernels or to rule one out. Every kernel
//! finds the same neighbours and labels.

use std::sync::OnceLock;

/// The environment variable that forces a kernel.
pub const ENV: &str = "TACTILE_KERNEL";

/// The kernels, by the instruction set they use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// Plain float64 code, one query at a time: runs everywhere.
    Scalar,
    /// AVX2 and FMA lanes, four queries at once.
    Avx2,
    /// AVX-512 lanes, eight queries at once.
    Avx512,
}

impl Kernel {
    /// Its name in `TACTILE_KERNEL`.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Scalar => "scalar",
            Kernel::Avx2 => "avx2",
            Kernel::Avx512 => "avx512",
        }
    }
}

/// A `TACTILE_KERNEL` the extraction cannot honour.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KernelError {
    /// Not one of the names.
    #[error("{ENV}={0}: no such kernel; choose scalar, avx2 or avx512 (or leave it unset)")]
    Unknown(String),
    /// A kernel this CPU cannot run.
    #[error("{ENV}={0}: this CPU cannot run it; it runs {1}")]
    Unsupported(String, String),
}

/// The kernels this CPU can run, narrowest first.
pub fn available() -> Vec<Kernel> {
    let mut kernels = vec![Kernel::Scalar];
    kernels.extend(x86_kernels());
    kernels
}

/// The x86-64 kernels this CPU runs, narrowest first.
#[cfg(target_arch = "x86_64")]
fn x86_kernels() -> Vec<Kernel> {
    let mut kernels = Vec::new();
    if pulp::x86::V3::try_new().is_some() {
        kernels.push(Kernel::Avx2);
    }
    if pulp::x86::V4::try_new().is_some() {
        kernels.push(Kernel::Avx512);
    }
    kernels
}

/// No x86 kernels off x86-64.
#[cfg(not(target_arch = "x86_64"))]
fn x86_kernels() -> Vec<Kernel> {
    Vec::new()
}

/// The kernel the extraction uses: the one `TACTILE_KERNEL` names, checked against the CPU,
/// else the widest available. The CLI and the app call this at start to report a bad value.
pub fn selected() -> Result<Kernel, KernelError> {
    let Some(asked) = std::env::var_os(ENV) else {
        return Ok(widest());
    };
    let asked = asked.to_string_lossy().into_owned();
    let kernel = match asked.trim() {
        "" => return Ok(widest()),
        "scalar" => Kernel::Scalar,
        "avx2" => Kernel::Avx2,
        "avx512" => Kernel::Avx512,
        _ => return Err(KernelError::Unknown(asked)),
    };
    if available().contains(&kernel) {
        Ok(kernel)
    } else {
        let runs: Vec<&str> = available().iter().map(|k| k.name()).collect();
        Err(KernelError::Unsupported(asked, runs.join(", ")))
    }
}

/// The instruction set for the kernels, decided once per process (a bad `TACTILE_KERNEL`,
/// which the binaries refuse at start, falls back to the widest).
pub(crate) fn arch() -> pulp::Arch {
    static KERNEL: OnceLock<Kernel> = OnceLock::new();
    let kernel = *KERNEL.get_or_init(|| selected().unwrap_or_else(|_| widest()));
    match kernel {
        Kernel::Scalar => pulp::Arch::Scalar,
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => pulp::x86::V3::try_new().map_or(pulp::Arch::Scalar, pulp::Arch::V3),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => pulp::x86::V4::try_new().map_or(pulp::Arch::Scalar, pulp::Arch::V4),
        #[cfg(not(target_arch = "x86_64"))]
        _ => pulp::Arch::Scalar,
    }
}

fn widest() -> Kernel {
    available().last().copied().unwrap_or(Kernel::Scalar)
}
