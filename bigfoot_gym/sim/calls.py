"""Calling compiled kernels by address: the integrator as a first-class function pointer.

Kernels that drive `bigfoot_gym.sim.hybrid.advance` (the environments' step, the batched
step) call it through its compiled address instead of as an ordinary callee: numba would
otherwise link the integrator and the generated dynamics into each new kernel and optimise
them again, which costs about as much as compiling the core itself. Called through the
pointer, the very same machine code runs, and the new kernels compile in seconds.
"""

from __future__ import annotations

import functools

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from bigfoot_gym.sim.hybrid import advance

A1 = types.Array(types.float64, 1, "C")
A2 = types.Array(types.float64, 2, "C")
I1 = types.Array(types.int64, 1, "C")
INT, FLOAT = types.int64, types.float64
#: (event or status, mode, t, records): what `advance` and the step kernels return.
STEP_RESULT = types.Tuple((INT, INT, FLOAT, INT))
#: The signature of `advance` as the step kernels call it.
ADVANCE_SIGNATURE = STEP_RESULT(
    A1, INT, FLOAT, FLOAT, A1, FLOAT, A1, A1, A1, A1, A1, A2, I1, INT, INT
)


def address_of(dispatcher, signature) -> int:
    """Address of a jitted function compiled (or loaded from the cache) for ``signature``."""
    cres = dispatcher.get_compile_result(signature)
    return cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)


@functools.cache
def advance_address() -> int:
    """Address of the compiled `advance` (compiled or loaded from the cache on first use)."""
    return address_of(advance, ADVANCE_SIGNATURE)


def function_at(signature):
    """An intrinsic: the function of ``signature`` at an address, as a first-class function.

    The call goes through the pointer in numba's calling convention, to the very code the
    dispatcher runs; the callee is not linked into (nor optimised again with) the caller.
    """
    fn_type = types.FunctionType(signature)

    def at(typingctx, addr):
        def codegen(context, builder, sig, args):
            fn = cgutils.create_struct_proxy(fn_type)(context, builder)
            null = context.get_constant_null(types.voidptr)
            fn.c_addr = null
            fn.py_addr = null
            fn.jit_addr = builder.inttoptr(args[0], context.get_value_type(types.voidptr))
            return fn._getvalue()

        return fn_type(types.intp), codegen

    return intrinsic(at)


#: `advance` called at its address: ``advance_at(advance_address())(y, mode, ...)``.
advance_at = function_at(ADVANCE_SIGNATURE)
