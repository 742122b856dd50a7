"""CPython's ``math.hypot`` of two floats, bit for bit, as a compiled function (:func:`py_hypot`).

The world's Python reference loop and the learner's state use ``math.hypot``; the compiled physics loop and the
compiled observations must give the same bits, and libm's ``hypot`` differs from CPython's in the last bit for some
inputs. So this is a port of CPython's ``math_hypot`` and ``vector_norm`` for two arguments, in both of the versions
CPython has had (``test/envs/soccer/test_soccer_hypot.py`` checks them against the interpreter).
"""

from __future__ import annotations

import math
import sys

from llvmlite import ir as _ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

_F64 = _ir.DoubleType()


@intrinsic
def _fma(typingctx, x, y, z):
    """x*y + z with a single rounding (C99 fma; llvm.fma is exact whether or not the CPU has an FMA unit)."""
    if not all(isinstance(t, types.Float) for t in (x, y, z)):
        return None

    def codegen(context, builder, sig, args):
        fn = cgutils.get_or_insert_function(builder.module, _ir.FunctionType(_F64, [_F64] * 3), "llvm.fma.f64")
        return builder.call(fn, args)

    return types.float64(types.float64, types.float64, types.float64), codegen


# CPython rewrote vector_norm (the core of math.hypot) in 3.12: exact products by fma instead of
# Veltkamp-Dekker splitting; both round differently in rare cases, so follow the running interpreter
# (numba's cache files are per Python minor version, so this constant is never stale).
_HYPOT_FMA = sys.version_info >= (3, 12)
_DBL_MIN = 2.2250738585072014e-308


@njit(cache=True)
def vector_norm2_veltkamp(x0, x1, mx):
    """CPython 3.10/3.11 ``vector_norm`` for two finite values |x0|, |x1| <= mx, mx > 0 (line for line)."""
    T27 = 134217729.0
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    max_e = math.frexp(mx)[1]
    if max_e >= -1023:
        scale = math.ldexp(1.0, -max_e)
        for x in (x0, x1):
            x *= scale
            t = x * T27
            hi = t - (t - x)
            lo = x - hi

            x = hi * hi
            oldcsum = csum
            csum += x
            frac1 += (oldcsum - csum) + x

            x = 2.0 * hi * lo
            oldcsum = csum
            csum += x
            frac2 += (oldcsum - csum) + x

            frac3 += lo * lo
        h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))

        x = h
        t = x * T27
        hi = t - (t - x)
        lo = x - hi

        x = -hi * hi
        oldcsum = csum
        csum += x
        frac1 += (oldcsum - csum) + x

        x = -2.0 * hi * lo
        oldcsum = csum
        csum += x
        frac2 += (oldcsum - csum) + x

        x = -lo * lo
        oldcsum = csum
        csum += x
        frac3 += (oldcsum - csum) + x

        x = csum - 1.0 + (frac1 + frac2 + frac3)
        return (h + x / (2.0 * h)) / scale
    for x in (x0, x1):
        x /= mx
        x = x * x
        oldcsum = csum
        csum += x
        frac1 += (oldcsum - csum) + x
    return mx * math.sqrt(csum - 1.0 + frac1)


@njit(cache=True)
def vector_norm2_fma(x0, x1, mx):
    """CPython 3.12+ ``vector_norm`` for two finite values |x0|, |x1| <= mx, mx > 0 (line for line;
    the subnormal branch's recursion unrolled: after the division by DBL_MIN it never recurses again)."""
    max_e = math.frexp(mx)[1]
    outer = 1.0
    if max_e < -1023:
        x0 /= _DBL_MIN
        x1 /= _DBL_MIN
        mx = mx / _DBL_MIN
        outer = _DBL_MIN
        max_e = math.frexp(mx)[1]
    scale = math.ldexp(1.0, -max_e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for x in (x0, x1):
        x *= scale
        pr_hi = x * x
        pr_lo = _fma(x, x, -pr_hi)
        sm_hi = csum + pr_hi
        sm_lo = (csum - sm_hi) + pr_hi
        csum = sm_hi
        frac1 += pr_lo
        frac2 += sm_lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    pr_hi = -h * h
    pr_lo = _fma(-h, h, -pr_hi)
    sm_hi = csum + pr_hi
    sm_lo = (csum - sm_hi) + pr_hi
    csum = sm_hi
    frac1 += pr_lo
    frac2 += sm_lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    r = h / scale
    if outer != 1.0:
        r = outer * r
    return r


@njit(cache=True)
def py_hypot(x, y):
    """``math.hypot(x, y)`` of the running CPython, bit for bit (its ``math_hypot`` + ``vector_norm``),
    not libm's hypot, which differs from it in the last bit for some inputs."""
    ax, ay = abs(x), abs(y)
    found_nan = math.isnan(ax) or math.isnan(ay)
    mx = 0.0
    if ax > mx:
        mx = ax
    if ay > mx:
        mx = ay
    if math.isinf(mx):
        return mx
    if found_nan:
        return math.nan
    if mx == 0.0:
        return mx
    if _HYPOT_FMA:
        return vector_norm2_fma(ax, ay, mx)
    return vector_norm2_veltkamp(ax, ay, mx)
