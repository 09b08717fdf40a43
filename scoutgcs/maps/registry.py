"""Where map sources are looked up: file suffixes and ``scheme:`` names, each owned by one module.

A loader module calls :func:`register_suffix` / :func:`register_scheme` when imported, so adding a
source touches only its own file (the trimesh ``exchange`` pattern).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

from scoutgcs.config import MAP_WHOLE_READ_MAX_BYTES, MAP_WHOLE_READ_SUFFIXES
from scoutgcs.errors import MapError
from scoutgcs.inputs import check_regular_file
from scoutgcs.maps.base import ObstacleMap

FileLoader = Callable[[Path, "float | None"], ObstacleMap]
"""Reads one file; the float is the requested resolution in metres (None: the source's own)."""
SchemeLoader = Callable[[str, "float | None"], ObstacleMap]
"""Builds a map from the text after ``scheme:`` (a name and ``?key=value&...`` options)."""

OptionsLoader = Callable[[Path, "float | None", str], ObstacleMap]
"""Reads one file with the ``key=value&...`` options after its name (``city.obj?margin=20``)."""

_SUFFIX_LOADERS: dict[str, FileLoader] = {}
_OPTIONS_LOADERS: dict[str, OptionsLoader] = {}
_SCHEME_LOADERS: dict[str, SchemeLoader] = {}


def register_suffix_with_options(suffixes: tuple[str, ...], loader: OptionsLoader) -> None:
    """Like :func:`register_suffix`, for a loader that takes options after the file name."""

    def without_options(path: Path, resolution_m: float | None) -> ObstacleMap:
        return loader(path, resolution_m, "")

    for suffix in suffixes:
        _OPTIONS_LOADERS[suffix.lower()] = loader
        _SUFFIX_LOADERS[suffix.lower()] = without_options


def parse_options(query: str, where: str) -> dict[str, str]:
    """``key=value&...`` as a dict; a malformed or repeated option is a MapError naming where."""
    options: dict[str, str] = {}
    for part in filter(None, query.split("&")):
        key, sep, value = part.partition("=")
        if not sep or not key:
            raise MapError(f"{where}: option {part!r} is not key=value")
        if key in options:
            raise MapError(f"{where}: option {key!r} given twice")
        options[key] = value
    return options


def split_options(source: str) -> tuple[str, str]:
    """``"city.obj?margin=20"`` -> ``("city.obj", "margin=20")``; a file named with a ``?`` stays
    whole. The options travel with the source, so path files that name it keep them."""
    if "?" not in source:
        return source, ""
    try:
        whole_is_file = Path(source).is_file()
    except OSError:  # a name too long for the OS: load_map reports it
        whole_is_file = False
    if whole_is_file:
        return source, ""
    name, _, query = source.rpartition("?")
    return name, query


def register_suffix(suffixes: tuple[str, ...], loader: FileLoader) -> None:
    """Make ``load_map`` read files ending in any of ``suffixes`` (".npz", lower case)."""
    for suffix in suffixes:
        _SUFFIX_LOADERS[suffix.lower()] = loader


def register_scheme(scheme: str, loader: SchemeLoader) -> None:
    """Make ``load_map("scheme:...")`` call ``loader`` with the text after the colon."""
    _SCHEME_LOADERS[scheme] = loader


def supported_suffixes() -> tuple[str, ...]:
    return tuple(sorted(_SUFFIX_LOADERS))


def load_map(source: str | Path, *, resolution_m: float | None = None) -> ObstacleMap:
    """Load an obstacle map from a file (chosen by suffix) or a ``builtin:`` name.

    ``resolution_m`` is the cell size for sources without one of their own (meshes, ``.npy``,
    ``.png``, built-ins); a grid file that states a different one is refused rather than resampled.
    Raises :class:`~scoutgcs.errors.MapError` (one line naming the source) for anything unusable.
    """
    if resolution_m is not None and not (math.isfinite(resolution_m) and resolution_m > 0):
        raise MapError(
            f"{source}: resolution must be a positive number of metres, got {resolution_m}"
        )
    text = str(source)
    if not isinstance(source, Path):
        scheme, sep, rest = text.partition(":")
        if sep and scheme in _SCHEME_LOADERS:
            return _SCHEME_LOADERS[scheme](rest, resolution_m)
    name, query = split_options(text)
    path = Path(name)
    try:
        is_dir = path.is_dir()
    except OSError as exc:  # e.g. a file name too long
        raise MapError(f"{_short(text)}: cannot read map ({exc.strerror})") from None
    if query:
        options_loader = _OPTIONS_LOADERS.get(path.suffix.lower())
        if options_loader is None:
            raise MapError(
                f"{text}: options after '?' are read only for meshes "
                f"({', '.join(sorted(_OPTIONS_LOADERS))}), not {path.suffix or 'this file'}"
            )
        _check_map_file(path)
        return options_loader(path, resolution_m, query)
    if is_dir:
        raise MapError(f"{path}: is a directory; expected a map file or builtin:NAME")
    loader = _SUFFIX_LOADERS.get(path.suffix.lower())
    if loader is None:
        known = ", ".join(supported_suffixes())
        schemes = ", ".join(f"{s}:" for s in sorted(_SCHEME_LOADERS))
        raise MapError(
            f"{path}: unknown map type {path.suffix or '(no suffix)'!r}; expected one of {known}"
            f" or {schemes}NAME"
        )
    _check_map_file(path)
    return loader(path, resolution_m)


def check_map_source(source: str | Path) -> None:
    """For a map source naming a file: a regular file within the size limit for its kind.

    For the loaders outside this registry too (georeferenced maps are routed, not loaded here):
    called before anything opens the file. Scheme sources and missing files are left to them.
    """
    text = str(source)
    scheme, sep, _rest = text.partition(":")
    if sep and scheme in _SCHEME_LOADERS and not isinstance(source, Path):
        return
    path = Path(split_options(text)[0]) if not isinstance(source, Path) else source
    try:
        exists = os.path.lexists(path)
    except (OSError, ValueError):
        return
    if exists and not path.is_dir():
        _check_map_file(path)


def _check_map_file(path: Path) -> None:
    """A regular file (a FIFO would block the loader's open), and within the size limit for a
    kind that is read whole."""
    if not path.exists():
        raise MapError(f"{path}: map file not found")
    whole = path.suffix.lower() in MAP_WHOLE_READ_SUFFIXES
    check_regular_file(
        path, error=MapError, what="map", max_bytes=MAP_WHOLE_READ_MAX_BYTES if whole else None
    )


def _short(text: str) -> str:
    """A path for a one-line message: a name of thousands of characters is cut."""
    return text if len(text) <= MESSAGE_PATH_CHARS else f"{text[:MESSAGE_PATH_CHARS]}..."


MESSAGE_PATH_CHARS = 120


def resolve_map_source(source: str, base_dir: Path | None) -> str:
    """A map source named in a file: scheme names (``builtin:...``) as they are, relative file
    paths against ``base_dir`` (the folder of the scenario or path file that names them)."""
    scheme, sep, _rest = source.partition(":")
    if sep and scheme in _SCHEME_LOADERS:
        return source
    name, query = split_options(source)
    path = Path(name).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    return str(path) + (f"?{query}" if query else "")
