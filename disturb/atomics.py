"""Atomic operations on int64 arrays for compiled loops that share work between threads (`models.molecules`).

numba has no CPU atomics; these emit LLVM's (`atomicrmw`, `load atomic`, `store atomic`, sequentially consistent),
so a counter hands each piece of work to one thread only, and a flag a thread stores after writing a result
tells another that the result is there (the flag's store is not moved before the result's, nor the reader's
loads of the result before the flag's). Use them only inside `@njit` functions.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _item_pointer(context, builder, array_type, array, index):
    return cgutils.get_item_pointer(context, builder, array_type, context.make_array(array_type)(context, builder, array),
                                    [index])


@intrinsic
def fetch_add(typingctx, array, index, value):
    """`array[index] += value` (int64) as one atomic step; returns the value before."""
    def codegen(context, builder, signature, args):
        ptr = _item_pointer(context, builder, signature.args[0], args[0], args[1])
        return builder.atomic_rmw("add", ptr, args[2], "seq_cst")

    return types.int64(array, types.intp, types.int64), codegen


@intrinsic
def load(typingctx, array, index):
    """`array[index]` (int64), read atomically: never hoisted out of a loop that waits for it to change."""
    def codegen(context, builder, signature, args):
        ptr = _item_pointer(context, builder, signature.args[0], args[0], args[1])
        return builder.load_atomic(ptr, "seq_cst", 8)

    return types.int64(array, types.intp), codegen


@intrinsic
def store(typingctx, array, index, value):
    """`array[index] = value` (int64), atomically, after every write before it."""
    def codegen(context, builder, signature, args):
        ptr = _item_pointer(context, builder, signature.args[0], args[0], args[1])
        builder.store_atomic(args[2], ptr, "seq_cst", 8)
        return context.get_dummy_value()

    return types.void(array, types.intp, types.int64), codegen
