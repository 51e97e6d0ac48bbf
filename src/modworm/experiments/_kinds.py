"""Field kinds of a run specification for names, files, values and tables (private).

The kinds of :mod:`modworm.experiments._validate` (how a field is read, checked and
written back) for neuron names, file paths and dataset names, lists of scalars and
strings, the ``[output.plots]`` table and the parameter tables of ``[model]``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from modworm.experiments._validate import (
    BASE_DIR,
    Kind,
    Number,
    _number,
    closest,
    join,
    renamed_keys,
    spec_error,
    unknown_key,
)

__all__ = [
    "ChannelParameters",
    "FilePath",
    "NameOrFile",
    "Names",
    "Parameters",
    "PathTable",
    "Scalars",
    "Strings",
    "Windows",
]


class Names(Kind):
    """Neuron names: a list of strings (or one string, ``"AVAL,AVAR"`` split at commas)."""

    def __init__(self, *, allow_empty: bool = False):
        self.allow_empty = allow_empty
        self.text = "a list of neuron names"
        self.example = '["AVAL", "AVAR"]'

    def convert(self, value, key):
        if isinstance(value, str):
            value = [v.strip() for v in value.split(",") if v.strip()]
        if not isinstance(value, list | tuple) or not all(
            isinstance(v, str) and v.strip() for v in value
        ):
            raise self.fail(key, value)
        names = tuple(v.strip() for v in value)
        if not names and not self.allow_empty:
            raise self.fail(key, value, "must name at least one neuron")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise self.fail(key, value, f"names {dup} more than once", fix="list each neuron once")
        return names

    def dump(self, value):
        return list(value)


def resolve_path(text: str) -> str:
    """``text`` as a path read against the spec file's folder (when reading a file)."""
    p = Path(os.path.expanduser(text))
    base = BASE_DIR.get()
    if not p.is_absolute() and base is not None:
        p = base / p
    return str(p)


class FilePath(Kind):
    """A path to a file with one of ``suffixes`` (existence is checked at build)."""

    def __init__(self, suffixes: Sequence[str], what: str = "file"):
        self.suffixes = tuple(suffixes)
        self.text = f"a path to a {what} ({' or '.join(self.suffixes)})"
        self.example = f'"{what.split()[0]}{self.suffixes[0]}"'

    def convert(self, value, key):
        if not isinstance(value, str) or not value.strip():
            raise self.fail(key, value)
        if not value.lower().endswith(self.suffixes):
            raise self.fail(key, value, f"must end in {' or '.join(self.suffixes)}")
        return resolve_path(value)


class NameOrFile(Kind):
    """A packaged dataset by name, or a ``.npz`` file (e.g. a connectome)."""

    def __init__(self, names: Sequence[str], what: str):
        self.names = tuple(names)
        self.what = what
        self.text = f"a {what} name ({', '.join(repr(n) for n in self.names)}) or a FILE.npz"
        self.example = f'"{self.names[0]}"'

    def convert(self, value, key):
        if not isinstance(value, str) or not value.strip():
            raise self.fail(key, value)
        if value in self.names:
            return value
        if value.lower().endswith(".npz"):
            return resolve_path(value)
        raise spec_error(
            key,
            f"{value!r} is neither a {self.what} name nor a .npz file",
            allowed=", ".join(repr(n) for n in self.names) + ", or a path to FILE.npz",
            near=closest(value, self.names),
            fix=f"write e.g. {key} = {self.example}",
        )


class Scalars(Kind):
    """A non-empty list of strings, numbers or booleans (sweep values)."""

    text = "a non-empty list of values (strings, numbers or true/false)"
    example = "[0.3, 0.5, 0.8]"

    def convert(self, value, key):
        if not isinstance(value, list | tuple) or not value:
            raise self.fail(key, value)
        for i, v in enumerate(value):
            if not isinstance(v, str | int | float | bool):
                raise self.fail(f"{key}[{i}]", v)
        return tuple(value)

    def dump(self, value):
        return list(value)


class Strings(Kind):
    """A list of strings (free text, e.g. notes)."""

    text = "a list of strings"
    example = '["..."]'

    def convert(self, value, key):
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
            raise self.fail(key, value)
        return tuple(value)

    def dump(self, value):
        return list(value)


class PathTable(Kind):
    """A table ``name = "FILE"`` with names from ``options`` (e.g. plots)."""

    def __init__(self, options: Sequence[str], suffixes: Sequence[str]):
        self.options = tuple(options)
        self.path = FilePath(suffixes, "plot file")
        self.text = f'a table of {", ".join(self.options)} = "FILE"'
        self.example = '{ raster = "raster.png" }'

    def convert(self, value, key):
        value = self.table(value, key)
        out = []
        for name, path in value.items():
            if name not in self.options:
                raise unknown_key(join(key, name), name, self.options)
            out.append((name, self.path.convert(path, join(key, name))))
        return tuple(out)

    def dump(self, value):
        return dict(value)


