"""Typed dataclass configuration with validation: the base every configuration of the library builds on.

:class:`ConfigBase` checks each field's type strictly from the dataclass annotations (:func:`coerce`: a bool is
not an int, a string is not a bool, a float with a fraction is not an int) and round-trips through JSON;
:func:`check_range` raises a one-line ``ValueError`` naming the parameter and the allowed range. The algorithm
and trainer configurations are in :mod:`lyap_rl.config`, the environments' in their modules.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any


MAX_SEED = 2**32 - 1  # numpy's and torch's seeding take 64-bit ints; 32 bits is the portable range


def did_you_mean(unknown, known) -> str:
    """`` (did you mean 'eps_coef'?)`` for the unknown names that are a near spelling (difflib's ratio >= 0.6)
    of a known one, else ``""``."""
    import difflib

    pairs = [(str(u), m[0]) for u in sorted(map(str, unknown))
             if (m := difflib.get_close_matches(str(u), sorted(map(str, known)), n=1, cutoff=0.6))]
    return "" if not pairs else " (did you mean " + ", ".join(f"{m!r} for {u!r}" if len(pairs) > 1 else repr(m)
                                                             for u, m in pairs) + "?)"


def check_range(name: str, value: float, *, gt: float | None = None, ge: float | None = None,
                lt: float | None = None, le: float | None = None, bound_of: str | None = None) -> None:
    """Raise ValueError naming ``name`` and the allowed range unless ``value`` is a finite number in it.

    ``bound_of`` names the parameter a bound comes from (``alpha_max >= alpha_m0``), so the message
    names both: the one the user changed may be either."""
    try:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    except OverflowError:  # an int too large for a float
        ok = False
    ok = ok and (gt is None or value > gt) and (ge is None or value >= ge)
    ok = ok and (lt is None or value < lt) and (le is None or value <= le)
    if not ok:
        lo = f"> {gt}" if gt is not None else (f">= {ge}" if ge is not None else "")
        hi = f"< {lt}" if lt is not None else (f"<= {le}" if le is not None else "")
        rng = " and ".join(x for x in (lo, hi) if x) + (f" ({bound_of})" if bound_of else "")
        raise ValueError(f"{name} must be a finite number{' ' + rng if rng else ''}, got {value!r}")


def _describe(tp: Any) -> str:
    if tp is type(None):
        return "null"
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in typing.get_args(tp))
    if origin is tuple:
        return f"a list of {_describe(typing.get_args(tp)[0])}s"
    return {int: "an integer", float: "a number", bool: "true or false", str: "a string"}.get(tp, str(tp))


def coerce(name: str, value: Any, tp: Any) -> Any:
    """``value`` as type ``tp`` under strict rules, or ValueError naming ``name``.

    int: an int (not a bool) or a float without fraction; float: an int or float (not a
    bool); bool: only true/false; str: only a string; ``tuple[T, ...]``: a list or tuple of
    T; unions try each member in turn.
    """
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        for member in typing.get_args(tp):
            try:
                return coerce(name, value, member)
            except ValueError:
                continue
    elif tp is type(None):
        if value is None:
            return None
    elif origin is tuple:
        if isinstance(value, (list, tuple)):
            inner = typing.get_args(tp)[0]
            return tuple(coerce(f"{name}[{i}]", v, inner) for i, v in enumerate(value))
    elif tp is bool:
        if isinstance(value, bool):
            return value
    elif tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            return int(value)
    elif tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif tp is str:
        if isinstance(value, str):
            return value
    else:  # pragma: no cover - a field type this module does not know is a programming error
        raise TypeError(f"{name}: unsupported field type {tp!r}")
    raise ValueError(f"{name} must be {_describe(tp)}, got {value!r}")


class ConfigBase:
    """Strict field types from the dataclass annotations, and a JSON round trip."""

    def _coerce_fields(self) -> None:
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            object.__setattr__(self, f.name, coerce(f.name, getattr(self, f.name), hints[f.name]))

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)  # type: ignore[call-overload]
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: Any, section: str | None = None):
        """Build from a dict; unknown keys, or ``d`` not a dict, raise ValueError naming them."""
        label = section or cls.__name__
        if not isinstance(d, dict):
            raise ValueError(f"{label} must be an object of {cls.__name__} fields, got {d!r}")
        names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"{label}: unknown {cls.__name__} parameters {sorted(map(str, unknown))}"
                             f"{did_you_mean(unknown, names)}; allowed: {sorted(names)}")
        return cls(**d)
