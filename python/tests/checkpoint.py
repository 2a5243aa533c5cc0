"""An independent reader of cardiomech checkpoints (`docs/outputs.md`, format version 1),
written from the documented layout, for comparing the bindings' fields with the CLI's."""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt


def read(path: Path) -> tuple[dict[str, Any], dict[str, npt.NDArray[np.float64]]]:
    """The metadata and the named arrays of the checkpoint at `path`."""
    data = path.read_bytes()
    assert data[:8] == b"CMCHKPT\0"
    version, _reserved, length, meta_len = struct.unpack_from("<IIQQ", data, 8)
    assert version == 1 and length == len(data)
    offset = 32
    meta = json.loads(data[offset : offset + meta_len])
    offset += meta_len
    (count,) = struct.unpack_from("<Q", data, offset)
    offset += 8
    arrays: dict[str, npt.NDArray[np.float64]] = {}
    for _ in range(count):
        (name_len,) = struct.unpack_from("<Q", data, offset)
        offset += 8
        name = data[offset : offset + name_len].decode()
        offset += name_len
        (n,) = struct.unpack_from("<Q", data, offset)
        offset += 8
        arrays[name] = np.frombuffer(data, dtype="<f8", count=n, offset=offset).copy()
        offset += 8 * n
    return meta, arrays
