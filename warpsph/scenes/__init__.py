"""Built-in scenes: TOML files shipped with the package (``warpsph list`` / ``show``)."""

from __future__ import annotations

import os
from importlib import resources

from ..config import Scene, load_scene
from ..params import ConfigError


def builtin_names() -> list[str]:
    """Names of the built-in scenes, sorted."""
    return sorted(p.name[:-5] for p in resources.files(__name__).iterdir() if p.name.endswith(".toml"))


def builtin_text(name: str) -> str:
    """The TOML text of a built-in scene."""
    if name not in builtin_names():
        raise ConfigError(f"scene {name!r}: no such built-in scene; built-in: {', '.join(builtin_names())}")
    return resources.files(__name__).joinpath(name + ".toml").read_text(encoding="utf-8")


def builtin_scene(name: str) -> Scene:
    """A built-in scene by name, validated."""
    return load_scene(builtin_text(name), is_text=True)


def resolve_scene(name_or_path: str) -> Scene:
    """A built-in scene name or a path to a TOML scene file."""
    if os.path.exists(name_or_path):
        return load_scene(name_or_path)
    if name_or_path in builtin_names():
        return builtin_scene(name_or_path)
    raise ConfigError(f"scene {name_or_path!r}: neither a file nor a built-in scene "
                      f"(built-in: {', '.join(builtin_names())})")
