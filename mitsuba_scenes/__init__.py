"""mitsuba_scenes: turn a walker Motion frame into a renderer-neutral scene, a Mitsuba dict or a NumPy reference image.

Data flows one way: ``walker.Motion`` -> :func:`describe` -> :class:`FrameScene` -> :func:`scene_dict`
(Mitsuba 3, ``scalar_rgb``) or ``reference.render`` (independent NumPy ray tracer). Importing this package
does not import mitsuba: names are resolved on first use.
"""

from __future__ import annotations

import importlib

__all__ = ["scene_dict", "figure_shapes", "describe", "Camera", "FrameScene", "Floor", "reference",
           "render_sequence", "Sweep", "ViewShot", "OrbitShot", "load_sweep"]

# public name -> (module, attribute or None for the module itself)
_LAZY = {
    "describe": (".scene", "describe"),
    "Camera": (".cameras", "Camera"),
    "FrameScene": (".scene", "FrameScene"),
    "Floor": (".scene", "Floor"),
    "reference": (".reference", None),
    "render_sequence": (".render", "render_sequence"),
    "Sweep": (".sweeps", "Sweep"),
    "ViewShot": (".sweeps", "ViewShot"),
    "OrbitShot": (".sweeps", "OrbitShot"),
    "load_sweep": (".sweeps", "load_sweep"),
}


def scene_dict(motion, frame: int, view="45", width: int = 640, height: int = 480, floor: bool = True,
               **options) -> dict:
    """A ``mi.load_dict`` dict of frame ``frame`` of ``motion``.

    Equals ``mitsuba.scene_dict_from(describe(motion, frame, view, width, height, floor, **options))``; see
    :func:`mitsuba_scenes.scene.describe` for the parameters and the ValueErrors it raises.
    """
    from .mitsuba import scene_dict_from
    from .scene import describe as _describe

    return scene_dict_from(_describe(motion, frame, view, width, height, floor, **options))


def figure_shapes(motion, frame: int, **options) -> dict:
    """Only the figure's shapes of frame ``frame`` (16 shapegroups with their BSDFs + 16 instances).

    A dict fragment to merge into a user's own Mitsuba scene dict; ``options`` may carry ``colors``.
    """
    from .mitsuba import figure_shapes as _figure_shapes

    return _figure_shapes(motion, frame, **options)


def __getattr__(name: str):
    if name in _LAZY:
        module_name, attr = _LAZY[name]
        module = importlib.import_module(module_name, __name__)
        value = module if attr is None else getattr(module, attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
