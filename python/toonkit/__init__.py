"""toonkit: cel-shaded (toon) rendering of 3D scenes, scripted from Python.

    import toonkit
    scene = toonkit.Scene.load("scene.gltf")         # or toonkit.Scene.teapot()
    style = toonkit.Style.load("style.json")         # or toonkit.Style({...})
    frame = toonkit.render(scene, style, width=640, height=480, ssaa=2)
    frame.image          # numpy (H, W, 4) float32, linear, a view (no copy)
    frame.aov("Z")       # numpy view of one channel
    frame.stats          # dict: stage times, counters, skips, the pass graph
    frame.write("out.png"); frame.write_aovs("out.exr")
    toonkit.plugins()    # list of PluginInfo dicts: name, kind, path, parameters
    toonkit.register_edge("mine", reads=["Z"], fn=lambda ch, p: ...)
    toonkit.compare("ours.png", "ref.png", mode="lines")

Errors from the library raise toonkit.Error (a RuntimeError) with exactly the
message the `toonkit` command prints; bad values given from Python (a wrong
array, an out-of-range camera field) raise ValueError.
"""

import numbers as _numbers

from ._toonkit import (  # noqa: F401  (re-exported)
    Camera,
    Error,
    Frame,
    Instance,
    Light,
    Material,
    Mesh,
    PluginError,
    Scene,
    Style,
    Texture,
    __version__,
    channel_groups,
    channels_of,
    compare,
    frame_numbers,
    plugin_scan_errors,
    render,
)
from . import _toonkit

__all__ = [
    "Camera", "Error", "Frame", "Instance", "Light", "Material", "Mesh", "PluginError", "PluginInfo",
    "Scene", "Style", "Texture", "channel_groups", "channels_of", "compare", "frame_numbers", "load_plugin",
    "plugin", "plugin_scan_errors", "plugins", "register_edge", "register_shader", "render", "render_sequence",
]


class PluginInfo(dict):
    """A plugin's description: a dict (name, kind, output, path, doc, parameters,
    tiled) whose keys also read as attributes (info.name, info.parameters)."""

    def __getattr__(self, key):
        try:
            return self[key]
        except KeyError:
            raise AttributeError(key) from None

    def __repr__(self):
        kind = self["kind"] + (", " + self["output"] if "output" in self else "")
        names = ", ".join(p["name"] for p in self["parameters"])
        return f"<toonkit plugin '{self['name']}' ({kind}) from {self['path']}: parameters [{names}]>"


def plugins():
    """Every known plugin, as a list of PluginInfo: the built-in plugin folder,
    TOONKIT_PLUGIN_PATH, the ones loaded by path and the ones registered from
    Python, sorted by name. Files refused while scanning are listed by
    plugin_scan_errors()."""
    return [PluginInfo(d) for d in _toonkit.plugins()]


def plugin(name):
    """The PluginInfo of one plugin, by name; KeyError when there is none."""
    for info in plugins():
        if info["name"] == name:
            return info
    raise KeyError(f"unknown plugin '{name}'; known: {', '.join(p['name'] for p in plugins())}")


def load_plugin(path):
    """Loads a plugin library (toonkit_NAME.so) by path and returns its
    PluginInfo. Raises toonkit.Error naming the file when it is not a loadable
    toonkit plugin of this ABI version, or when its name is taken."""
    return PluginInfo(_toonkit.load_plugin(path))


_TYPE_NAMES = tuple(_toonkit.param_type_names())


def _infer_type(default, choices):
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, _numbers.Integral):
        return "int choice" if choices else "int"
    if isinstance(default, _numbers.Real):
        return "float"
    if isinstance(default, str):
        return "enum" if choices else "string"
    if isinstance(default, (list, tuple)):
        if default and all(isinstance(s, (list, tuple)) and len(s) == 2 for s in default):
            return "ramp"
        return "float list"
    raise ValueError(f"cannot tell a parameter type from the default {default!r}; give 'type'")


