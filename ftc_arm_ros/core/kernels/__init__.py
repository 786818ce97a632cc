"""Compiled loops (numba) behind the core's array rules: one source serves one run and a batch.

Why. Every rule of the core works on (B, n) arrays so that one source serves a node (B = 1)
and a campaign (B in the thousands). numpy's per-call overhead makes B = 1 ten times slower
than plain floats, and a (B, n) expression of a dozen ufuncs walks memory a dozen times at
large B. A kernel here is the rule's loop over lanes and joints, compiled once per machine
(``cache=True``: the compiled code is kept beside the source, or in numba's user cache when
that is read-only) and called from the rule's Python class, which keeps the checks, the
shapes and the documentation. Kernels repeat the numpy expressions' floating-point operations
in the same order (no fastmath, no fused multiply-add), so results are the same bits.
"""
