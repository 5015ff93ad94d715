"""Pure-NumPy twins of the Rust kernels: vectorised, written for clarity, checked for parity."""
