"""Pure-Python reference twins of the Rust hot loops.

They follow the same rules, in the same order, with the same floating-point operations as
``rust/trinav-core``, so that the two backends return the same paths and (to rounding of
the math library) the same rollouts. They are slow on purpose: readable, dependency-free
statements of the semantics, used by parity tests and as the baseline of the benchmarks.
Select them with ``backend="python"``.
"""
