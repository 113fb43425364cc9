"""Load HOIST's ``.npy`` files without letting a pickle run code.

HOIST stores its per-frame data as numpy *object* arrays, which ``np.save`` writes as a
pickle after the ``.npy`` header. ``np.load(allow_pickle=True)`` would call whatever
callable the pickle names, so a tampered file could run arbitrary code on load.

:func:`load_npy` parses the ``.npy`` header with numpy's own format helpers and, for
object arrays, unpickles the payload with :class:`RestrictedUnpickler`, which resolves
only the handful of globals numpy needs to rebuild arrays, dtypes and scalars (under both
the numpy 1.x ``numpy.core`` and numpy 2.x ``numpy._core`` module names) plus a few
harmless builtins (``set``, ``frozenset``, ``complex``) and, for protocol-2 pickles of
``bytes``, ``_codecs.encode`` restricted to latin-1. Lists, dicts, tuples, strings,
bytes, numbers, booleans and ``None`` need no global at all. Any other global stops
loading with :class:`UnsafePickleError` *before* it is called: the refusal happens in
``find_class``, i.e. when the name is looked up, so nothing from the file has run.
"""

from __future__ import annotations

import importlib
import io
import pickle
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.lib import format as npy_format

#: (module, name) globals a numpy object-array pickle may name -> (module, attribute) to
#: resolve it from in the running numpy. Both numpy 1.x and 2.x spellings are accepted.
_NUMPY_CORE = "numpy._core" if hasattr(np, "_core") else "numpy.core"
_ALLOWED: dict[tuple[str, str], tuple[str, str]] = {
    ("numpy", "ndarray"): ("numpy", "ndarray"),
    ("numpy", "dtype"): ("numpy", "dtype"),
    ("builtins", "set"): ("builtins", "set"),
    ("builtins", "frozenset"): ("builtins", "frozenset"),
    ("builtins", "complex"): ("builtins", "complex"),
}
for _core in ("numpy.core", "numpy._core"):
    _ALLOWED[(f"{_core}.multiarray", "_reconstruct")] = (
        f"{_NUMPY_CORE}.multiarray",
        "_reconstruct",
    )
    _ALLOWED[(f"{_core}.multiarray", "scalar")] = (f"{_NUMPY_CORE}.multiarray", "scalar")
    _ALLOWED[(f"{_core}.numeric", "_frombuffer")] = (f"{_NUMPY_CORE}.numeric", "_frombuffer")

#: Largest ``.npy`` header accepted [bytes]; numpy's own limit for untrusted files.
_MAX_HEADER = 10_000


def _latin1_bytes(text: str, encoding: str = "latin1") -> bytes:
    """Stand-in for ``_codecs.encode``, which protocol-2 pickles use for ``bytes``; only the
    latin-1 codec they use is accepted, so no other codec can be looked up."""
    if encoding.replace("-", "").replace("_", "").lower() not in ("latin1", "iso88591"):
        raise UnsafePickleError(f"refusing _codecs.encode with codec {encoding!r}")
    return text.encode("latin1")


class UnsafePickleError(pickle.UnpicklingError):
    """The file's pickle names a global outside the allow-list; nothing from it was run."""


class NpyFormatError(ValueError):
    """The file is not a readable ``.npy`` file (bad magic, header or payload)."""


class RestrictedUnpickler(pickle.Unpickler):
    """A :class:`pickle.Unpickler` that resolves only numpy array/dtype/scalar helpers.

    :param file: binary stream positioned at the start of the pickle.
    :param source: name used in error messages (usually the file path).
    """

    def __init__(self, file: BinaryIO, source: str = "<stream>") -> None:
        super().__init__(file, encoding="latin1")  # latin1: numpy's py2-pickle convention
        self._source = source

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) == ("_codecs", "encode"):
            return _latin1_bytes
        target = _ALLOWED.get((module, name))
        if target is None:
            raise UnsafePickleError(
                f"{self._source}: refusing to load: the pickle asks for {module}.{name}, "
                "which is not a numpy array, dtype or scalar helper nor a plain container; "
                "the file may have been tampered with (nothing from it was run)"
            )
        return getattr(importlib.import_module(target[0]), target[1])


def loads_restricted(data: bytes, source: str = "<bytes>") -> Any:
    """Unpickle ``data`` with :class:`RestrictedUnpickler`.

    :raises UnsafePickleError: on a global outside the allow-list.
    :raises NpyFormatError: on a truncated or corrupt pickle.
    """
    try:
        return RestrictedUnpickler(io.BytesIO(data), source).load()
    except UnsafePickleError:
        raise
    except (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError) as exc:
        raise NpyFormatError(f"{source}: corrupt pickle payload: {exc}") from exc


def _read_header(f: BinaryIO, source: str) -> tuple[tuple[int, ...], bool, np.dtype[Any]]:
    try:
        version = npy_format.read_magic(f)
        if version == (1, 0):
            return npy_format.read_array_header_1_0(f, max_header_size=_MAX_HEADER)
        if version == (2, 0):
            return npy_format.read_array_header_2_0(f, max_header_size=_MAX_HEADER)
        raise ValueError(f"unsupported .npy format version {version}")
    except ValueError as exc:
        raise NpyFormatError(f"{source}: not a readable .npy file: {exc}") from exc


def load_npy(path: str | Path) -> Any:
    """Load one ``.npy`` file; object arrays go through the restricted unpickler.

    :returns: the stored array (an ``ndarray``; for HOIST files usually a 1-D object
        array whose elements are lists, dicts and arrays).
    :raises FileNotFoundError: when the file is missing.
    :raises UnsafePickleError: when the pickle names anything but numpy helpers.
    :raises NpyFormatError: when the file is not a valid ``.npy`` file.
    """
    path = Path(path)
    source = str(path)
    with path.open("rb") as f:
        shape, fortran, dtype = _read_header(f, source)
        if not dtype.hasobject:
            try:
                f.seek(0)
                return npy_format.read_array(f, allow_pickle=False)
            except ValueError as exc:
                raise NpyFormatError(f"{source}: bad array payload: {exc}") from exc
        payload = f.read()
    array = loads_restricted(payload, source)
    if not isinstance(array, np.ndarray):
        raise NpyFormatError(
            f"{source}: header promises an object array but the pickle holds a "
            f"{type(array).__name__}"
        )
    if array.shape != tuple(shape):
        raise NpyFormatError(f"{source}: header shape {shape} but payload shape {array.shape}")
    del fortran  # the pickled array carries its own memory order
    return array
