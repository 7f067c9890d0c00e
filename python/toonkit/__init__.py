"""toonkit: cel-shaded (toon) rendering of 3D scenes, scripted from Python.

    import toonkit
    scene = toonkit.Scene.load("scene.gltf")         # or toonkit.Scene.teapot()
    style = toonkit.Style.load("style.json")         # or toonkit.Style({...})
    frame = toonkit.render(scene, style, width=640, height=480, ssaa=2)  # style: or a dict
    frame.image          # numpy (H, W, 4) float32, linear, a view (no copy)
    frame.to_srgb8()     # numpy (H, W, 4) uint8, display-ready (what write() puts in a PNG)
    frame.aov("Z")       # numpy view of one channel
    frame.stats          # dict: stage times, counters, skips, the pass graph
    frame.write("out.png"); frame.write_aovs("out.exr")
    scene.cameras[0].position * 1.3                  # vectors are numpy arrays
    toonkit.plugins()    # list of PluginInfo: name, kind, output, path, doc, parameters, tiled
    toonkit.register_edge("mine", reads=["Z"], fn=lambda ch, p: ...)
    toonkit.compare("ours.png", "ref.png", mode="lines")

Errors from the library raise toonkit.Error, a ValueError, with exactly the
message the `toonkit` command prints; a file that does not exist raises
toonkit.MissingFileError, both a toonkit.Error and a FileNotFoundError. Bad
values given from Python (a wrong array, an out-of-range camera field) raise
ValueError (TypeError for a wrong type).
"""

import dataclasses as _dataclasses
import numbers as _numbers
import warnings as _warnings

from ._toonkit import (  # noqa: F401  (re-exported)
    Camera,
    Error,
    Frame,
    Instance,
    Light,
    Material,
    Mesh,
    MissingFileError,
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
    "Camera", "Error", "Frame", "Instance", "Light", "Material", "Mesh", "MissingFileError", "ParamInfo",
    "PluginError", "PluginInfo", "Scene", "Style", "Texture", "channel_groups", "channels_of", "compare",
    "frame_numbers", "load_plugin", "plugin", "plugin_scan_errors", "plugins", "register_edge",
    "register_shader", "render", "render_sequence",
]


@_dataclasses.dataclass(frozen=True)
class ParamInfo:
    """One parameter of a plugin, as its table declares it: name, type ('float',
    'int', 'int choice', 'bool', 'enum', 'string', 'path', 'color', 'float list',
    'ramp'), default (None when required), min, max, min_exclusive, choices
    (strings of an enum, integers of an int choice), doc, required."""

    name: str
    type: str
    default: object
    min: float
    max: float
    min_exclusive: bool
    choices: tuple
    doc: str
    required: bool

    @classmethod
    def _from_dict(cls, d):
        return cls(**dict(d, choices=tuple(d["choices"])))

    def to_dict(self):
        """The parameter as a plain dict of its fields (choices a list)."""
        return dict(_dataclasses.asdict(self), choices=list(self.choices))


