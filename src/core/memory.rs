//! Memory guard: the stages estimate what a case needs before they allocate it and refuse,
//! with a one-line [`Error::InvalidInput`], a case that would not fit in the machine's
//! available memory (instead of the process aborting on a failed allocation).
//!
//! The available memory is `MemAvailable` of `/proc/meminfo` (Linux). The environment
//! variable [`LIMIT_VAR`] (`DEMHOM_MEMORY_LIMIT`, a whole number of bytes) replaces it,
//! so that a test can trigger the refusal deterministically at a small size. Where neither
//! can be read, the guard asks the allocator for the whole estimate once
//! ([`Vec::try_reserve_exact`], released at once) and refuses if that fails.

use crate::core::error::{Error, Result};

/// Environment variable overriding the available memory (bytes).
pub const LIMIT_VAR: &str = "DEMHOM_MEMORY_LIMIT";

/// The memory available to the process in bytes: [`LIMIT_VAR`] if set, else
/// `MemAvailable` of `/proc/meminfo`, else `None` (unknown). A [`LIMIT_VAR`] that is not a
/// whole number of bytes is an error.
pub fn available_memory() -> Result<Option<u64>> {
    if let Some(value) = std::env::var_os(LIMIT_VAR) {
        let text = value.to_string_lossy();
        return text.trim().parse::<u64>().map(Some).map_err(|_| {
            Error::invalid(format!(
                "{LIMIT_VAR} must be a whole number of bytes, got '{text}'"
            ))
        });
    }
    Ok(std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| mem_available(&text)))
}

/// `MemAvailable` (bytes) of the text of `/proc/meminfo`.
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut words = line["MemAvailable:".len()..].split_whitespace();
    let value: u64 = words.next()?.parse().ok()?;
    match words.next() {
        Some("kB") => value.checked_mul(1024),
        None => Some(value),
        Some(_) => None,
    }
}

/// A byte count for messages: "745 GiB", "22.1 GiB", "310 MiB".
pub fn format_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 || value >= 100.0 {
        format!("{value:.0} {}", UNITS[unit])
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

/// Refuses `what` (e.g. "FFT at 4096^2 pixels") needing about `bytes` when that exceeds
/// the available memory; `remedy` ends the message (e.g. "lower --resolution").
pub fn require_memory(what: &str, bytes: u64, remedy: &str) -> Result<()> {
    let refuse = |available: &str| {
        Error::invalid(format!(
            "{what} needs about {}, more than {available}; {remedy}",
            format_bytes(bytes)
        ))
    };
    match available_memory()? {
        Some(limit) if bytes > limit => {
            Err(refuse(&format!("the {} available", format_bytes(limit))))
        }
        Some(_) => Ok(()),
        None => {
            let mut probe: Vec<u8> = Vec::new();
            let size = usize::try_from(bytes).map_err(|_| refuse("the address space"))?;
            probe
                .try_reserve_exact(size)
                .map_err(|_| refuse("can be allocated"))
        }
    }
}

/// A vector of `len` copies of `value`, allocated fallibly: a failed allocation is the
/// same clear error as [`require_memory`]'s.
pub fn try_filled<T: Clone>(what: &str, len: usize, value: T, remedy: &str) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| {
        let bytes = (len as u64).saturating_mul(std::mem::size_of::<T>() as u64);
        Error::invalid(format!(
            "{what} needs about {}, more than can be allocated; {remedy}",
            format_bytes(bytes)
        ))
    })?;
    v.resize(len, value);
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meminfo_is_parsed_in_bytes() {
        let text = "MemTotal:       32000000 kB\nMemFree:  1000 kB\nMemAvailable:   23786644 kB\n";
        assert_eq!(mem_available(text), Some(23_786_644 * 1024));
        assert_eq!(mem_available("MemTotal: 5 kB\n"), None);
    }

    #[test]
    fn bytes_are_formatted_with_binary_units() {
        assert_eq!(format_bytes(512), "512 B");
        assert_eq!(format_bytes(3 << 20), "3.0 MiB");
        assert_eq!(format_bytes(800_000_000_000), "745 GiB");
        assert_eq!(format_bytes(23_786_644 * 1024), "22.7 GiB");
    }

    #[test]
    fn an_impossible_allocation_is_an_error() {
        let e = try_filled("a test array", usize::MAX / 8, 0.0f64, "lower it").unwrap_err();
        assert!(matches!(e, Error::InvalidInput(_)), "{e}");
        assert!(e.to_string().contains("a test array needs about"), "{e}");
    }
}
