"""The dataclass <-> HDF5 group mapping of the results file: where every field of a result class
is stored (:class:`Layout`, :func:`layout`, one :class:`Spec` per field), writing and reading an
object by its layout (:func:`write_item`, :func:`read_item`), and read errors that name the
damaged object (:class:`Damaged`, :func:`reading`).

For every field of a class (:func:`dataclasses.fields`) its layout says whether it is an
attribute (:class:`Attr`), a dataset (:class:`Data`), a nested object (:class:`Group`,
:class:`Inline`), a dict of them (:class:`Each`, :class:`Floats`), a table of rows
(:class:`Table`), not stored (:class:`Skip`) or stored by its own rule (a :class:`Spec` of the
result's module); scalars and arrays are converted by the field's annotation. The result
classes' layouts are in :mod:`compare.store.layouts`, the gait library's file in
:mod:`compare.library.store`.
"""

from __future__ import annotations

import dataclasses
import posixpath
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import h5py
import numpy as np

import ocp

READ_ERRORS: tuple[type[BaseException], ...] = (OSError, KeyError, TypeError, ValueError,
                                                IndexError, RuntimeError)
"""What h5py (and building the objects from damaged values) raises on a damaged file."""


class Damaged(Exception):
    """Reading the object at HDF5 path ``where`` failed with ``error`` (becomes NotOurFile)."""

    def __init__(self, where: str, error: BaseException) -> None:
        super().__init__(where, error)
        self.where = where
        self.error = error


@contextmanager
def reading(where: str) -> Iterator[None]:
    """Turn a read error into :class:`Damaged` naming ``where``, unless a deeper one did."""
    try:
        yield
    except Damaged:
        raise
    except READ_ERRORS as error:
        raise Damaged(where, error) from error


def member_path(group: h5py.Group, key: str) -> str:
    return posixpath.join(group.name or "/", key)


def _member(parent: h5py.Group, key: str, kind: type) -> Any:
    """``parent[key]``, which must be a ``kind`` (group or dataset), an error naming its path."""
    with reading(member_path(parent, key)):
        member = parent[key]
        if not isinstance(member, kind):
            raise TypeError(f"{member.name} is not a {kind.__name__.lower()}")
        return member


def subgroup(parent: h5py.Group, key: str) -> h5py.Group:
    """``parent[key]``, a group, an error naming its path."""
    return _member(parent, key, h5py.Group)


def read_array(group: h5py.Group, key: str) -> Any:
    """The whole dataset ``group[key]`` (checksum verified by HDF5), an error naming its path."""
    dataset = _member(group, key, h5py.Dataset)
    with reading(dataset.name):
        return dataset[()]


def subgroups(group: h5py.Group) -> list[tuple[str, h5py.Group]]:
    """The subgroups of ``group`` by name, an error naming the one that cannot be opened."""
    with reading(group.name):
        names = list(group.keys())
    return [(name, subgroup(group, name)) for name in names]


# ---------------------------------------------------------------- the mapping


def as_text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _height(value: Any) -> float | None:
    value = float(value)
    return None if np.isnan(value) else value


SCALARS: dict[str, Callable[[Any], Any]] = {
    "bool": bool, "int": int, "float": float, "str": as_text, "float | None": _height}
"""Field annotations stored as an attribute, and how a read value becomes one (``None`` is NaN)."""

ARRAYS: dict[str, Callable[[Any], Any]] = {
    "np.ndarray": lambda data: data, "np.ndarray | None": lambda data: data,
    "tuple[str, ...]": lambda data: tuple(as_text(v) for v in data),
    "tuple[float, ...]": lambda data: tuple(float(v) for v in data)}
"""Field annotations stored as a dataset, and how the read data become one."""


def _convert(table: dict[str, Callable[[Any], Any]], annotation: str) -> Callable[[Any], Any]:
    try:
        return table[annotation]
    except KeyError:
        raise TypeError(f"no HDF5 conversion for a field annotated {annotation!r}: allowed "
                        f"{sorted(table)}") from None


