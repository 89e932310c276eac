"""Reading a scene file: TOML text, the embedded default scene and ``--set`` overrides.

:func:`read_scene` returns the raw tables, the label used in messages and the folder that
relative paths are resolved against; every problem (a missing or unreadable file, invalid TOML,
a bad override) is one :class:`SceneError` line naming the file. What the tables may hold is
:mod:`efn_jax._app._schema`'s to check.

Example:
    >>> text = "[model]\\ntau = 0.1\\n"
    >>> data, source, base = read_scene(text=text, overrides=["model.zeta=0.2"])
    >>> data, source
    ({'model': {'tau': 0.1, 'zeta': 0.2}}, '<scene>')
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from ._keys import SceneError

__all__ = ["default_scene_text", "packaged_scene_text", "parse_override", "read_scene"]


def default_scene_text() -> str:
    """The text of the embedded default scene (``efn_jax/scenes/default.toml``)."""
    return resources.files("efn_jax").joinpath("scenes/default.toml").read_text("utf-8")


def packaged_scene_text(name: str) -> str:
    """The text of a scene packaged in ``efn_jax/scenes`` (``name`` without ``.toml``)."""
    return resources.files("efn_jax").joinpath(f"scenes/{name}.toml").read_text("utf-8")


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"fluid.name=air"`` → ``(["fluid", "name"], "air")``; values are TOML literals.

    A value that is not a TOML literal is taken as a string (``fluid.name=air`` needs no
    quotes); ``output.X=[0.5, 1.0]`` gives a list.

    Raises:
        SceneError: without ``=`` or with an empty key.
    """
    if "=" not in text:
        raise SceneError(f"--set {text!r}: expected KEY=VALUE (e.g. fluid.name=air)")
    key, raw = text.split("=", 1)
    parts = [p.strip() for p in key.strip().split(".")]
    if not parts or any(not p for p in parts):
        raise SceneError(f"--set {text!r}: bad key {key!r} (dotted, e.g. output.t_end)")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return parts, value


def read_scene(path=None, overrides=(), *, text=None, name=None):
    """Parse a scene and apply overrides.

    Args:
        path: the scene file; ``None`` (and no ``text``) reads the embedded default scene.
        overrides: ``"key=value"`` strings (see :func:`parse_override`), applied in order.
        text: TOML text instead of a file (``name`` labels it in messages).

    Returns:
        ``(data, source, base_dir)``: the raw tables, the label used in messages, and the
        folder that relative paths in the scene are resolved against.
    """
    if text is None and path is None:
        text, name = default_scene_text(), name or "default.toml"
    if text is None:
        path = Path(path)
        source = str(path)
        try:
            text = path.read_text("utf-8")
        except FileNotFoundError:
            raise SceneError(f"{source}: scene file not found") from None
        except UnicodeDecodeError as err:
            raise SceneError(
                f"{source}: not a UTF-8 text file (byte 0x{err.object[err.start]:02x} at "
                f"offset {err.start}); save the scene as UTF-8"
            ) from None
        except IsADirectoryError:
            raise SceneError(f"{source}: is a folder, not a scene file") from None
        except OSError as err:
            raise SceneError(f"{source}: cannot read scene file ({err.strerror})") from None
        base = path.resolve().parent
    else:
        source = name or "<scene>"
        base = Path.cwd()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{source}: invalid TOML: {err}") from None
    for item in overrides:
        keys, value = parse_override(item)
        node = data
        for k in keys[:-1]:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                raise SceneError(f"{source}: --set {item}: {k!r} is not a table")
        node[keys[-1]] = value
    return data, source, base
