"""The caller's ``numpy.random.Generator`` inside compiled code, at the cost of one function call.

numba can take a Generator as an argument, but unboxing it costs about 11 us per call (ctypes casts),
more than a whole RRT-Connect run on the report's scene. Instead the kernels get the address of the
bit generator's ``bitgen_t`` (numpy's C interface: state pointer, then the ``next_uint64``,
``next_uint32``, ``next_double`` and ``next_raw`` function pointers), read from its PyCapsule in about
a microsecond (:func:`handle`), and call ``next_double`` through it (:func:`next_double`). That
advances the Generator's own state: the compiled loop draws exactly the numbers the Python loop would
have drawn, and Python and compiled draws can interleave. The Generator must stay alive while a kernel
holds its handle (the planners keep it).
"""

from __future__ import annotations

import ctypes

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["handle", "next_double"]

_get_pointer = ctypes.pythonapi.PyCapsule_GetPointer
_get_pointer.restype = ctypes.c_void_p
_get_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
_NEXT_DOUBLE = 3  # index of next_double among bitgen_t's five pointers


def handle(rng: np.random.Generator) -> int:
    """Address of ``rng``'s ``bitgen_t`` (valid while ``rng`` lives)."""
    return int(_get_pointer(rng.bit_generator.capsule, b"BitGenerator"))


@intrinsic
def next_double(typingctx, bitgen):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """A uniform double in [0, 1) from the bit generator at address ``bitgen`` (see :func:`handle`)."""
    if not isinstance(bitgen, types.Integer):
        return None
    sig = types.float64(bitgen)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        i8p = ir.IntType(8).as_pointer()
        fields = builder.inttoptr(args[0], i8p.as_pointer())  # bitgen_t as an array of 5 pointers
        state = builder.load(fields)
        fnty = ir.FunctionType(ir.DoubleType(), [i8p])
        fn = builder.bitcast(builder.load(builder.gep(fields, [ir.Constant(ir.IntType(64), _NEXT_DOUBLE)])),
                             fnty.as_pointer())
        return builder.call(fn, [state])

    return sig, codegen
