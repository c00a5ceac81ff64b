"""Deterministic .npz files: the same arrays give the same bytes (reproducible outputs)."""

from __future__ import annotations

import io
import zipfile

import numpy as np


def deterministic_npz(arrays: dict[str, np.ndarray]) -> bytes:
    """The bytes of an .npz (deflated, no pickles) holding ``arrays`` under their names, in order.

    Unlike :func:`numpy.savez` the output depends only on the arrays: numpy.savez stamps the
    current time into the zip; a fixed date keeps output bytes reproducible.
    """
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in arrays.items():
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            b = io.BytesIO()
            np.lib.format.write_array(b, np.asanyarray(arr), allow_pickle=False)
            zf.writestr(info, b.getvalue())
    return buf.getvalue()