def annotation_of(f: dataclasses.Field) -> str:
    """The annotation of field ``f`` as written: text, in a module with ``from __future__ import
    annotations`` (``TypeError`` otherwise)."""
    if not isinstance(f.type, str):
        raise TypeError(f"field {f.name} is annotated {f.type!r}, not as text: its module "
                        f"needs from __future__ import annotations")
    return f.type


def element_of(annotation: str) -> str:
    """``"dict[str, X]" -> "X"``."""
    if not (annotation.startswith("dict[str, ") and annotation.endswith("]")):
        raise TypeError(f"expected a field annotated dict[str, ...], not {annotation!r}")
    return annotation[len("dict[str, "):-1]


class Spec:
    """How one field is stored in a group under ``key`` (its HDF5 name)."""

    name: str | None = None
    """HDF5 name, when it is not the field's name."""

    def check(self, annotation: str) -> None:
        """``TypeError`` if a field with this annotation cannot be stored so."""

    def present(self, group: h5py.Group, key: str) -> bool:
        """Whether the file holds the field (a field with a default may be absent)."""
        with reading(group.name):
            return key in group

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        raise NotImplementedError

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        raise NotImplementedError

    def nested(self, change: Callable[[Layout], Layout]) -> Spec:
        """This spec with every layout it holds replaced by ``change(layout)`` (itself if it
        holds none)."""
        return self


@dataclass(frozen=True)
class Layout:
    """Where every field of one result class is stored in its group (see :func:`layout`).

    Attributes
    ----------
    cls : type
        The dataclass.
    specs : dict of str to Spec
        One per field, in field order.
    derived : callable, optional
        ``item -> {attribute: value}``: attributes for readers of the file (e.g. ``wall_time_s``),
        never read back.
    trajectory : bool
        The item has ``sample(n)``: its samples are stored as datasets too (attribute ``units``).
    """

    cls: type
    specs: dict[str, Spec]
    derived: Callable[[Any], dict[str, Any]] | None = None
    trajectory: bool = False


def layout(cls: type, *, rest: Spec | None = None, derived: Callable[[Any], dict[str, Any]] |
           None = None, trajectory: bool = False, **specs: Spec) -> Layout:
    """The :class:`Layout` of ``cls``: ``specs`` by field name, ``rest`` for the fields not named.

    Annotations are read as written (``"float | None"``, ``"np.ndarray"``): the project's
    modules use ``from __future__ import annotations``.

    Raises
    ------
    TypeError
        A field has no spec, a spec names no field, or a field's annotation cannot be stored as
        its spec says (checked when the module is imported, so a new field cannot be forgotten).
    """
    fields = dataclasses.fields(cls)
    unknown = set(specs) - {f.name for f in fields}
    if unknown:
        raise TypeError(f"{cls.__name__} has no field {sorted(unknown)}")
    table: dict[str, Spec] = {}
    for f in fields:
        spec = specs.get(f.name, rest)
        if spec is None:
            raise TypeError(f"{cls.__name__}.{f.name} has no place in the results file")
        try:
            spec.check(annotation_of(f))
        except TypeError as error:
            raise TypeError(f"{cls.__name__}.{f.name}: {error}") from None
        table[f.name] = spec
    return Layout(cls, table, derived, trajectory)


def write_item(group: h5py.Group, item: Any, table: Layout, samples: int) -> None:
    """Store ``item`` in ``group`` by ``table`` (and its samples, for a trajectory)."""
    for name, spec in table.specs.items():
        spec.write(group, spec.name or name, getattr(item, name), samples)
    if table.derived is not None:
        write_attrs(group, table.derived(item))
    if table.trajectory:
        for key, values in item.sample(samples).items():
            write_dataset(group, key, values).attrs["units"] = ocp.SAMPLE_UNITS[key]


def _has_default(f: dataclasses.Field) -> bool:
    return f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING


def read_item(group: h5py.Group, table: Layout) -> Any:
    """The object stored in ``group`` by ``table``; a field with a default may be absent."""
    values = {}
    for f in dataclasses.fields(table.cls):
        spec = table.specs[f.name]
        key = spec.name or f.name
        if _has_default(f) and not spec.present(group, key):
            continue
        values[f.name] = spec.read(group, key, annotation_of(f))
    with reading(group.name):
        item = table.cls(**values)
    if table.trajectory:
        check_samples(group, item)
    return item


