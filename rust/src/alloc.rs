//! Zeroed output buffers that fault in as transparent huge pages.
//!
//! The MILP's outputs are tens of megabytes allocated fresh every cycle (they are handed to
//! NumPy, so they cannot be reused). Faulting them in 4 KiB at a time costs about as much as
//! writing them; asking the kernel for 2 MiB pages (`madvise(MADV_HUGEPAGE)`, honoured where
//! transparent huge pages are in `madvise` or `always` mode) removes most of that. Elsewhere,
//! or when the kernel says no, this is a plain zeroed `Vec`.

/// Buffers below this size are left to the allocator as they are.
const HUGE_MIN_BYTES: usize = 2 << 20;

/// `vec![T::default(); n]` (all-zero bits for the numeric types used here), advised to use
/// huge pages when large. Nothing is written before the advice, so the first touch faults in
/// huge pages.
pub fn zeroed<T: Copy + Default>(n: usize) -> Vec<T> {
    let v = vec![T::default(); n];
    advise_huge(v.as_ptr() as usize, n * std::mem::size_of::<T>());
    v
}

#[cfg(target_os = "linux")]
fn advise_huge(addr: usize, bytes: usize) {
    if bytes < HUGE_MIN_BYTES {
        return;
    }
    const PAGE: usize = 4096;
    let start = (addr + PAGE - 1) & !(PAGE - 1);
    let end = (addr + bytes) & !(PAGE - 1);
    if end > start {
        // SAFETY: the range lies inside the live allocation `v` owns; MADV_HUGEPAGE changes only
        // how pages are backed, never their contents, and a failure is harmless (ignored).
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge(_addr: usize, _bytes: usize) {}

#[cfg(test)]
mod tests {
    #[test]
    fn zeroed_is_zero_at_every_size() {
        for n in [0usize, 1, 1000, 3 << 20] {
            let v: Vec<f64> = super::zeroed(n);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|&x| x == 0.0));
            let w: Vec<i32> = super::zeroed(n);
            assert!(w.iter().all(|&x| x == 0));
        }
    }
}
