"""Read-only dicts and lists: the tables of a validated Scenario.

They are ``dict`` and ``list`` subclasses, so they compare equal to plain ones, serialize to
JSON and pickle, but every method that would change them raises ``TypeError``: a scenario is
changed only through ``Scenario.replace``, which validates again. ``thaw`` gives a plain,
mutable deep copy (so does ``copy.deepcopy``).
"""
from __future__ import annotations

_HINT = "a Scenario is read-only; use sc.replace('table.key', value), which validates the change"


def _refuse(self, *args, **kwargs):
    raise TypeError(_HINT)


class _Frozen:
    """What both read-only containers share: pickling and copying give their plain contents."""

    _plain: type = object

    def __reduce__(self):
        return (type(self), (self._plain(self),))

    def __deepcopy__(self, memo):
        return thaw(self)

    def __copy__(self):
        return self._plain(self)


class FrozenDict(_Frozen, dict):
    """A dict that cannot be changed."""

    _plain = dict
    __setitem__ = __delitem__ = __ior__ = clear = pop = popitem = setdefault = update = _refuse


class FrozenList(_Frozen, list):
    """A list that cannot be changed."""

    _plain = list
    __setitem__ = __delitem__ = __iadd__ = __imul__ = _refuse
    append = extend = insert = pop = remove = reverse = sort = clear = _refuse


def freeze(x):
    """``x`` with every dict and list in it (recursively) made read-only."""
    if isinstance(x, dict):
        return FrozenDict({k: freeze(v) for k, v in x.items()})
    if isinstance(x, (list, tuple)) and not hasattr(x, "_fields"):
        return FrozenList(freeze(v) for v in x)
    return x


def thaw(x):
    """A plain, mutable deep copy of ``x`` (dicts and lists; other values as they are)."""
    if isinstance(x, dict):
        return {k: thaw(v) for k, v in x.items()}
    if isinstance(x, list):
        return [thaw(v) for v in x]
    return x
