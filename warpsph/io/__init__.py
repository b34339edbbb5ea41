"""Output of a run: the solver-to-writer contract and the USD and HDF5 writers.

``Frame`` / ``OutputInfo`` / ``LayerInfo`` are what the solver hands over;
``RecorderUSD`` writes a time-sampled USD stage (pxr is imported only when a
recorder is made), ``RecorderHDF5`` an H5MD-like HDF5 file with an XDMF sidecar,
and ``load_h5`` reads such a file back.
"""

from .frame import Frame, LayerInfo, OutputInfo
from .hdf5 import RecorderHDF5, Run, load_h5, write_xdmf
from .usd import RecorderUSD


def open_recorders(info: OutputInfo, h5: str | None = None, usd: str | None = None) -> list:
    """Recorders for the given paths (None: not written); parent folders are created."""
    import os

    out = []
    for path, kind in ((h5, RecorderHDF5), (usd, RecorderUSD)):
        if path:
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            out.append(kind(path, info))
    return out


__all__ = [
    "Frame",
    "LayerInfo",
    "OutputInfo",
    "RecorderHDF5",
    "RecorderUSD",
    "Run",
    "load_h5",
    "open_recorders",
    "write_xdmf",
]