@_dataclasses.dataclass(frozen=True)
class PluginInfo:
    """A plugin's description: name, kind ('edge' or 'shader'), output ('image' or
    'lines' for an edge detector, None for a shader), path (the library, or
    '<python>'), doc, parameters (a tuple of ParamInfo), tiled (whether it runs
    per tile). A snapshot: registering or loading plugins later does not change it."""

    name: str
    kind: str
    output: str | None
    path: str
    doc: str
    parameters: tuple
    tiled: bool

    @classmethod
    def _from_dict(cls, d):
        return cls(name=d["name"], kind=d["kind"], output=d.get("output"), path=d["path"], doc=d["doc"],
                   parameters=tuple(ParamInfo._from_dict(p) for p in d["parameters"]), tiled=d["tiled"])

    def parameter(self, name):
        """The ParamInfo named `name`; KeyError listing the parameters when there is none."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"plugin '{self.name}' has no parameter '{name}'; "
                       f"parameters: {', '.join(p.name for p in self.parameters) or 'none'}")

    def to_dict(self):
        """The description as a plain dict of its fields (no 'output' key for a shader,
        parameters a list of dicts), e.g. for json.dumps."""
        d = {"name": self.name, "kind": self.kind}
        if self.output is not None:
            d["output"] = self.output
        d.update(path=self.path, doc=self.doc, parameters=[p.to_dict() for p in self.parameters], tiled=self.tiled)
        return d

    def __repr__(self):
        kind = self.kind + (", " + self.output if self.output is not None else "")
        names = ", ".join(p.name for p in self.parameters)
        return f"<toonkit plugin '{self.name}' ({kind}) from {self.path}: parameters [{names}]>"


def plugins():
    """Every known plugin, as a list of PluginInfo: the built-in plugin folder,
    TOONKIT_PLUGIN_PATH, the ones loaded by path and the ones registered from
    Python, sorted by name. Files refused while scanning are listed by
    plugin_scan_errors()."""
    return [PluginInfo._from_dict(d) for d in _toonkit.plugins()]


def plugin(name):
    """The PluginInfo of one plugin, by name; KeyError when there is none."""
    known = plugins()
    for info in known:
        if info.name == name:
            return info
    raise KeyError(f"unknown plugin '{name}'; known: {', '.join(p.name for p in known)}")


def load_plugin(path):
    """Loads a plugin library (toonkit_NAME.so) by path and returns its
    PluginInfo. Raises toonkit.Error naming the file when it is not a loadable
    toonkit plugin of this ABI version, or when its name is taken;
    toonkit.MissingFileError (also a FileNotFoundError) when there is no such file."""
    return PluginInfo._from_dict(_toonkit.load_plugin(path))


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


def _register(kind, name, reads, fn, params, doc):
    info, replaced = _toonkit._register_plugin(kind, name, reads, fn, _normalize_params(name, params), doc)
    if replaced:
        # stacklevel 3: the caller of register_edge / register_shader.
        _warnings.warn(f"plugin '{name}': replaces the {kind} plugin registered before under that name from "
                       f"Python (Styles made before keep the parameter values they were checked with)",
                       RuntimeWarning, stacklevel=3)
    return PluginInfo._from_dict(info)


def register_edge(name, reads, fn, params=None, doc=""):
    """Registers an image-space edge detector written in Python; returns its PluginInfo.

    name    the plugin name, used as {"plugin": name, ...} in a style's "edges"
    reads   the channel groups it reads ("Z", "N", "Nv", "albedo", "uv", "id", "A"), or a
            function params -> list of groups (when what it reads depends on a parameter)
    fn      fn(channels, params) -> (H, W) array of edge strengths in [0, 1] (any array of
            numbers: float32 C-contiguous is taken as it is, anything else converted).
            `channels` maps each channel of the groups read ("Z", "N.X", ...) to a read-only
            (H, W) float32 view of the G-buffer (no copy; Z is inf on the background);
            `params` holds the validated parameter values. H and W are the working size:
            the output size times ssaa.
    params  the parameter table: {name: default} or {name: {"default", "min", "max",
            "min_exclusive", "choices", "doc", "type", "required"}}; "choices" with a str
            default make an "enum", with an int default an "int choice" (one of those
            integers); style files are checked against it exactly as for a C++ plugin.
    doc     one line, shown by plugins().

    The registry, style validation and plugins() then treat it like a C++ plugin. It runs
    on the whole frame, not per tile: fn is called once per frame, from the rendering
    thread, holding the GIL (the C++ stages before and after it run on every core). An
    exception raised in fn reaches render()'s caller as toonkit.PluginError naming the
    plugin (the original is its __cause__); a wrong result (shape, not numbers, values
    outside [0, 1]) as a ValueError saying what was expected.

    Registering a name registered from Python before replaces that plugin, with a
    RuntimeWarning (a notebook cell run again); a C++ plugin's name cannot be taken
    (toonkit.Error).
    """
    return _register("edge", name, reads, fn, params, doc)


def register_shader(name, reads, fn, params=None, doc=""):
    """Registers a shader written in Python; returns its PluginInfo.

    Like register_edge, but fn(channels, params) returns the linear fill colour as an
    (H, W, 3) or (H, W, 4) array (alpha, if given, is ignored: the compositor takes
    coverage from the G-buffer's A). Use it as {"shader": {"plugin": name}}.
    """
    return _register("shader", name, reads, fn, params, doc)


def render_sequence(scene, style, frames, fps=24.0, animation="", **options):
    """Renders a shot: yields one Frame per frame number, in order.

    `style` is what render() takes: a Style, a dict (parsed once) or None.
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
    if isinstance(style, dict):
        style = Style(style)
    shot = _toonkit._Shot(scene, fps, animation, **options)
    for number in numbers:
        yield shot.render(number, style)

