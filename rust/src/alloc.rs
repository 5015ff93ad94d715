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

/// [`zeroed`] for `n` elements, or why not: the size overflows, or the allocator refused (the
/// process goes on; a plain `vec!` would abort it).
pub fn try_zeroed<T: Copy + Default>(n: Option<usize>) -> Result<Vec<T>, String> {
    let n = n.ok_or_else(|| "the number of elements overflows".to_string())?;
    let mut v: Vec<T> = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        format!(
            "cannot allocate {n} elements ({:.3} GiB)",
            n as f64 * std::mem::size_of::<T>() as f64 / (1u64 << 30) as f64
        )
    })?;
    v.resize(n, T::default());
    advise_huge(v.as_ptr() as usize, n * std::mem::size_of::<T>());
    Ok(v)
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
    fn try_zeroed_refuses_what_it_cannot_hold() {
        let v: Vec<f64> = super::try_zeroed(Some(1000)).unwrap();
        assert!(v.len() == 1000 && v.iter().all(|&x| x == 0.0));
        assert!(super::try_zeroed::<f64>(None).is_err());
        assert!(super::try_zeroed::<f64>(Some(usize::MAX / 4)).is_err());
    }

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
