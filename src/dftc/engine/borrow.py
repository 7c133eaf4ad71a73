"""Arrays handed to the compiled loop without reference counting.

numba counts references to every array it passes on, views included, with an atomic
increment and decrement on the array's owner; the loop makes several views per joint per sample
(each component's blocks of its rows), and those atomic operations were half its time. The
caller of ``run_loop`` (engine/batch.py) holds every input array for the whole call, so the loop
may borrow them: ``borrowed(x)`` is ``x`` (an array, or records of arrays, nested) with no owner,
for which numba's reference counting is a test against zero and nothing else.
"""
from __future__ import annotations

from numba import config
from numba.core import cgutils, types
from numba.extending import intrinsic


def _borrow(context, builder, typ, value):
    if isinstance(typ, types.Array):
        src = context.make_array(typ)(context, builder, value=value)
        out = context.make_array(typ)(context, builder)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(out, name, getattr(src, name))
        out.meminfo = cgutils.get_null_value(out.meminfo.type)
        out.parent = cgutils.get_null_value(out.parent.type)
        return out._getvalue()
    if isinstance(typ, types.BaseTuple):
        items = [_borrow(context, builder, t, builder.extract_value(value, i)) for i, t in enumerate(typ)]
        return context.make_tuple(builder, typ, items)
    return value         # numbers, booleans, None: nothing counted


def _counted(typ) -> bool:
    return isinstance(typ, types.Array) or (isinstance(typ, types.BaseTuple) and any(_counted(t) for t in typ))


@intrinsic
def _borrowed(typingctx, x):
    """``x`` with every array in it (nested records too) borrowed: same data, shape and strides,
    no owner. Valid while the caller keeps the arrays alive, as run_loop's caller does."""
    if not (_counted(x) or isinstance(x, (types.Number, types.Boolean, types.NoneType))):
        return None

    def codegen(context, builder, signature, args):
        return _borrow(context, builder, signature.args[0], args[0])
    return x(x), codegen


def _same(x):
    """Plain Python (NUMBA_DISABLE_JIT=1): nothing is counted, the arrays themselves."""
    return x


borrowed = _same if config.DISABLE_JIT else _borrowed
