"""Calling MuJoCo's C step from compiled code: ``mj_step`` through a function pointer held in the parameters.

The address of ``mj_step`` is a plain integer in a plant's parameters (bound at run time by
:func:`rehabkit.multibody.engine.mj_step_address`), not a ctypes object captured at import, so the
kernels that call it hold no process-specific pointer and numba caches them like any other.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["call_mj_step"]


@intrinsic
def call_mj_step(typingctx, function, model, data):
    """``function(model, data)`` for the C function at address ``function`` with two pointer arguments
    (``mj_step(const mjModel*, mjData*)``); all three are integers (addresses)."""
    sig = types.void(types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        pointer = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [pointer, pointer])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fn, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer)])
        return context.get_dummy_value()

    return sig, codegen