def _normalize_params(plugin_name, params):
    """Parameter declarations as the module expects them: a list of dicts with
    every field. `params` maps a name to a default value (the type follows
    from it) or to a dict with any of: type, default, min, max, min_exclusive,
    choices, doc, required."""
    if params is None:
        return []
    if not isinstance(params, dict):
        raise TypeError(f"plugin '{plugin_name}': params must be a dict of name -> default or declaration")
    out = []
    for name, decl in params.items():
        if not isinstance(decl, dict):
            decl = {"default": decl}
        unknown = set(decl) - {"type", "default", "min", "max", "min_exclusive", "choices", "doc", "required"}
        if unknown:
            raise ValueError(f"plugin '{plugin_name}': parameter '{name}': unknown keys {sorted(unknown)}")
        default = decl.get("default")
        if hasattr(default, "tolist"):  # a numpy scalar or array
            default = default.tolist()
        required = bool(decl.get("required", False))
        if default is None and not required:
            raise ValueError(f"plugin '{plugin_name}': parameter '{name}' needs a default or required=True")
        choices = list(decl.get("choices", []))
        ptype = decl.get("type") or _infer_type(default, choices)
        if ptype not in _TYPE_NAMES:
            raise ValueError(f"plugin '{plugin_name}': parameter '{name}': unknown type '{ptype}' "
                             f"(expected one of {', '.join(_TYPE_NAMES)})")
        out.append({
            "name": str(name), "type": ptype, "default": default,
            "min": decl.get("min"), "max": decl.get("max"),
            "min_exclusive": bool(decl.get("min_exclusive", False)),
            "choices": choices, "doc": str(decl.get("doc", "")), "required": required,
        })
    return out


def register_edge(name, reads, fn, params=None, doc=""):
    """Registers an image-space edge detector written in Python; returns its PluginInfo.

    name    the plugin name, used as {"plugin": name, ...} in a style's "edges"
    reads   the channel groups it reads ("Z", "N", "Nv", "albedo", "uv", "id", "A"), or a
            function params -> list of groups (when what it reads depends on a parameter)
    fn      fn(channels, params) -> (H, W) C-contiguous float32 array of edge strengths in
            [0, 1]. `channels` maps each channel of the groups read ("Z", "N.X", ...) to a
            read-only (H, W) float32 view of the G-buffer (no copy; Z is inf on the
            background); `params` holds the validated parameter values. H and W are the
            working size: the output size times ssaa.
    params  the parameter table: {name: default} or {name: {"default", "min", "max",
            "min_exclusive", "choices", "doc", "type", "required"}}; "choices" with a str
            default make an "enum", with an int default an "int choice" (one of those
            integers); style files are checked against it exactly as for a C++ plugin.
    doc     one line, shown by plugins().

    The registry, style validation and plugins() then treat it like a C++ plugin. It is
    called once per frame with the whole frame, holding the GIL. An exception raised in fn
    reaches render()'s caller as toonkit.PluginError naming the plugin (the original is its
    __cause__); a wrong array (dtype, shape, contiguity, values outside [0, 1]) as a
    ValueError saying what was expected. Names are unique for the life of the process.
    """
    return PluginInfo(_toonkit._register_plugin("edge", name, reads, fn, _normalize_params(name, params), doc))


def register_shader(name, reads, fn, params=None, doc=""):
    """Registers a shader written in Python; returns its PluginInfo.

    Like register_edge, but fn(channels, params) returns the linear fill colour as an
    (H, W, 3) or (H, W, 4) C-contiguous float32 array (alpha, if given, is ignored: the
    compositor takes coverage from the G-buffer's A). Use it as {"shader": {"plugin": name}}.
    """
    return PluginInfo(_toonkit._register_plugin("shader", name, reads, fn, _normalize_params(name, params), doc))


def render_sequence(scene, style, frames, fps=24.0, animation="", **options):
    """Renders a shot: yields one Frame per frame number, in order.

    `frames` is an iterable of frame numbers (Blender's: frame N is at N / fps
    seconds on the file's timeline) or a range as the command line takes it
    ('1-240', '1-240:2'). Every animation of the scene plays together, or the
    one `animation` names. `options` are render()'s (width, height, ssaa,
    camera, aovs, ...); aovs=True includes the `motion` group, Blender's
    Vector pass (docs/design.md, "Animation"), which a still does not have.
    The scene itself is not changed: a copy is posed for each frame, and each
    render releases the GIL.

        for n, frame in zip(toonkit.frame_numbers("1-48"), toonkit.render_sequence(scene, style, "1-48")):
            frame.write(f"out/f_{n:04d}.png")
    """
    if not fps > 0:
        raise ValueError(f"fps: expected a positive number, got {fps}")
    numbers = frame_numbers(frames) if isinstance(frames, str) else list(frames)
    shot = _toonkit._Shot(scene, fps, animation, **options)
    for number in numbers:
        yield shot.render(number, style)

