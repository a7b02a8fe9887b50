"""Record classes: the `dataclasses` behaviour this package uses, without its start-up cost.

`dataclasses` writes every class's methods as source text and compiles it, about 1 ms a
class: 20 records cost a tenth of a small morph's time. `record` gives each class the same
methods from one shared set: `__init__` (positional or keyword-only, defaults,
`field(default_factory=...)`, `__post_init__`), `__repr__`, `__eq__` and `__hash__` as
dataclasses make them (over the fields with `compare`), and with `frozen` an error on
assignment. A method written in the class body is kept. `fields`, `asdict`, `astuple`
and `replace` work on records as dataclasses' do on dataclasses.

Type checkers are shown `dataclasses` itself, whose behaviour this copies.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from dataclasses import FrozenInstanceError, asdict, astuple, field, fields, replace
    from dataclasses import dataclass as record
else:
    _NONE = object()

    class FrozenInstanceError(AttributeError):
        """Assignment to a field of a frozen record."""

    class Field:
        """One field of a record: its name, default (or factory) and whether it compares."""

        __slots__ = ("name", "default", "default_factory", "compare")

        def __init__(self, default: Any = _NONE, default_factory: Any = _NONE, compare: bool = True) -> None:
            self.name = ""
            self.default = default
            self.default_factory = default_factory
            self.compare = compare

        def __repr__(self) -> str:
            return f"Field({self.name!r})"

    def field(*, default: Any = _NONE, default_factory: Any = _NONE, compare: bool = True) -> Any:
        if default is not _NONE and default_factory is not _NONE:
            raise ValueError("cannot specify both default and default_factory")
        return Field(default, default_factory, compare)

    def record(cls: type | None = None, /, *, frozen: bool = False, eq: bool = True, kw_only: bool = False) -> Any:
        """As `dataclasses.dataclass` with these options."""
        if cls is None:
            return lambda c: _make(c, frozen, eq, kw_only)
        return _make(cls, frozen, eq, kw_only)

    def fields(obj: Any) -> tuple[Field, ...]:
        try:
            return obj.__record_fields__
        except AttributeError:
            raise TypeError("must be called with a record type or instance") from None

    def asdict(obj: Any) -> dict[str, Any]:
        return {f.name: _copied(getattr(obj, f.name)) for f in fields(obj)}

    def astuple(obj: Any) -> tuple[Any, ...]:
        return tuple(_copied(getattr(obj, f.name)) for f in fields(obj))

    def replace(obj: Any, /, **changes: Any) -> Any:
        values = {f.name: getattr(obj, f.name) for f in fields(obj)}
        values.update(changes)
        return type(obj)(**values)

    def _copied(value: Any) -> Any:
        """As dataclasses' asdict copies a value: records, lists, tuples and dicts deeply."""
        if hasattr(type(value), "__record_fields__"):
            return asdict(value)
        if isinstance(value, (list, tuple)):
            return type(value)(_copied(v) for v in value)
        if isinstance(value, dict):
            return type(value)((_copied(k), _copied(v)) for k, v in value.items())
        return value

    def _make(cls: type, frozen: bool, eq: bool, kw_only: bool) -> type:
        if any(hasattr(base, "__record_fields__") for base in cls.__mro__[1:]):
            raise TypeError(f"{cls.__name__}: a record cannot extend a record (its fields would be lost)")
        made = []
        for name in cls.__dict__.get("__annotations__", {}):
            value = cls.__dict__.get(name, _NONE)
            f = value if isinstance(value, Field) else Field(default=value)
            f.name = name
            if isinstance(value, Field):  # the class keeps a plain default, as in dataclasses
                if f.default is _NONE:
                    delattr(cls, name)
                else:
                    setattr(cls, name, f.default)
            made.append(f)
        all_fields = tuple(made)
        if not kw_only:
            required = [f.default is _NONE and f.default_factory is _NONE for f in all_fields]
            if any(later and not earlier for earlier, later in zip(required, required[1:], strict=False)):
                raise TypeError(f"{cls.__name__}: a field without a default follows one with a default")
        cls.__record_fields__ = all_fields
        own = cls.__dict__
        methods = {"__init__": _init(all_fields, kw_only, hasattr(cls, "__post_init__")), "__repr__": _repr}
        if eq:
            methods["__eq__"] = _eq
            if "__hash__" not in own:  # (as dataclasses: hashable if frozen, else not)
                cls.__hash__ = _hash if frozen else None  # type: ignore[assignment]
        if frozen:
            methods["__setattr__"] = _frozen_setattr
            methods["__delattr__"] = _frozen_delattr
        for name, method in methods.items():
            if name not in own:
                setattr(cls, name, method)
        return cls

    def _init(all_fields: tuple[Field, ...], kw_only: bool, post_init: bool) -> Any:
        names = tuple(f.name for f in all_fields)
        known = frozenset(names)
        defaults = [(f.name, f.default, f.default_factory) for f in all_fields]

        def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
            if args and (kw_only or len(args) > len(names)):
                raise TypeError(f"{type(self).__name__}() takes {0 if kw_only else len(names)} positional "
                                f"arguments but {len(args)} were given")
            values = dict(zip(names, args, strict=False))
            for name, value in kwargs.items():
                if name not in known:
                    raise TypeError(f"{type(self).__name__}() got an unexpected keyword argument {name!r}")
                if name in values:
                    raise TypeError(f"{type(self).__name__}() got multiple values for argument {name!r}")
                values[name] = value
            store = self.__dict__  # (as a frozen dataclass sets its fields: past __setattr__)
            for name, default, factory in defaults:
                if name in values:
                    store[name] = values[name]
                elif default is not _NONE:
                    store[name] = default
                elif factory is not _NONE:
                    store[name] = factory()
                else:
                    raise TypeError(f"{type(self).__name__}() missing required argument: {name!r}")
            if post_init:
                self.__post_init__()

        return __init__

    def _repr(self: Any) -> str:
        inside = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in self.__record_fields__)
        return f"{type(self).__qualname__}({inside})"

    def _compared(self: Any) -> tuple[Any, ...]:
        return tuple(getattr(self, f.name) for f in self.__record_fields__ if f.compare)

    def _eq(self: Any, other: Any) -> Any:
        if other.__class__ is not self.__class__:
            return NotImplemented
        return _compared(self) == _compared(other)

    def _hash(self: Any) -> int:
        return hash(_compared(self))

    def _frozen_setattr(self: Any, name: str, value: Any) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    def _frozen_delattr(self: Any, name: str) -> None:
        raise FrozenInstanceError(f"cannot delete field {name!r}")


__all__ = ["FrozenInstanceError", "asdict", "astuple", "field", "fields", "record", "replace"]