class Parameters(Kind):
    """A table of parameter overrides ``name = number | [numbers] | "text"``.

    The names are checked by the owning section (they depend on the module chosen);
    old names of ``renamed`` (old → new names by the dotted key of the table) are read
    as the new ones, with a deprecation warning.
    """

    text = "a table of parameter overrides, name = value"
    example = "{ gap_conductance_nS = 0.1 }"

    def __init__(self, renamed: Mapping[str, Mapping[str, str]] | None = None):
        self.renamed = {} if renamed is None else renamed  # read by key: it may load lazily

    def convert(self, value, key):
        value = renamed_keys(self.table(value, key), key, self.renamed.get(key, {}))
        out = []
        for name, v in value.items():
            k = join(key, name)
            if isinstance(v, list | tuple):
                v = tuple(Number().convert(x, f"{k}[{i}]") for i, x in enumerate(v))
            elif isinstance(v, str):
                pass
            elif _number(v) is not None:
                v = v if isinstance(v, int) and not isinstance(v, bool) else float(v)
            else:
                raise spec_error(k, "must be a number, a list of numbers or a string", got=v)
            out.append((str(name), v))
        return tuple(out)

    def dump(self, value):
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in value}


class ChannelParameters(Kind):
    """Channel parameters by preset: ``PRESET = { capacitance_nF = number,
    CHANNEL = { FIELD = number } }`` (``[model.channel_parameters]``).

    Stored as nested pairs ``((preset, ((key, number | ((field, number), ...)), ...)), ...)``.
    Only the shape and the numbers are checked here; the names are checked by the owning
    section (they depend on the presets). Old field names of ``renamed`` (old → new by
    the dotted key of the channel's table) are read as the new ones, with a deprecation
    warning.
    """

    text = "a table of presets, each with capacitance_nF = number and CHANNEL = { FIELD = number }"
    example = "{ AVL = { shl1 = { g_nS = 0.0 } } }"

    def __init__(self, renamed: Mapping[str, Mapping[str, str]] | None = None):
        self.renamed = {} if renamed is None else renamed  # read by key: it may load lazily

    def convert(self, value, key):
        value = self.table(value, key)
        out = []
        for preset, table in value.items():
            pk = join(key, str(preset))
            if isinstance(table, tuple):
                table = dict(table)
            if not isinstance(table, Mapping):
                raise spec_error(
                    pk,
                    "must be a table of the preset's parameters",
                    got=table,
                    fix=f"write e.g. {pk}.capacitance_nF = 1e-5 or "
                    f"{pk}.CHANNEL = {{ FIELD = ... }}",
                )
            entries = []
            for name, v in table.items():
                k = join(pk, str(name))
                if isinstance(v, tuple):
                    v = dict(v)
                if isinstance(v, Mapping):
                    v = renamed_keys(v, k, self.renamed.get(k, {}))
                    v = tuple((str(f), Number().convert(x, join(k, str(f)))) for f, x in v.items())
                else:
                    v = Number().convert(v, k)
                entries.append((str(name), v))
            out.append((str(preset), tuple(entries)))
        return tuple(out)

    def dump(self, value):
        return {
            preset: {k: (dict(v) if isinstance(v, tuple) else v) for k, v in entries}
            for preset, entries in value
        }


class Windows(Kind):
    """Time windows ``[[start_s, end_s], ...]`` (s): in time order, each start < end, not
    overlapping (a protocol's ``windows_s``)."""

    text = "a list of [start_s, end_s] pairs in seconds, in time order, not overlapping"
    example = "[[0.0, 2.5], [4.0, 1e9]]"

    def convert(self, value, key):
        if not isinstance(value, list | tuple) or not value:
            raise self.fail(key, value)
        out: list[tuple[float, float]] = []
        for i, w in enumerate(value):
            pair = [_number(x) for x in w] if isinstance(w, list | tuple) else None
            if pair is None or len(pair) != 2 or None in pair or not pair[0] < pair[1]:
                raise self.fail(
                    f"{key}[{i}]", w, "must be [start_s, end_s] with start_s < end_s"
                )
            if out and pair[0] < out[-1][1]:
                raise self.fail(
                    f"{key}[{i}]", w, f"starts before window {i - 1} ends",
                    fix="list the windows in time order, not overlapping",
                )  # fmt: skip
            out.append((float(pair[0]), float(pair[1])))
        return tuple(out)

    def dump(self, value):
        return [list(w) for w in value]
