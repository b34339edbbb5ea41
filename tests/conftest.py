"""Shared pytest setup for the warpsph unit tests.

- Warp's kernel cache goes to ``<repo>/.cache/warp`` (git-ignored) unless the
  caller set ``WARP_CACHE_PATH``; it must be set before ``import warp``, so
  compiled modules are reused across pytest runs (the first compile of a module
  takes seconds on CPU, a cached load milliseconds).
- Warp is initialised once, with only warnings logged.
- ``device``: parametrize a test over "cpu" and, when CUDA is available,
  "cuda:0", so that every kernel is checked on every device of the machine.
"""

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
os.environ.setdefault("WARP_CACHE_PATH", str(REPO / ".cache" / "warp"))

import pytest  # noqa: E402
import warp as wp  # noqa: E402

wp.config.log_level = wp.LOG_WARNING
wp.init()

# WARPSPH_TEST_DEVICES="cuda:0" restricts the fixture (the GPU machine has no CPU compiler).
_env = os.environ.get("WARPSPH_TEST_DEVICES")
DEVICES = _env.split(",") if _env else ["cpu"] + (["cuda:0"] if wp.is_cuda_available() else [])


def load_script(path: Path):
    """Import a script of benchmarks/ or examples/ (not a package) as a module."""
    import importlib.util  # noqa: PLC0415

    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(params=DEVICES)
def device(request):
    """A Warp device name: "cpu", and "cuda:0" where CUDA is available."""
    return request.param
