"""Hypothesis strategies for every wire message, derived from the msgspec schemas themselves."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta, timezone
from typing import Any

import msgspec
import msgspec.inspect as mi
from hypothesis import strategies as st


def _floats(t: mi.FloatType) -> st.SearchStrategy[float]:
    low = t.ge if t.ge is not None else -1e12
    high = t.le if t.le is not None else 1e12
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


def _ints(t: mi.IntType) -> st.SearchStrategy[int]:
    low = t.ge if t.ge is not None else -(2**62)
    high = t.le if t.le is not None else 2**62
    return st.integers(low, high)


def _strings(t: mi.StrType) -> st.SearchStrategy[str]:
    if t.pattern is not None:
        pattern = t.pattern
        strategy = st.from_regex(pattern, fullmatch=True)
        if t.max_length is not None:
            strategy = strategy.filter(lambda s: len(s) <= t.max_length)
        return strategy
    return st.text(min_size=t.min_length or 0, max_size=min(t.max_length or 40, 40))


def _datetimes() -> st.SearchStrategy[datetime]:
    zones = st.sampled_from([UTC, timezone(timedelta(hours=2)), timezone(timedelta(hours=-7))])
    moments = st.datetimes(datetime(2000, 1, 1), datetime(2100, 1, 1))
    return st.builds(lambda m, z: m.replace(tzinfo=z), moments, zones)


def for_type(t: mi.Type) -> st.SearchStrategy[Any]:
    """A strategy producing valid values of a msgspec type."""
    if isinstance(t, mi.FloatType):
        return _floats(t)
    if isinstance(t, mi.BoolType):
        return st.booleans()
    if isinstance(t, mi.IntType):
        return _ints(t)
    if isinstance(t, mi.StrType):
        return _strings(t)
    if isinstance(t, mi.DateTimeType):
        return _datetimes()
    if isinstance(t, mi.BytesType):
        return st.binary(min_size=t.min_length or 0, max_size=min(t.max_length or 64, 64))
    if isinstance(t, mi.NoneType):
        return st.none()
    if isinstance(t, mi.LiteralType):
        return st.sampled_from(t.values)
    if isinstance(t, mi.UnionType):
        return st.one_of([for_type(member) for member in t.types])
    if isinstance(t, mi.TupleType):
        return st.tuples(*(for_type(item) for item in t.item_types))
    if isinstance(t, mi.ListType):
        return st.lists(
            for_type(t.item_type), min_size=t.min_length or 0, max_size=min(t.max_length or 5, 5)
        )
    if isinstance(t, mi.DictType):
        return st.dictionaries(
            for_type(t.key_type), for_type(t.value_type), max_size=min(t.max_length or 4, 4)
        )
    if isinstance(t, mi.StructType):
        fields = {f.encode_name: for_type(f.type) for f in t.fields}
        return st.fixed_dictionaries(fields).map(lambda kw: t.cls(**kw))
    raise NotImplementedError(f"no strategy for {t}")


def messages(kind: type[msgspec.Struct]) -> st.SearchStrategy[Any]:
    return for_type(mi.type_info(kind))
