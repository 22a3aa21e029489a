"""``larger`` and ``smaller``: Python's ``max`` and ``min`` of numbers, for kernels; and
``bits_of``, a float64's bit pattern.

They give what ``max(a, b, ...)`` and ``min(a, b, ...)`` give, to the bit: the arguments'
types unified pair by pair from the left, and each next argument taken only when it is
strictly greater (smaller), so that a NaN argument or a tie keeps the earlier one.

Written as intrinsics, they lower to a compare and a select at the call site. numba's own
``max`` and ``min`` compile a function for each tuple of argument types they meet (again
when a literal comes in), a few hundredths of a second each, paid in every process that
compiles kernels (bench/README.md "The house's compile at a third").
``bits_of`` is a register move where ``array.view(np.int64)`` compiles numba's view checks.
"""
from __future__ import annotations

import operator

from llvmlite import ir
from numba.core import cgutils, types
from numba.core.typing import signature
from numba.extending import intrinsic


def _select(keep_next):
    """The intrinsic that folds its arguments with ``keep_next(v, acc)`` as Python does."""

    def typer(typingctx, *args):
        if len(args) < 2 or not all(isinstance(a, (types.Number, types.Boolean))
                                    for a in args):
            return None
        steps = [types.unliteral(args[0])]
        for a in args[1:]:
            step = typingctx.unify_types(steps[-1], a)
            if step is None:
                return None
            steps.append(types.unliteral(step))

        def codegen(context, builder, sig, packed):
            arg_types = tuple(sig.args[0])
            values = cgutils.unpack_tuple(builder, packed[0], len(arg_types))
            acc, acc_type = values[0], arg_types[0]
            for v, v_type, step in zip(values[1:], arg_types[1:], steps[1:]):
                acc = context.cast(builder, acc, acc_type, step)
                v = context.cast(builder, v, v_type, step)
                take = context.get_function(keep_next, signature(types.boolean, step, step))
                acc, acc_type = builder.select(take(builder, (v, acc)), v, acc), step
            return acc

        return signature(steps[-1], types.StarArgTuple.from_types(args)), codegen

    return typer


larger = intrinsic(_select(operator.gt))
larger.__doc__ = "``max(a, b, ...)`` of numbers, inside a kernel."
smaller = intrinsic(_select(operator.lt))
smaller.__doc__ = "``min(a, b, ...)`` of numbers, inside a kernel."


@intrinsic
def bits_of(typingctx, x):
    """The IEEE 754 bits of a float64 as a uint64 (``np.float64(x).view(np.uint64)``)."""
    if x != types.float64:
        return None

    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return signature(types.uint64, x), codegen