SAMPLE_TOLERANCE = 1e-9
"""A stored sample series must equal its recomputation from the stored decision variables to
this fraction of the series' largest magnitude (:func:`check_samples`)."""


def check_samples(group: h5py.Group, item: Any) -> None:
    """Every sample series of a stored trajectory (:data:`ocp.SAMPLE_UNITS`) present, one float
    value per time of ``t``, and equal to ``item.sample`` at as many times, ``item`` rebuilt
    from the file (to :data:`SAMPLE_TOLERANCE` of the series' scale; NaN where it is NaN):
    a file whose checksum header was dropped (a copy by h5py) and then edited is refused, naming
    the first series that fails. Raises :class:`Damaged`."""
    stored = {}
    for key in ocp.SAMPLE_UNITS:
        where = member_path(group, key)
        with reading(where):
            dataset = _member(group, key, h5py.Dataset)
            if dataset.dtype.kind != "f" or dataset.ndim != 1:
                raise ValueError(f"expected a 1-D float series, found dtype {dataset.dtype} "
                                 f"and shape {dataset.shape}")
            stored[key] = dataset[()]
    count = stored["t"].size
    for key, values in stored.items():
        if values.size != count or count < 2:
            raise Damaged(member_path(group, key), ValueError(
                f"{values.size} samples where t has {count}"))
    with reading(group.name):
        fresh = item.sample(count)
    for key, values in stored.items():
        expected = np.asarray(fresh[key], dtype=float)
        scale = float(np.nanmax(np.abs(expected))) if np.any(np.isfinite(expected)) else 1.0
        same = np.isclose(values, expected, rtol=0.0, atol=SAMPLE_TOLERANCE * max(scale, 1e-300),
                          equal_nan=True)
        if not np.all(same):
            first = int(np.flatnonzero(~same)[0])
            raise Damaged(member_path(group, key), ValueError(
                f"sample {first} is {values[first]!r}, where the stored solution gives "
                f"{expected[first]!r}"))


def write_attrs(group: h5py.Group, values: dict[str, Any]) -> None:
    for key, value in values.items():
        group.attrs[key] = np.nan if value is None else value


def write_dataset(group: h5py.Group, name: str, data: Any) -> h5py.Dataset:
    """Create dataset ``name`` from ``data`` with a Fletcher-32 checksum (chunked storage).

    Text becomes fixed-length UTF-8 strings (variable-length strings cannot be filtered, so
    could not be checksummed); scalars cannot be chunked and are stored without a checksum.
    """
    values = np.asarray(data)
    if values.dtype.kind == "U":
        encoded = [text.encode("utf-8") for text in values.ravel().tolist()]
        text_type = h5py.string_dtype("utf-8", max([1, *map(len, encoded)]))
        values = np.array(encoded, dtype=text_type).reshape(values.shape)
    if values.ndim == 0:
        return group.create_dataset(name, data=values)
    return group.create_dataset(name, data=values, fletcher32=True)


@dataclass(frozen=True)
class Attr(Spec):
    """An attribute of the group (``None`` stored as NaN).

    ``missing(group)``, if given, is the value when the group has no such attribute (the
    layouts of older format versions, :mod:`compare.store.legacy`); without it the attribute
    must be there.
    """

    name: str | None = None
    missing: Callable[[h5py.Group], Any] | None = None

    def check(self, annotation: str) -> None:
        _convert(SCALARS, annotation)

    def present(self, group: h5py.Group, key: str) -> bool:
        with reading(group.name):
            return key in group.attrs

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        write_attrs(group, {key: value})

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        with reading(group.name):
            if self.missing is not None and key not in group.attrs:
                return self.missing(group)
            return _convert(SCALARS, annotation)(group.attrs[key])


