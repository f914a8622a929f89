"""The numba conventions every compiled function of the model shares, in one place.

* ``compiled``: ``njit(cache=True, error_model="numpy")``. numpy's error model lets a zero
  divisor give inf/nan instead of putting a checked branch (and a possible Python exception)
  on every division; the callers treat a non-finite result as a failed trial.
* ``compiled_inline``: the same, inlined at numba-IR level into each caller. For the small
  switching-function helpers that run at every step end and in every event-location
  iteration, where a call costs more than their arithmetic. Inlining large functions (the
  Rosenbrock step) is slower and compiles for minutes, so only small helpers get it.
* ``unowned`` / ``unowned2``: views of a scratch buffer without a memory owner. numba
  increments and decrements an atomic reference count for every array passed to a compiled
  call; a view made by ``numba.carray`` on a raw pointer has no owner, so the count is
  skipped. IR inlining does not remove that count for an owned array argument, so the kernel
  driver hands even its inlined helpers unowned views. The caller must keep the owning buffer
  alive past the views' last use (the driver reads its buffers once after the loop for that
  reason: see ``keep_alive``).

``cache=True`` alone would load a kernel's machine code stale after an edit of a file it
calls into (numba stamps a cache with the function's own file only), so every compiled
function of latchopt is cached by :mod:`latchopt.model.compiled_cache`, under a digest of all
the latchopt sources its module imports; ``compiled_cache.install()`` runs here, before the
decorators are used.
"""

from __future__ import annotations

from numba import carray, njit, types
from numba.extending import intrinsic

from . import compiled_cache

__all__ = ["compiled", "compiled_inline", "unowned", "unowned2", "keep_alive"]

# before any decorator below runs: numba picks a function's cache locator when it is decorated
compiled_cache.install()

compiled = njit(cache=True, error_model="numpy")
compiled_inline = njit(cache=True, inline="always", error_model="numpy")


@intrinsic
def _pointer(typingctx, address, dtype):
    ptr_type = types.CPointer(dtype.dtype)
    sig = ptr_type(address, dtype)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(ptr_type))

    return sig, codegen


# (the type: ignore below: numba's stub counts the intrinsic's typing context as an argument)
@compiled_inline
def unowned(a, start, n):
    """Flat view a[start:start + n] of a contiguous 1-D array, without an owner."""
    if not a.flags.c_contiguous:
        raise ValueError("kernel arrays must be C-contiguous")
    return carray(_pointer(a.ctypes.data + start * a.itemsize, a.dtype), (n,))  # type: ignore[call-arg]


@compiled_inline
def unowned2(a, start, rows, cols):
    """(rows, cols) C-order view of a contiguous 1-D array from a[start], without an owner."""
    if not a.flags.c_contiguous:
        raise ValueError("kernel arrays must be C-contiguous")
    return carray(_pointer(a.ctypes.data + start * a.itemsize, a.dtype), (rows, cols))  # type: ignore[call-arg]


@compiled_inline
def keep_alive(a, b):
    """False, read from both buffers: the owners of unowned views live up to this call."""
    return a.shape[0] == 0 or b.shape[0] == 0
