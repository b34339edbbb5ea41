"""Output of a run: the solver-to-writer contract and the USD and HDF5 writers.

``Frame`` / ``OutputInfo`` / ``LayerInfo`` are what the solver hands over;
``RecorderUSD`` writes a time-sampled USD stage (pxr is imported only when a
recorder is made), ``RecorderHDF5`` an H5MD-like HDF5 file with an XDMF sidecar,
and ``load_h5`` reads such a file back.
"""

from .frame import Frame, LayerInfo, OutputInfo
from .hdf5 import RecorderHDF5, Run, load_h5, write_xdmf
from .usd import RecorderUSD

__all__ = [
    "Frame",
    "LayerInfo",
    "OutputInfo",
    "RecorderHDF5",
    "RecorderUSD",
    "Run",
    "load_h5",
    "write_xdmf",
]