@dataclass(frozen=True)
class Data(Spec):
    """A dataset of the group, with constant attributes ``attrs`` (units, names); ``None`` is
    not stored."""

    name: str | None = None
    attrs: Mapping[str, Any] = field(default_factory=dict)

    def check(self, annotation: str) -> None:
        _convert(ARRAYS, annotation)

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        if value is not None:
            write_dataset(group, key, value).attrs.update(self.attrs)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        data = read_array(group, key)
        with reading(member_path(group, key)):
            return _convert(ARRAYS, annotation)(data)


@dataclass(frozen=True)
class Group(Spec):
    """A nested object in a subgroup, stored by its own layout (``None`` is not stored)."""

    table: Layout
    name: str | None = None

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        if value is not None:
            write_item(group.create_group(key), value, self.table, samples)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        return read_item(subgroup(group, key), self.table)

    def nested(self, change: Callable[[Layout], Layout]) -> Spec:
        return dataclasses.replace(self, table=change(self.table))


@dataclass(frozen=True)
class Inline(Spec):
    """A nested object whose fields are stored in this same group, by its own layout."""

    table: Layout

    def present(self, group: h5py.Group, key: str) -> bool:
        return True

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        write_item(group, value, self.table, samples)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        return read_item(group, self.table)

    def nested(self, change: Callable[[Layout], Layout]) -> Spec:
        return dataclasses.replace(self, table=change(self.table))


@dataclass(frozen=True)
class Values(Spec):
    """A ``dict`` of str to values, each stored by ``spec``."""

    spec: Spec

    def check(self, annotation: str) -> None:
        self.spec.check(element_of(annotation))

    def nested(self, change: Callable[[Layout], Layout]) -> Spec:
        return dataclasses.replace(self, spec=self.spec.nested(change))


@dataclass(frozen=True)
class Floats(Spec):
    """A ``dict`` of str to float, as the attributes of a subgroup."""

    def check(self, annotation: str) -> None:
        if annotation != "dict[str, float]":
            raise TypeError(f"expected dict[str, float], not {annotation!r}")

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        write_attrs(group.create_group(key), value)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        sub = subgroup(group, key)
        with reading(sub.name):
            return {k: float(v) for k, v in sub.attrs.items()}


@dataclass(frozen=True)
class Each(Values):
    """A ``dict`` of str to values stored by ``spec``, one entry per key, in a subgroup."""

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        sub = group.require_group(key)
        for name, item in value.items():
            self.spec.write(sub, name, item, samples)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        sub = subgroup(group, key)
        with reading(sub.name):
            names = list(sub.keys())
        return {name: self.spec.read(sub, name, element_of(annotation)) for name in names}


@dataclass(frozen=True)
class Table(Spec):
    """A tuple of one dataclass as one dataset: its numeric fields the columns (attribute
    ``columns``), each text field an attribute with one entry per row."""

    cls: type

    def _columns(self) -> tuple[list[dataclasses.Field], list[dataclasses.Field]]:
        fields = dataclasses.fields(self.cls)
        return ([f for f in fields if f.type != "str"], [f for f in fields if f.type == "str"])

    def check(self, annotation: str) -> None:
        for f in dataclasses.fields(self.cls):
            _convert(SCALARS, annotation_of(f))

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        numbers, texts = self._columns()
        dataset = write_dataset(group, key, np.array([[getattr(row, f.name) for f in numbers]
                                                 for row in value]))
        dataset.attrs["columns"] = [f.name for f in numbers]
        for f in texts:
            dataset.attrs[f.name] = [getattr(row, f.name) for row in value]

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        numbers, texts = self._columns()
        data = read_array(group, key)
        with reading(member_path(group, key)):
            rows = [{f.name: SCALARS[annotation_of(f)](v)
                     for f, v in zip(numbers, row, strict=True)}
                    for row in data]
            for f in texts:
                if f.name not in group[key].attrs and f.default is not dataclasses.MISSING:
                    continue      # a column added later: older files take its default
                for row, v in zip(rows, group[key].attrs[f.name], strict=True):
                    row[f.name] = as_text(v)
            return tuple(self.cls(**row) for row in rows)


class Skip(Spec):
    """Not stored with the object (the file's ``robot/`` and ``step/`` are the first item's)."""

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        pass
