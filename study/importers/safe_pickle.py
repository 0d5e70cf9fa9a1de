"""Reading pickles from outside: numpy arrays and plain containers only, never arbitrary code.

`pickle.load` runs whatever callable a file names; these files come from elsewhere, so `load`
resolves only the globals that rebuild a numpy array (``numpy.core.multiarray._reconstruct``, its
numpy 2 name under ``numpy._core``, ``numpy.ndarray``, ``numpy.dtype``; old numpy pickles name
the first) or a numeric numpy scalar, and refuses every other global, naming the file and what it
asked for. Dicts, lists,
tuples, strings, numbers, booleans and None need no global and load as usual. Arrays of Python
objects are refused too: their elements would be whatever the file says.
"""

from __future__ import annotations

import io
import pickle
from pathlib import Path
from typing import Any

import numpy as np

_RECONSTRUCT = np.ndarray.__reduce__(np.zeros(1))[0]  # numpy's array rebuilder, without its deprecated module path
_SCALAR = np.float64(0).__reduce__()[0]


def _numeric_scalar(dtype: np.dtype, data: bytes | None = None) -> Any:
    """A numpy scalar (a 0-d array value) of a numeric dtype; object scalars are refused."""
    if not isinstance(dtype, np.dtype) or dtype.hasobject or not isinstance(data, bytes):
        raise UnsafePickleError("a numpy scalar of Python objects")
    return _SCALAR(dtype, data)


def _latin1_bytes(text: str, encoding: str = "latin1") -> bytes:
    """How protocol-2 pickles spell bytes (``_codecs.encode(text, 'latin1')``); nothing else is allowed."""
    if not isinstance(text, str) or encoding.replace("-", "").lower() != "latin1":
        raise UnsafePickleError("_codecs.encode beyond latin1 text")
    return text.encode("latin1")


_ALLOWED = {
    ("_codecs", "encode"): _latin1_bytes,
    ("numpy.core.multiarray", "_reconstruct"): _RECONSTRUCT,
    ("numpy._core.multiarray", "_reconstruct"): _RECONSTRUCT,
    ("numpy.core.multiarray", "scalar"): _numeric_scalar,
    ("numpy._core.multiarray", "scalar"): _numeric_scalar,
    ("numpy", "ndarray"): np.ndarray,
    ("numpy", "dtype"): np.dtype,
}


class UnsafePickleError(ValueError):
    """A pickle that asks for more than numpy arrays and plain containers (or is not a pickle)."""


class _Restricted(pickle.Unpickler):
    def __init__(self, data: bytes, source: str) -> None:
        super().__init__(io.BytesIO(data), encoding="latin1")  # latin1: numpy arrays pickled by Python 2
        self.source = source

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _ALLOWED:
            return _ALLOWED[(module, name)]
        raise UnsafePickleError(f"{self.source}: refused to unpickle {module}.{name}; expected numpy arrays and "
                                "plain containers (dict, list, tuple, numbers, text) only")


def _check(value: Any, source: str) -> None:
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise UnsafePickleError(f"{source}: holds an array of Python objects; expected numeric arrays only")
    elif isinstance(value, dict):
        for k, v in value.items():
            _check(k, source)
            _check(v, source)
    elif isinstance(value, (list, tuple, set, frozenset)):
        for v in value:
            _check(v, source)


def loads(data: bytes, source: str = "<bytes>") -> Any:
    """Unpickle ``data`` allowing numpy arrays and plain containers only; UnsafePickleError otherwise."""
    try:
        value = _Restricted(data, source).load()
    except UnsafePickleError as exc:
        text = str(exc)
        raise UnsafePickleError(text if text.startswith(source) else f"{source}: refused {text}; expected numeric "
                                "numpy arrays and plain containers only") from None
    except (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError, IndexError) as exc:
        raise UnsafePickleError(f"{source}: not a readable pickle of numpy arrays ({exc})") from None
    _check(value, source)
    return value


def load(path: Path | str) -> Any:
    """`loads` of a file, naming it in every error."""
    return loads(Path(path).read_bytes(), str(path))
